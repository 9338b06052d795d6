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
from jaxtyping import Array, Bool, Float, Int

from ._base_state import base_state_at
from ._critical import critical_modes, extreme, path_gamma
from ._impedance import AbstractImpedanceMethod, OuterRiccati
from ._results import RESULTS
from ._scene import Gent, Scene, make_scene

__all__ = [
    "ExtremeSensitivity",
    "SensitivityMap",
    "critical_eta",
    "critical_ratio",
    "extreme_sensitivity",
    "sensitivity",
    "sensitivity_map",
    "PARAMETERS",
]

PARAMETERS = ("beta", "Jm", "alpha", "V", "P", "Ro")


def _forward(scene: Scene, m, method, eta_max):
    c = critical_modes(scene, jnp.asarray(m)[None], method=method, eta_max=eta_max)
    return c.eta[0], c.lam_i[0], c.result[0]


def _root_jacobian(scene: Scene, m, eta, lam, method):
    """(dg/d eta, dg/d scene) of the bifurcation residual g at the critical state (forward mode,
    a primal computation: nothing here differentiates the solver's iterations)."""
    lam0 = jax.lax.stop_gradient(jnp.where(jnp.isfinite(lam), lam, 1.0))

    def g(e, sc):
        st = base_state_at(sc, path_gamma(sc, e), e, lam0)
        return method.residual(sc, st, jnp.asarray(m, jnp.float64)[None]).value[0]

    e0 = jax.lax.stop_gradient(jnp.where(jnp.isfinite(eta), eta, 1.0))
    return jax.jacfwd(g, argnums=(0, 1))(e0, jax.lax.stop_gradient(scene))


def _named(grad_scene: Scene) -> dict:
    """Scene-shaped derivatives as a dict over the CLI's parameter names."""
    out = dict(Ro=grad_scene.Ro, P=grad_scene.P, V=grad_scene.V, Gv=grad_scene.Gv)
    if isinstance(grad_scene.material, Gent):
        out["Jm"] = grad_scene.material.Jm
    if grad_scene.electric is not None:
        out["alpha"] = grad_scene.electric.alpha
        out["beta"] = grad_scene.electric.beta
    return out


def _make(method, eta_max):
    @jax.custom_jvp
    def eta_cr(scene, m):
        return _forward(scene, m, method, eta_max)

    @eta_cr.defjvp
    def _jvp(primals, tangents):
        scene, m = primals
        dscene, _ = tangents
        eta, lam, code = _forward(scene, m, method, eta_max)
        g_eta, g_sc = _root_jacobian(scene, m, eta, lam, method)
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


class ExtremeSensitivity(eqx.Module):
    """The extreme CGR (Eq. 63), its mode and its derivatives with respect to the parameters.

    The extreme is a max (Gv < 1) or min (Gv > 1) over m, so its derivative is that of the
    critical ratio of m_cr alone; it jumps where m_cr changes. `gap` is the distance to the
    runner-up mode and `near_tie` flags gap < tie_rtol |ratio|: there a small parameter change can
    switch m_cr and the derivative only holds on one side.
    """

    ratio: Float[Array, "..."]
    m: Int[Array, "..."]
    result: Int[Array, "..."]
    gap: Float[Array, "..."]
    near_tie: Bool[Array, "..."]
    grad: dict  # parameter name -> d(extreme ratio)/d(parameter); NaN where result is not ok


def _extreme_sensitivity(scene, modes, method, n_scan, eta_max, tie_rtol):
    modes = jnp.asarray(modes)
    crit = critical_modes(scene, modes, method=method, n_scan=n_scan, eta_max=eta_max)
    ext = extreme(scene, crit, modes)
    ok = ext.result == RESULTS.ok._value
    i = jnp.argmax(jnp.where(ok, modes == ext.m, jnp.arange(modes.shape[0]) == 0))
    eta, lam, m = crit.eta[i], crit.lam_i[i], modes[i].astype(jnp.float64)
    g_eta, g_sc = _root_jacobian(scene, m, eta, lam, method)
    e0 = jnp.where(ok, eta, 1.5)

    def ratio(e, sc):
        return e / path_gamma(sc, e)

    r_eta, r_sc = jax.jacfwd(ratio, argnums=(0, 1))(e0, scene)
    # d rho/d theta = rho_eta d eta/d theta + rho_theta, with d eta/d theta = -g_theta/g_eta (IFT).
    d = jax.tree.map(lambda gs, rs: jnp.where(ok, -r_eta * gs / g_eta + rs, jnp.nan),
                     eqx.filter(g_sc, eqx.is_inexact_array), eqx.filter(r_sc, eqx.is_inexact_array))
    return ExtremeSensitivity(ratio=ext.ratio, m=ext.m, result=ext.result, gap=ext.gap,
                              near_tie=ok & (ext.gap < tie_rtol * jnp.abs(ext.ratio)), grad=_named(d))


