"""Solver settings: the defaults of the command line and of sweeps, the rule that ties the root's
tolerance to the Riccati tolerance, and the idiom that replaces fields of a setting.

`SolverSettings(method, rtol, eta_max, n_scan)` is what a user chooses (`egjax cgr --rtol`,
`[solver]` in a sweep); it builds the two objects the solvers take, the impedance method
(`impedance_method()`: the Riccati equation at `rtol`) and the growth-path search
(`growth_search()`: the root refined to `refine_rtol(rtol)`). The defaults are the Pareto choice
of the work-precision chart (docs/methods.md): `method = "auto"`, the tabulated Riccati method
(`TabulatedRiccati`, its table size chosen from the shells by `egjax.default_method`, finer tables
and `OuterRiccati` where a table does not resolve a point) at rtol 1e-10, the root to 1e-11.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ._defaults import RTOL

__all__ = ["AUTO", "RTOL", "SolverSettings", "refine_rtol", "replace"]

AUTO = "auto"  # the method name that lets egjax choose (`egjax.default_method`)


def refine_rtol(rtol: float) -> float:
    """The tolerance to which a bracketed root is refined for a Riccati tolerance `rtol`: a tenth
    of it, and at most 1e-10 (`min(rtol, 1e-9) / 10`): the root must be known better than the
    residual that locates it, and a loose scan (rtol 1e-6 for a quick map) still gives roots to
    1e-10."""
    return min(rtol, 1e-9) / 10


def replace(module, **fields):
    """A copy of a setting (an `eqx.Module` such as `GrowthSearch`, or a dataclass) with `fields`
    replaced, static fields included: `replace(GrowthSearch(), eta_max=20.0, n_scan=32)`."""
    if not fields:
        return module
    names = {f.name for f in dataclasses.fields(module)}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise TypeError(f"{type(module).__name__} has no setting {', '.join(unknown)}; it has {sorted(names)}")
    return dataclasses.replace(module, **fields)


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    """What the command line and a sweep's `[solver]` table choose, with their defaults.

    **Arguments:**

    - `method`: `"auto"` (the default: `egjax.default_method` for the scenes solved) or a name of
      `egjax.METHOD_NAMES` (`tabulated_riccati`, `outer_riccati`, ...).
    - `rtol`: relative tolerance of the Riccati (or shooting) ODE; the root is refined to
      `refine_rtol(rtol)`.
    - `eta_max`: end of the growth path (inf: where eta/gamma is 1 % of min(Gv, |1 - Gv|) from its asymptote
      Gv, `GrowthSearch`).
    - `n_scan`: grid points of the scan along the growth path.
    """

    # eta_max and n_scan are `GrowthSearch`'s defaults (tests/test_registry.py checks it); written
    # out so that the command line reads its defaults without importing the solvers
    method: str = AUTO
    rtol: float = RTOL
    eta_max: float = math.inf
    n_scan: int = 48

    def impedance_method(self, scenes=None):
        """The `AbstractImpedanceMethod` named `method`, at `rtol`; for `"auto"` the default method
        of `scenes` (`egjax.default_method`: the table size from the thickest shell)."""
        from . import _methods

        if self.method == AUTO:
            from ._methods._choice import default_method

            return default_method(list(scenes or []), rtol=self.rtol)
        return getattr(_methods, _methods.METHOD_NAMES[self.method])(rtol=self.rtol)

    def growth_search(self):
        """The `GrowthSearch` of these settings, the root refined to `refine_rtol(rtol)`."""
        from ._search import GrowthSearch

        return GrowthSearch(n_scan=self.n_scan, eta_max=self.eta_max, rtol=refine_rtol(self.rtol))

    def solver(self, scenes=None) -> dict[str, Any]:
        """`method=` and `search=` of these settings for `scenes` (the keywords of `critical_ratios`,
        `solve_points`, `critical_modes`): `impedance_method(scenes)` and `growth_search()`."""
        return dict(method=self.impedance_method(scenes), search=self.growth_search())

    def to_dict(self) -> dict[str, Any]:
        """The settings and the root tolerance they imply (JSON-safe: an infinite eta_max is "inf")."""
        return dict(method=self.method, rtol=self.rtol, root_rtol=refine_rtol(self.rtol),
                    eta_max="inf" if math.isinf(self.eta_max) else self.eta_max, n_scan=self.n_scan)
