"""Named reference scenes: the default scene of the command line and of sweep configs, and the
paper's Section 5.2 scene with its six (Gv, Vbar) rows.

A `ReferenceScene` is a set of flat `make_scene` parameters with a name, what it shows, and the
modes searched by default. Every subcommand of `egjax` starts from `DEFAULT_SCENE` (its flags
change single parameters), and so does a sweep's `[scene]` table.

**Why this default scene.** A plain `egjax cgr` should compute something meaningful in the default
(consistent) convention. At the paper's parameters the consistent model does not bifurcate (and
at Vbar = 0.8 with beta = 0.1 it is even beyond electric pull-in, docs/reproduction.md); thick
shells under strong area growth do. So the default is the thick electric shell of the reproduction
report: Ro = 2, Gv = 0.2 (area growth), the Gent material with J_m = 20, the paper's coupling with
alpha = 0, beta = 0.5, no pressure, Vbar = 0.1. Measured (modes 2-20, default solver): every mode
bifurcates, the extreme CGR is 0.410284 at m = 8 (0.00044 above m = 7), and Vbar = 0.1 is about a
fifth of the shell's pull-in voltage 0.48419 (lambda_i = 1.7508, `egjax limits`), so the field
matters (the unloaded shell gives 0.409679) without being near a fold. The ratios at Vbar = 0 and
0.1 are rows of docs/reproduction.md (recomputed by `tests/test_docs.py`), the pull-in voltage is
checked against the reference model in `tests/test_atlas.py`, and `tests/test_registry.py` checks
that every mode 2-20 bifurcates with the extreme at `m_cr`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from ._defaults import SCENE

__all__ = ["DEFAULT_SCENE", "PAPER_TABLE", "ReferenceScene", "SCENES", "SECTION_52"]


@dataclasses.dataclass(frozen=True)
class ReferenceScene:
    """A named scene: flat `make_scene` parameters (`params`), a `description`, the modes searched
    by default (`modes`, an inclusive range), the critical mode where known (`m_cr`), the growth
    (gamma, eta) of a base state or a limit-point trace by default (`growth`: the ungrown shell),
    and the default axes of maps around the scene (`grids`: START:STOP:N or a list, as on the
    command line; `map_modes` the modes searched there)."""

    name: str
    params: Mapping[str, Any]
    description: str
    modes: tuple[int, int]
    m_cr: int | None = None
    growth: tuple[float, float] = (1.0, 1.0)
    grids: Mapping[str, str] = dataclasses.field(default_factory=dict)
    map_modes: tuple[int, int] = (2, 12)

    def scene(self, **overrides):
        """The `Scene` (`make_scene(**params, **overrides)`). Its parameters are defaults, not
        asked for: without a voltage (V = 0) the scene carries no field (`electric=None`) unless
        `overrides` say `electric=True`."""
        from ._scene import make_scene

        return make_scene(**{"electric": None, **self.params, **overrides})

    def __getitem__(self, key: str):
        return self.params[key]


DEFAULT_SCENE = ReferenceScene(
    "default",
    dict(SCENE),  # the one place of every default (`_defaults.SCENE`)
    "a thick Gent shell (Ro = 2, J_m = 20) under strong area growth (Gv = 0.2) at a fifth of its pull-in "
    "voltage (Vbar = 0.1, beta = 0.5), consistent convention: it wrinkles at m = 8",
    modes=(2, 20),
    m_cr=8,
    # below the pull-in voltage 0.48419; Ro around the default 2; the (beta, J_m) sensitivity map
    grids=dict(V="0:0.4:5", Ro="1.5,2,3", beta="0.05:0.3:6", Jm="5:50:6"),
)

# Section 5.2, after Eq. 64: (Gv, Vbar, printed CGR, printed m_cr); Vbar = 0.9 for Gv = 0.9 (the
# printed 1.0 is a misprint, docs/conventions.md).
PAPER_TABLE = (
    (0.5, 0.8, 0.57396, 4),
    (0.7, 0.9, 0.81605, 5),
    (0.9, 0.9, 0.95574, 5),
    (1.1, 0.1, 1.09105, 6),
    (1.3, 0.2, 1.22764, 6),
    (1.5, 0.3, 1.29414, 6),
)

SECTION_52 = ReferenceScene(
    "section52",
    dict(Ro=1.1, P=-0.001, V=PAPER_TABLE[0][1], Gv=PAPER_TABLE[0][0], Jm=20.0, alpha=0.0, beta=0.1,
         convention="paper"),
    "the paper's Section 5.2: Ro = 1.1 (not stated in the paper; the value that reproduces it), Pbar = "
    "-0.001, Gent J_m = 20, beta = 0.1, alpha = 0, the paper convention; Gv and Vbar of its first row "
    "(0.5, 0.8), the six rows in PAPER_TABLE",
    modes=(2, 12),
    m_cr=PAPER_TABLE[0][3],
)

SCENES: dict[str, ReferenceScene] = {s.name: s for s in (DEFAULT_SCENE, SECTION_52)}