_extreme_sensitivity_jit = eqx.filter_jit(_extreme_sensitivity)


def extreme_sensitivity(
    scene: Scene,
    modes,
    *,
    method: AbstractImpedanceMethod = OuterRiccati(),
    n_scan: int = 48,
    eta_max: float = 20.0,
    tie_rtol: float = 1e-3,
) -> ExtremeSensitivity:
    """Extreme CGR over `modes` and its derivatives (all scene parameters), in one compiled call.

    The critical states of all modes come from `critical_modes`; the derivative is taken at m_cr
    by the implicit function theorem (module docstring). See `ExtremeSensitivity` for `near_tie`.
    """
    return _extreme_sensitivity_jit(scene, jnp.atleast_1d(jnp.asarray(modes)), method, n_scan, eta_max, tie_rtol)


class SensitivityMap(eqx.Module):
    """Extreme CGR and d(CGR)/d(beta), d(CGR)/d(J_m) over a (beta, J_m) grid (arrays (nb, nJ))."""

    beta: Float[Array, " nb"]
    Jm: Float[Array, " nJ"]
    ratio: Float[Array, "nb nJ"]
    m: Int[Array, "nb nJ"]
    result: Int[Array, "nb nJ"]
    gap: Float[Array, "nb nJ"]
    near_tie: Bool[Array, "nb nJ"]
    dratio_dbeta: Float[Array, "nb nJ"]
    dratio_dJm: Float[Array, "nb nJ"]


@eqx.filter_jit
def _map(scene, modes, betas, Jms, method, n_scan, eta_max, tie_rtol, batch):
    B, J = jnp.meshgrid(betas, Jms, indexing="ij")

    def one(bj):
        sc = eqx.tree_at(lambda s: (s.electric.beta, s.material.Jm), scene, (bj[0], bj[1]))
        return _extreme_sensitivity(sc, modes, method, n_scan, eta_max, tie_rtol)

    out = jax.lax.map(one, jnp.stack([B.ravel(), J.ravel()], -1), batch_size=batch)
    out = jax.tree.map(lambda x: x.reshape(B.shape), out)
    return SensitivityMap(beta=betas, Jm=Jms, ratio=out.ratio, m=out.m, result=out.result, gap=out.gap,
                          near_tie=out.near_tie, dratio_dbeta=out.grad["beta"], dratio_dJm=out.grad["Jm"])


def sensitivity_map(
    scene: Scene,
    modes,
    betas,
    Jms,
    *,
    method: AbstractImpedanceMethod = OuterRiccati(),
    n_scan: int = 48,
    eta_max: float = 20.0,
    tie_rtol: float = 1e-3,
    batch: int | None = None,
) -> SensitivityMap:
    """d(extreme CGR)/d(beta) and d(extreme CGR)/d(J_m) over the grid `betas` x `Jms`.

    `scene` fixes the other parameters; it must be electric (a `beta` to vary) with a Gent
    material (a `J_m` to vary). Grid points are vmapped `batch` at a time (`jax.lax.map`; default
    1 on CPU, where a vmapped adaptive solve waits for its slowest lane, all at once elsewhere).
    """
    if scene.electric is None:
        raise ValueError("sensitivity_map needs an electric scene (beta is varied): give V > 0 or electric=True")
    if not isinstance(scene.material, Gent):
        raise ValueError("sensitivity_map needs a Gent material (J_m is varied); got a neo-Hookean scene")
    betas = jnp.atleast_1d(jnp.asarray(betas, jnp.float64))
    Jms = jnp.atleast_1d(jnp.asarray(Jms, jnp.float64))
    if not bool(jnp.all(betas >= 0)):
        raise ValueError(f"betas must be >= 0; got {betas}")
    if not bool(jnp.all(Jms > 0)):
        raise ValueError(f"Jms must be > 0; got {Jms}")
    if batch is None:
        batch = 1 if jax.default_backend() == "cpu" else None
    modes = jnp.atleast_1d(jnp.asarray(modes))
    return _map(scene, modes, betas, Jms, method, n_scan, eta_max, tie_rtol, batch)
