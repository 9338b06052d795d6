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

THICK = 1.3  # R_o/R_i above which a shell's Stroh coefficients need the larger table
MAX_NODES = 65


def default_method(scenes, **integrator) -> TabulatedRiccati:
    """The fast method for these scenes: `TabulatedRiccati` with 17 table nodes, 33 where a shell
    is thick (R_o/R_i > 1.3: its Stroh coefficients vary more through the thickness); `integrator`:
    `Integrator` fields (`rtol=1e-8`, ...)."""
    thick = any(float(s.Ro) > THICK for s in scenes)
    return TabulatedRiccati(nodes=33 if thick else 17, **integrator)


def fallbacks(method: TabulatedRiccati) -> list:
    """The methods a point that `method`'s table does not resolve is recomputed with, in order."""
    out = []
    n = method.nodes
    while n < MAX_NODES:
        n = 2 * n - 1
        out.append(TabulatedRiccati(method.integrator, nodes=n, table_tol=method.table_tol, blowup=method.blowup))
    out.append(OuterRiccati(method.integrator, blowup=method.blowup))
    return out
