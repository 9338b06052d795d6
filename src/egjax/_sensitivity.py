"""Derivatives of the critical growth by implicit differentiation at the root (issue: sensitivity).

At a critical state the residual g(eta, theta) = 0 (Eq. 59 via `OuterRiccati`, with lambda_i(eta,
theta) from the base-state equation), so by the implicit function theorem

    d eta_cr / d theta = - (dg/d theta) / (dg/d eta).

`critical_eta` is a `jax.custom_jvp` whose rule evaluates the full Jacobian of g with respect to
(eta, scene) by forward mode (Diffrax `ForwardMode`, Optimistix' implicit adjoint for lambda_i)
as a *primal* computation, and returns the tangent as a dot product of that Jacobian with the
input tangents. The tangent map is therefore linear in the tangents with coefficients that do not
depend on them, so JAX can transpose it: both `jax.jacfwd` and `jax.grad` work, and neither
differentiates through the solver's iterations. Where the status is not ok the derivative is NaN.

The extreme CGR is a max/min over m (Eq. 63): its derivative is the derivative at m_cr, and it
jumps where m_cr changes (`Extreme.gap` small).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ._base_state import base_state_at
from ._critical import critical_modes, path_gamma
from ._impedance import OuterRiccati
from ._scene import Scene, make_scene

__all__ = ["critical_eta", "critical_ratio", "sensitivity", "PARAMETERS"]

PARAMETERS = ("beta", "Jm", "alpha", "V", "P", "Ro")


def _forward(scene: Scene, m, method, eta_max):
    c = critical_modes(scene, jnp.asarray(m)[None], method=method, eta_max=eta_max)
    return c.eta[0], c.lam_i[0], c.result[0]


def _make(method, eta_max):
    @jax.custom_jvp
    def eta_cr(scene, m):
        return _forward(scene, m, method, eta_max)

    @eta_cr.defjvp
    def _jvp(primals, tangents):
        scene, m = primals
        dscene, _ = tangents
        eta, lam, code = _forward(scene, m, method, eta_max)
        lam0 = jax.lax.stop_gradient(jnp.where(jnp.isfinite(lam), lam, 1.0))

        def g(e, sc):
            st = base_state_at(sc, path_gamma(sc, e), e, lam0)
            return method.residual(sc, st, jnp.asarray(m, jnp.float64)[None]).value[0]

        e0 = jnp.where(jnp.isfinite(eta), eta, 1.0)
        g_eta, g_sc = jax.jacfwd(g, argnums=(0, 1))(e0, scene)
        leaves_j = jax.tree.leaves(eqx.filter(g_sc, eqx.is_inexact_array))
        leaves_t = jax.tree.leaves(eqx.filter(dscene, eqx.is_inexact_array))
        dg = sum(jnp.sum(a * b) for a, b in zip(leaves_j, leaves_t, strict=True))
        ok = code == 0
        deta = jnp.where(ok, -dg / g_eta, jnp.nan)
        return (eta, lam, code), (deta, jnp.zeros_like(lam), jax.custom_derivatives.zero_from_primal(code))

    return eta_cr


_CACHE: dict = {}


def critical_eta(scene: Scene, m, *, method=OuterRiccati(), eta_max: float = 20.0):
    """(eta_cr, lambda_i, status) of mode m; differentiable in the scene's array leaves.

    Only eta_cr carries derivatives (lambda_i is returned for information)."""
    key = (method, float(eta_max))
    if key not in _CACHE:
        _CACHE[key] = _make(method, eta_max)
    return _CACHE[key](scene, jnp.asarray(m, jnp.float64))


def critical_ratio(scene: Scene, m, **kw):
    """(eta/gamma at the critical state of mode m, status); differentiable (see module docstring)."""
    eta, _, code = critical_eta(scene, m, **kw)
    return eta / path_gamma(scene, eta), code


def _scene_from(params, base: dict):
    """An electric scene from flat parameters (`Jm=None` in `base` for neo-Hookean)."""
    p = dict(base)
    p.update(params)
    Jm = p.pop("Jm", None)
    return make_scene(Jm=Jm, electric=True, **p)


def sensitivity(m, *, Jm=20.0, alpha=0.0, beta=0.1, V=0.0, P=0.0, Ro=1.1, Gv=0.5, convention="consistent",
                method=OuterRiccati(), eta_max: float = 20.0):
    """Critical ratio of mode m and its derivatives with respect to beta, J_m, alpha, V, P, Ro.

    **Returns:** dict with `ratio`, `status` (int code) and `grad` (a dict over `PARAMETERS`; the
    `Jm` entry is absent for a neo-Hookean material, `Jm=None`). Derivatives are at fixed values
    of the other parameters, in the given convention; NaN where the status is not ok.
    """
    names = [k for k in PARAMETERS if not (k == "Jm" and Jm is None)]
    values = dict(Jm=Jm, alpha=alpha, beta=beta, V=V, P=P, Ro=Ro)
    x = {k: jnp.asarray(values[k], jnp.float64) for k in names}
    fixed = dict(Gv=Gv, convention=convention, Jm=None) if Jm is None else dict(Gv=Gv, convention=convention)

    def f(x):
        r, code = critical_ratio(_scene_from(x, fixed), m, method=method, eta_max=eta_max)
        return r, (r, code)

    grads, (r, code) = jax.jacfwd(f, has_aux=True)(x)
    return {"ratio": r, "status": code, "grad": grads}
