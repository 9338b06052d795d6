"""Files written whole: a temporary name beside the target, renamed into place (`os.replace`).

`replacing(path)` yields the temporary name and renames it onto `path` when the block ends; on an
exception the temporary file (or folder) is removed. The temporary names in flight are kept in
`WRITING`, so that the command line's Ctrl-C handler, which ends the process at once
(`os._exit`, no `finally` blocks), removes them too (`remove_in_flight`): an interrupted command
leaves neither a half-written file under the target's name nor a stray temporary one. Imports
nothing from egjax.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator

__all__ = ["WRITING", "remove_in_flight", "replacing"]

WRITING: set[str] = set()  # the temporary names being written now, in this process


def _remove(tmp: str) -> None:
    if os.path.isdir(tmp) and not os.path.islink(tmp):
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            os.remove(tmp)


@contextlib.contextmanager
def replacing(path: str | os.PathLike, suffix: str = "") -> Iterator[str]:
    """Write `path` whole: yield a temporary name in the same folder (`suffix` appended, e.g.
    ".npz" where the writer adds it itself); rename it onto `path` when the block ends."""
    path = os.fspath(path)
    tmp = f"{path}.tmp{os.getpid()}{suffix}"
    WRITING.add(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise
    finally:
        WRITING.discard(tmp)


def remove_in_flight() -> None:
    """Remove every temporary file this process is writing (before an immediate exit)."""
    for tmp in list(WRITING):
        _remove(tmp)
