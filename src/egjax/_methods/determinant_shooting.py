"""`DeterminantShooting`: the classical determinant method."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .._impedance import inner_impedance, stroh_matrix
from .._results import RESULTS, status_code
from ._abstract import AbstractImpedanceMethod, Residual, outer_frame
from ._integrator import succeeded

__all__ = ["DeterminantShooting"]


def _shoot_field(t, y, args):
    scene, state, kappa, active = args
    Y, tau = y
    G, loc = stroh_matrix(scene, state, jnp.exp(t), tau, kappa)
    dY = jnp.where(active[..., None, None], G @ Y, 0.0)
    return loc.dlog_r * dY, loc.dlog_r * 2.0 * loc.hoop


class DeterminantShooting(AbstractImpedanceMethod):
    """The classical determinant method: direct shooting of the Stroh system (Eq. 52),
    dY/dt = (J_g/lambda^3) G Y, for the n solutions with U(r_o) = I, S(r_o) = 0 (traction-free
    outer face) to the inner face; residual det(S - Z_i U) at r_i (Eq. 58).

    Its weakness: the Stroh solutions grow like r^(m+1) and decay like r^-m, so for large m or thick
    shells the n shot columns align with the dominant solution and the determinant cancels to
    noise. The relative error of the determinant is about cond(Y(r_i)) times the integration
    tolerance; where cond(Y) * rtol > `max_loss` (columns normalised) the method reports
    `precision_loss` instead of a number.

    Root pairs on a coarse grid: the determinant's size is not normalised (it falls along a
    thinning shell's growth path), so a pair of roots between two grid points need not show as a
    local minimum of |residual| there, and the search's root-pair safeguard (`GrowthSearch.pair_factor`)
    cannot see it: on the Section 5.2 shell at Gv = 0.5, Vbar = 0.25 with 12 scan points, modes 9-11
    come back `no_bifurcation` where the default method finds their pair (the default 48 points
    resolve it; `tests/test_root_pairs.py`, docs/methods.md).
    """

    max_loss: float = eqx.field(static=True, default=1e-3)

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        n = Zi.shape[-1]
        act = jnp.ones(kappa.shape, bool) if active is None else active
        Y0 = outer_frame(n, kappa.shape)
        rtol = self.integrator.tolerance(scan)
        sol = self.integrator.solve(_shoot_field, jnp.log(scene.Ro), 0.0, (Y0, jnp.zeros(())),
                                    (scene, state, kappa, act), rtol, act)
        Y = sol.ys[0][-1]
        Yn = Y / jnp.linalg.norm(Y, axis=-2, keepdims=True)
        sv = jnp.linalg.svd(Yn, compute_uv=False)
        cond = sv[..., 0] / sv[..., -1]
        U, S = Y[..., :n, :], Y[..., n:, :]
        scale = jnp.prod(jnp.linalg.norm(Y, axis=-2), axis=-1)  # det of the normalised combination
        value = jnp.linalg.det(S - Zi @ U) / scale
        solved = succeeded(sol) & jnp.isfinite(value) & jnp.isfinite(cond)
        # Refinement: relative error cond * rtol of the determinant at most max_loss; scan: only the
        # sign is used, so an error below 0.1 of the value suffices.
        precise = cond * rtol <= jnp.where(scan, 0.1, self.max_loss)
        ok = solved & precise
        result = jnp.where(ok, status_code(RESULTS.ok), jnp.where(solved, status_code(RESULTS.precision_loss),
                                                                   status_code(RESULTS.ode_failed)))
        return Residual(value, ok, sol.stats["num_steps"], result.astype(jnp.int32))
