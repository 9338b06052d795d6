"""`OuterOrthonormal`: the outer-face impedance in homogeneous coordinates."""

from __future__ import annotations

import jax.numpy as jnp

from .._impedance import inner_impedance, stroh_matrix
from .._results import RESULTS, status_code
from ._abstract import AbstractImpedanceMethod, Residual, codes, outer_frame
from ._integrator import succeeded

__all__ = ["OuterOrthonormal"]


def _frame_field(t, y, args):
    scene, state, kappa, active = args
    Phi, tau = y
    G, loc = stroh_matrix(scene, state, jnp.exp(t), tau, kappa)
    GPhi = G @ Phi
    C = jnp.swapaxes(Phi, -1, -2) @ GPhi
    dPhi = GPhi - Phi @ C
    dPhi = jnp.where(active[..., None, None], dPhi, 0.0)
    return loc.dlog_r * dPhi, loc.dlog_r * 2.0 * loc.hoop


class OuterOrthonormal(AbstractImpedanceMethod):
    """The outer-face impedance in homogeneous coordinates (continuous orthonormalisation).

    Instead of Z itself, an orthonormal frame Phi = [Phi_U; Phi_S] (2n x n) of the solutions
    with S(r_o) = 0 is carried, dPhi/dt = (J_g/lambda^3)(G Phi - Phi (Phi^T G Phi)); it spans the
    same subspace as the fundamental solution Y = Phi M with det M = exp(int tr(Phi^T G Phi)) > 0,
    and Z = Phi_S Phi_U^-1 solves the Riccati equation (Eq. 54) wherever Phi_U is invertible.
    The residual det(Phi_S - Z_i Phi_U) at the inner face equals det(Z(r_i) - Z_i) det(Phi_U)
    and has no poles: a pole of Z inside the shell is a zero of det Phi_U, where the frame stays
    bounded. So the residual is continuous along the growth path, its sign changes are exactly
    the bifurcations, and no blow-up can hide a root (`tests/test_search.py`, a root next to a pole).

    Root pairs on a coarse grid: det(Phi_U) scales the residual (it falls along a thinning shell's
    growth path), so a pair of roots between two grid points need not show as a local minimum of
    |residual| there, and the search's root-pair safeguard cannot see it: on the Section 5.2 shell
    at Gv = 0.5, Vbar = 0.25 with 12 scan points, modes 9-11 come back `no_bifurcation` where the
    default method finds their pair (the default 48 points resolve it; `tests/test_root_pairs.py`).
    """

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        n = Zi.shape[-1]
        active = jnp.ones(kappa.shape, bool) if active is None else active
        Phi0 = outer_frame(n, kappa.shape)
        sol = self.integrator.solve(_frame_field, jnp.log(scene.Ro), 0.0, (Phi0, jnp.zeros(())),
                                    (scene, state, kappa, active), self.integrator.tolerance(scan), active)
        Phi = sol.ys[0][-1]
        U, S = Phi[..., :n, :], Phi[..., n:, :]
        value = jnp.linalg.det(S - Zi @ U)
        ok = succeeded(sol) & jnp.isfinite(value)
        return Residual(value, ok, sol.stats["num_steps"], codes(ok, status_code(RESULTS.ode_failed)))
