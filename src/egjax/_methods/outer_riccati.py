"""`OuterRiccati`: the default method."""

from __future__ import annotations

import jax.numpy as jnp

from .._impedance import inner_impedance
from ._abstract import AbstractImpedanceMethod, finish

__all__ = ["OuterRiccati"]


class OuterRiccati(AbstractImpedanceMethod):
    """Z(r_o) = 0 (traction-free outer face, Eq. 61-62) integrated to the inner face; residual
    det(Z(r_i) - Z_i), Z_i the follower-pressure impedance of Eq. 58 (default).

    For thick shells compressed near the inner face (Gv < 1) the inner start (`InnerRiccati`)
    develops a pole inside the shell and misses roots; the outer start does not
    (`tests/test_critical.py`, thick shell).

    Default solver Dopri8 (the other methods default to Tsit5): on the work-precision chart
    (benchmarks/results/work_precision.csv) it reaches errors <= 1e-10 of the critical ratio
    1.4-1.7x faster than Tsit5 in all three benchmark scenes (e.g. Ro = 2, m = 40: 2e-11 in 0.14 s
    against 3e-11 in 0.20 s at rtol 1e-10).
    """

    default_solver = "Dopri8"

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        sol, bound = self._riccati(scene, state, kappa, jnp.log(scene.Ro), 0.0, jnp.zeros_like(Zi), jnp.zeros(()),
                                   scan, active)
        Z = sol.ys[0][-1]
        return finish(sol, bound, Z - Zi, Z)
