"""The program cache, public (see `egjax._programs` for how programs are keyed and stored).

- `cache_dir()`: the cache directory (`$EGJAX_CACHE`, default `~/.cache/egjax`; None when off);
- `check_cache()`: refuse (a ValueError naming `EGJAX_CACHE`) a cache directory that cannot be
  written, before anything is computed;
- `stats(name=None)`: per-program timings (trace, compile, run) and where the program came from
  (`traced`, `exported` from disk, or `memory`);
- `run(name, fn, *args, progress=None)`: call `fn(*args)` through the cache (one program per
  name, argument structure and shapes);
- `prepare(name, fn, *args, progress=None)`: build that program (trace, compile or load) without
  running it, e.g. on a second thread while another program compiles;
- `warmup(modes, progress=None)`: compile (or load) the critical-ratio programs of the common
  kinds of scene (`egjax warmup`);
- `mode_bucket(n)`: the padded size of a mode axis of n modes;
- `say(msg)`: a progress line on stderr (stdout stays clean for `--json`);
- `show_progress(on=True)`: report the building of programs (tracing, compiling, loading) also in
  calls without a `progress` callback, e.g. in a notebook (`EGJAX_PROGRESS=1` does the same).
"""

from __future__ import annotations

import os

from ._programs import build_summary, cache_dir, mode_bucket, prepare, run, say, show_progress, stats

__all__ = ["build_summary", "cache_dir", "check_cache", "mode_bucket", "prepare", "run", "say", "show_progress",
           "stats", "warmup"]


def check_cache() -> None:
    """Raise a ValueError naming `EGJAX_CACHE` if the cache directory is not one egjax can write
    (a file, a folder without write access, a path that cannot be created)."""
    d = cache_dir()
    if d is None:
        return
    where = "EGJAX_CACHE" if os.environ.get("EGJAX_CACHE") else "the cache ~/.cache/egjax (EGJAX_CACHE)"
    if d.exists() and not d.is_dir():
        raise ValueError(f"{where}: {d} is a file, not a folder; set EGJAX_CACHE to a folder, or to \"\" for no cache")
    probe = d / f".egjax-write-test-{os.getpid()}"
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"{where}: cannot write in {d} ({e.strerror or e}); set EGJAX_CACHE to a writable folder, "
                         "or to \"\" for no cache") from None


def warmup(modes, *, points: int | None = None, progress=None) -> list[str]:
    """Compile (or load) the search's kernels for the common kinds of scene into the cache, for
    a single point and for batches of `points` (default: the batch of a CPU sweep chunk, 16): both
    conventions (one set of kernels serves both where both are defined), Gent and neo-Hookean, with
    and without the field, for the mode range of `modes` (any mode range of the same padded size
    reuses them). Nothing is solved. Returns the kinds prepared, e.g. `paper/Gent/electric`."""
    from ._api import MAX_BATCH, prepare_points
    from ._scenes import DEFAULT_SCENE
    from ._settings import SolverSettings

    settings = SolverSettings()
    kinds = []
    for conv in ("paper", "consistent"):
        for Jm in (DEFAULT_SCENE["Jm"], None):
            for electric in (True, False):
                if conv == "paper" and not electric:
                    continue  # without a field the two conventions are one model
                sc = DEFAULT_SCENE.scene(Jm=Jm, V=DEFAULT_SCENE["V"] if electric else 0.0, convention=conv)
                for n in sorted({1, MAX_BATCH if points is None else points}):
                    prepare_points([sc] * n, modes, **settings.solver([sc]), progress=progress)
                material = "neo-Hookean" if Jm is None else "Gent"
                kinds.append(f"{conv}/{material}/{'electric' if electric else 'no field'}")
    return kinds
