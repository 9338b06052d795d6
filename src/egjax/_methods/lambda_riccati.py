"""`LambdaRiccati`: Eq. 54 in the paper's coordinate lambda."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .._impedance import inner_impedance, riccati_field
from .._results import RESULTS, status_code
from ._abstract import AbstractImpedanceMethod, Residual, finish, pole_bound

__all__ = ["LambdaRiccati"]


class LambdaRiccati(AbstractImpedanceMethod):
    """Eq. 54 as the paper writes it: the Riccati equation with lambda as the independent variable,

        dZ/d lambda = J_g / (lambda (J_g - lambda^3)) (G21 + G22 Z - Z G11 - Z G12 Z),

    from Z(lambda_o) = 0 to lambda_i, residual det(Z(lambda_i) - Z_i) (the same function as
    `OuterRiccati`, only the coordinate differs). With Eq. 17, lambda^3 - J_g = (lambda_i^3 - J_g)/R^3,
    so R(lambda) is explicit and lambda is monotonic through the shell, except that it is constant
    when lambda_i^3 = J_g: the near-homogeneous state (e.g. unloaded isotropic growth), where the
    factor J_g - lambda^3 vanishes and the thickness collapses to a point in lambda. There the
    method reports `singular_coordinate` instead of dividing by zero: when
    |lambda_o - lambda_i| <= `singular_tol` lambda_i. Kept for comparison; `OuterRiccati`
    integrates the same equation in t = ln R, where it is regular.
    """

    singular_tol: float = eqx.field(static=True, default=1e-6)

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        Jg = state.gamma * state.eta**2
        singular = jnp.abs(state.lam_o - state.lam_i) <= self.singular_tol * state.lam_i
        c3 = jnp.where(singular, 1.0, state.lam_i**3 - Jg)
        lam_o = jnp.where(singular, state.lam_i * (1.0 + 1e-3), state.lam_o)
        act = jnp.ones(kappa.shape, bool) if active is None else active
        act = act & ~singular
        bound = pole_bound(self, scene, state, kappa)

        def field(lam, y, args):
            t = jnp.log(c3 / (lam**3 - Jg)) / 3.0
            dZ, dtau = riccati_field(t, y, args)
            f = lam**2 / (Jg - lam**3)  # dt/d lambda; times dlog_r = J_g/lambda^3 gives Eq. 54's factor
            return f * dZ, f * dtau

        sol = self.integrator.solve(field, lam_o, state.lam_i, (jnp.zeros_like(Zi), jnp.zeros(())),
                                    (scene, state, kappa, bound, act), self.integrator.tolerance(scan), act)
        Z = sol.ys[0][-1]
        r = finish(sol, bound, Z - Zi, Z)
        ok = r.ok & ~singular
        result = jnp.where(singular, status_code(RESULTS.singular_coordinate), r.result).astype(jnp.int32)
        return Residual(r.value, ok, r.num_steps, result)
