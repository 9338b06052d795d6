"""`InnerRiccati`: the paper's route."""

from __future__ import annotations

import jax.numpy as jnp

from .._impedance import inner_impedance
from ._abstract import AbstractImpedanceMethod, finish

__all__ = ["InnerRiccati"]


class InnerRiccati(AbstractImpedanceMethod):
    """Z(r_i) = Z_i (Eq. 58) integrated to the outer face; residual det Z(r_o) (Eq. 59), the
    paper's route (it misses roots where the inner start meets a pole inside a thick shell).

    On a coarse grid the end of the path can be such a pole: on the Section 5.2 shell at Gv = 0.5,
    Vbar = 0.25 with 12 scan points the last grid point (eta = 50.5) blows up, and modes 9-11, whose
    root pair lies before it, come back `riccati_blowup` (the default 48 points find the pair;
    `tests/test_root_pairs.py`)."""

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        sol, bound = self._riccati(scene, state, kappa, 0.0, jnp.log(scene.Ro), Zi, -scene.P, scan, active)
        Z = sol.ys[0][-1]
        return finish(sol, bound, Z, Z)
