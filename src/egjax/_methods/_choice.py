"""Which method answers: the default for a set of scenes and the fallbacks of a coarse table.

`default_method(scenes)` is the fast method (`TabulatedRiccati`) with a table size from the
thickest shell; `fallbacks(method)` are the methods that a point whose table does not resolve the
shell (`coarse_table`) is recomputed with, in order: finer tables (2n - 1 nodes, up to 65), then
the reference method (`OuterRiccati`, no table).
"""

from __future__ import annotations

from .outer_riccati import OuterRiccati
from .tabulated_riccati import TabulatedRiccati

__all__ = ["default_method", "fallbacks"]

# R_o/R_i up to which a table of 17 (33) nodes resolves a shell along its whole growth path, and
# beyond which 65 are needed: the largest relative tail of the table (`StrohTable.tail`, against
# the table tolerance 1e-12) over base states at eta = 1.5, 3 and 10 of the growth paths Gv = 0.2,
# 0.5 and 3 (Gent, J_m = 20), measured for R_o/R_i = 1.1 ... 3: 17 nodes reach 1e-12 up to 1.15
# (at 1.2, Gv = 0.2, eta = 10: 4e-10), 33 up to 1.5 (at 1.6, Gv = 0.2: 2e-14 ... 6e-13 at eta
# = 10; at 1.8: 2e-11), 65 up to 2 (3e-16 at Ro = 2; at 2.5 and 3, Gv = 0.2, the reference method
# takes over). Each fallback is a second set of compiled kernels, so the first choice should
# usually be the one that works: the default scene (Ro = 2) starts at 65.
THIN, THICK = 1.15, 1.5
MAX_NODES = 65


def nodes_for(Ro: float) -> int:
    """The table size `default_method` starts with for a shell R_o/R_i = Ro."""
    return 17 if Ro <= THIN else 33 if Ro <= THICK else 65


def default_method(scenes, **integrator) -> TabulatedRiccati:
    """The fast method for these scenes: `TabulatedRiccati` with a table of `nodes_for` the
    thickest shell (17 nodes for R_o/R_i <= 1.15, 33 up to 1.5, 65 beyond); `integrator`:
    `Integrator` fields (`rtol=1e-8`, ...)."""
    return TabulatedRiccati(nodes=nodes_for(max(float(s.Ro) for s in scenes)) if scenes else 17, **integrator)


def fallbacks(method: TabulatedRiccati) -> list:
    """The methods a point that `method`'s table does not resolve is recomputed with, in order."""
    out = []
    n = method.nodes
    while n < MAX_NODES:
        n = 2 * n - 1
        out.append(TabulatedRiccati(method.integrator, nodes=n, table_tol=method.table_tol, blowup=method.blowup))
    out.append(OuterRiccati(method.integrator, blowup=method.blowup))
    return out
