"""`InnerRiccati`: the paper's route."""

from __future__ import annotations

import jax.numpy as jnp

from .._impedance import inner_impedance
from ._abstract import AbstractImpedanceMethod, finish

__all__ = ["InnerRiccati"]


class InnerRiccati(AbstractImpedanceMethod):
    """Z(r_i) = Z_i (Eq. 58) integrated to the outer face; residual det Z(r_o) (Eq. 59), the
    paper's route (it misses roots where the inner start meets a pole inside a thick shell)."""

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        sol, bound = self._riccati(scene, state, kappa, 0.0, jnp.log(scene.Ro), Zi, -scene.P, scan, active)
        Z = sol.ys[0][-1]
        return finish(sol, bound, Z, Z)
