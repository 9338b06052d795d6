"""Which method answers: the default for a set of scenes and the fallbacks of a coarse table, owned
by one object (`Auto`).

`Auto(rtol=...)` is the default method: `TabulatedRiccati` with a table size chosen from the
thickest shell (`nodes_for`), and a fallback decided per point: a point where the table does not
resolve the shell (`coarse_table` in any mode) is recomputed with a table of twice the resolution
(2n - 1 nodes, up to 65), and then with the reference method (`OuterRiccati`, no table).
`default_method(scenes)` is the method `Auto` starts with, `fallbacks(method)` the ones after it.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import numpy as np

from .._results import CODES
from ._integrator import Integrator
from .outer_riccati import OuterRiccati
from .tabulated_riccati import TabulatedRiccati

__all__ = ["Auto", "default_method", "fallbacks", "nodes_for"]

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


class Auto(eqx.Module):
    """The default method (module docstring): which table, and what a point gets where the table
    does not resolve its shell.

    **Arguments:** the `Integrator` of the methods it chooses (or its fields, `rtol=1e-8`, ...),
    the table tolerance `table_tol` and the pole bound `blowup` (`TabulatedRiccati`'s)."""

    integrator: Integrator
    table_tol: float = 1e-12
    blowup: float = eqx.field(static=True, default=1e2)

    def __init__(self, integrator: Integrator | None = None, *, table_tol: float = 1e-12, blowup: float = 1e2,
                 **fields):
        base = TabulatedRiccati(integrator, **fields)  # the tabulated method's own defaults (Dopri8)
        self.integrator, self.table_tol, self.blowup = base.integrator, table_tol, blowup

    @property
    def rtol(self):
        return self.integrator.rtol

    def choose(self, scenes) -> TabulatedRiccati:
        """The method the points of `scenes` are solved with first: a table of `nodes_for` the
        thickest shell (17 nodes for R_o/R_i <= 1.15, 33 up to 1.5, 65 beyond)."""
        nodes = nodes_for(max(float(s.Ro) for s in scenes)) if len(scenes) else 17
        return TabulatedRiccati(self.integrator, nodes=nodes, table_tol=self.table_tol, blowup=self.blowup)

    @staticmethod
    def chain(method: TabulatedRiccati) -> list:
        """The methods a point that `method`'s table does not resolve is recomputed with, in order."""
        out = []
        n = method.nodes
        while n < MAX_NODES:
            n = 2 * n - 1
            out.append(TabulatedRiccati(method.integrator, nodes=n, table_tol=method.table_tol, blowup=method.blowup))
        out.append(OuterRiccati(method.integrator, blowup=method.blowup))
        return out

    @classmethod
    def solve(cls, first: TabulatedRiccati, n: int, solve: Callable[[object, list[int]], dict],
              progress: Callable[[str], None] | None = None) -> dict:
        """`solve(method, points)` of n points with `first`, then the points any of whose modes is
        `coarse_table` again with each method of `chain(first)` in turn; the results merged point by
        point, the statistics summed, and `stats_fallback` the number of points each step took."""
        out = solve(first, list(range(n)))
        chain, counts = cls.chain(first), []
        for nxt in chain:
            coarse = np.flatnonzero(np.any(out["result"] == CODES.coarse_table, axis=1))
            counts.append(int(coarse.size))
            if coarse.size == 0:
                break
            if progress:
                many = coarse.size != 1
                progress(f"{coarse.size} point{'s' if many else ''} need{'' if many else 's'} a finer table: "
                         f"{type(nxt).__name__}"
                         f"{'' if not isinstance(nxt, TabulatedRiccati) else f' ({nxt.nodes} nodes)'}")
            again = solve(nxt, [int(i) for i in coarse])
            out = {k: (out[k] + v if k.startswith("stats_") else _put(out[k], coarse, v)) for k, v in again.items()}
        out["stats_fallback"] = np.asarray(counts + [0] * (len(chain) - len(counts)))
        return out


def _put(a, idx, v):
    a = np.array(a, copy=True)
    a[idx] = v
    return a


def default_method(scenes, **integrator) -> TabulatedRiccati:
    """The method the default (`Auto`) starts with for these scenes; `integrator`: `Integrator`
    fields (`rtol=1e-8`, ...)."""
    return Auto(**integrator).choose(list(scenes))


def fallbacks(method: TabulatedRiccati) -> list:
    """The methods a point that `method`'s table does not resolve is recomputed with, in order."""
    return Auto.chain(method)
