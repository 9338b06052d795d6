"""Derivatives of the critical growth by implicit differentiation at the root (issue: sensitivity).

At a critical state the residual g(eta, theta) = 0 (Eq. 59 via `OuterRiccati`, with lambda_i(eta,
theta) from the base-state equation), so by the implicit function theorem

    d eta_cr / d theta = - (dg/d theta) / (dg/d eta).

`critical_eta` is a `jax.custom_jvp` whose rule evaluates the full Jacobian of g with respect to
(eta, scene) by forward mode (Diffrax `ForwardMode`; for lambda_i, `base_state_at`'s root written as
one Newton step with F_lambda frozen, whose derivative is the implicit one)
as a *primal* computation, and returns the tangent as a dot product of that Jacobian with the
input tangents. The tangent map is therefore linear in the tangents with coefficients that do not
depend on them, so JAX can transpose it: both `jax.jacfwd` and `jax.grad` work, and neither
differentiates through the solver's iterations. Where the status is not ok the derivative is NaN.

The extreme CGR is a max/min over m (Eq. 63): its derivative is the derivative at m_cr, and it
jumps where m_cr changes (`Extreme.gap` small).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from ._api import canonical_scene, check_modes, critical_modes, solve_point, solve_points
from ._base_state import base_state_at
from ._defaults import SCENE
from ._energies import energy_of, parameters_of
from ._kinematics import path_gamma
from ._methods import AbstractImpedanceMethod, OuterRiccati
from ._programs import _configure, prepare, run
from ._results import CODES, RESULTS, status_code
from ._scene import Scene, make_scene
from ._search import GrowthSearch
from ._settings import replace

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


def _forward(scene: Scene, m, method, search):
    c = critical_modes(scene, jnp.asarray(m)[None], method=method, search=search)
    return c.eta[0], c.lam_i[0], c.result[0]


def _jacobian_method(method):
    """The method the Jacobian at the root is evaluated with: the given one, else the reference
    `OuterRiccati` (the root itself comes from the search's default method; the derivative
    -g_theta/g_eta is that of the residual, to the accuracy of either method)."""
    return OuterRiccati() if method is None else method


@eqx.filter_jit
def _root_jacobian(scene: Scene, m, eta, lam, method):
    """(dg/d eta, dg/d scene) of the bifurcation residual g at the critical state (forward mode,
    a primal computation: nothing here differentiates the solver's iterations).

    g depends on the scene also through lambda_i(eta, scene), the root of the pressure residual F
    (Eq. 27). Its derivative is the implicit one, -F_theta / F_lambda, which `base_state_at`
    carries: its Newton iterations see no derivatives, and the root is then written as one Newton
    step with F_lambda frozen, whose value is lambda_i and whose derivative is the implicit one.
    (Differentiating through Optimistix' root find would do the same, but puts host callbacks
    into the program, which then cannot be cached.)"""
    lam0 = jax.lax.stop_gradient(jnp.where(jnp.isfinite(lam), lam, 1.0))

    def g(e, sc):
        st = base_state_at(sc, path_gamma(sc, e), e, lam0)
        return method.residual(sc, st, jnp.asarray(m, jnp.float64)[None]).value[0]

    e0 = jax.lax.stop_gradient(jnp.where(jnp.isfinite(eta), eta, 1.0))
    return jax.jacfwd(g, argnums=(0, 1))(e0, jax.lax.stop_gradient(scene))


def _named(grad_scene: Scene) -> dict:
    """Scene-shaped derivatives as a dict over parameter names: Ro, P, V, Gv, then the material's and
    the dielectric's parameters by their registry labels (`Jm`, `c2`, `ogden_mu1`, ..., `alpha`,
    `beta`, `gamma6`, `d_sat`; a user energy's by its own field names)."""
    out = dict(Ro=grad_scene.Ro, P=grad_scene.P, V=grad_scene.V, Gv=grad_scene.Gv)
    out.update(parameters_of(grad_scene.material))
    if grad_scene.electric is not None:
        out.update(parameters_of(grad_scene.electric))
    return out


@jax.custom_jvp
def _eta_cr(scene, m, method, search):
    return _forward(scene, m, method, search)


@_eta_cr.defjvp
def _eta_cr_jvp(primals, tangents):
    scene, m, method, search = primals
    dscene = tangents[0]
    eta, lam, code = _forward(scene, m, method, search)
    g_eta, g_sc = _root_jacobian(scene, m, eta, lam, _jacobian_method(method))
    leaves_j = jax.tree.leaves(eqx.filter(g_sc, eqx.is_inexact_array))
    leaves_t = jax.tree.leaves(eqx.filter(dscene, eqx.is_inexact_array))
    dg = sum(jnp.sum(a * b) for a, b in zip(leaves_j, leaves_t, strict=True))
    deta = jnp.where(code == status_code(RESULTS.ok), -dg / g_eta, jnp.nan)
    return (eta, lam, code), (deta, jnp.zeros_like(lam), jax.custom_derivatives.zero_from_primal(code))


def critical_eta(scene: Scene, m, *, method=None, search: GrowthSearch | None = None, **settings):
    """(eta_cr, lambda_i, status) of mode m; differentiable in the scene's array leaves.

    Only eta_cr carries derivatives (lambda_i is returned for information). The derivative is the
    implicit-function-theorem rule of the module docstring (forward and reverse mode). `method`:
    the search's method (default: that of `critical_ratios`); the Jacobian at the root is taken
    with it, or with `OuterRiccati` by default (`_jacobian_method`)."""
    search = replace(GrowthSearch() if search is None else search, **settings)  # e.g. eta_max=20.0
    method = jax.tree.map(jax.lax.stop_gradient, method)
    search = jax.tree.map(jax.lax.stop_gradient, search)
    return _eta_cr(scene, jnp.asarray(m, jnp.float64), method, search)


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


def _ratio_derivatives(scene: Scene, m, eta, lam, method) -> dict:
    """d(eta/gamma)/d(parameter) at the critical state (eta, lambda_i) of mode m, by parameter name.

    The ratio rho = eta/gamma(eta, scene) moves with the root and with the path itself:
    d rho/d theta = rho_eta d eta/d theta + rho_theta, where d eta/d theta = -g_theta/g_eta (the
    implicit function theorem at g = 0, `_root_jacobian`)."""
    g_eta, g_sc = _root_jacobian(scene, m, eta, lam, method)
    e0 = jnp.where(jnp.isfinite(eta), eta, 1.5)
    r_eta, r_sc = jax.jacfwd(lambda e, sc: e / path_gamma(sc, e), argnums=(0, 1))(e0, scene)
    d = jax.tree.map(lambda gs, rs: -r_eta * gs / g_eta + rs,
                     eqx.filter(g_sc, eqx.is_inexact_array), eqx.filter(r_sc, eqx.is_inexact_array))
    return {f"d_{k}": v for k, v in _named(d).items()}


def sensitivity(m, *, Jm=SCENE["Jm"], alpha=SCENE["alpha"], beta=SCENE["beta"], V=SCENE["V"], P=SCENE["P"],
                Ro=SCENE["Ro"], Gv=SCENE["Gv"], convention=SCENE["convention"],
                material=None, electric=None, scene: Scene | None = None, method=None,
                search: GrowthSearch | None = None, progress=None, **settings):
    """Critical ratio of mode m and its derivatives with respect to every parameter of the scene.

    The search of `critical_ratios` (its kernels, shared with every job of the scene's structure)
    and one compiled program for the Jacobian at the root, compiled side by side. `method`: the
    search's (default: that of `critical_ratios`); the Jacobian is taken with it, or with
    `OuterRiccati` by default. The scene is
    `scene` if given (the flat parameters are then not used), else `make_scene` of the flat
    parameters (defaults: the default scene's, `egjax.DEFAULT_SCENE`, as `egjax sensitivity`),
    electric even at V = 0 so that the coupling's derivatives exist: `material` (an
    `AbstractMaterial`, replacing `Jm`) and `electric` (an `AbstractDielectric`, replacing `alpha`,
    `beta`; False for no field) select another energy, as in `make_scene`.

    **Returns:** dict with `ratio`, `result` (a status code, `status_name` gives its name) and
    `grad` (a dict over parameter names:
    `PARAMETERS` for the Gent model with the paper's coupling, the `Jm` entry absent for a
    neo-Hookean material, `Jm=None`; `c2`, `ogden_mu1`, `gamma6`, `d_sat`, ... for other energies).
    Derivatives are at fixed values of the other parameters, in the given convention; NaN where the
    status is not ok.
    """
    search = replace(GrowthSearch() if search is None else search, **settings)  # e.g. eta_max=20.0
    if scene is None:
        scene = make_scene(Jm=Jm, alpha=alpha, beta=beta, V=V, P=P, Ro=Ro, Gv=Gv, convention=convention,
                           material=material, electric=True if electric is None else electric)
    scene = canonical_scene(scene)
    if float(m) != int(m):
        raise ValueError(f"m must be an integer >= 2; got {m!r}")
    check_modes([int(m)])
    mf = jnp.asarray(float(m))
    jac_method = _jacobian_method(method)
    # Two programs: the critical-ratio program (shared with `egjax cgr` and every other job of this
    # scene structure and mode bucket) and the Jacobian at the root. A cold start compiles the
    # second on another thread while the first compiles and runs (two cores: about half the wait).
    _configure()
    with ThreadPoolExecutor(1) as pool:
        jac = pool.submit(prepare, "ratio_jacobian", _ratio_derivatives, scene, mf, jnp.ones(()), jnp.ones(()),
                          jac_method)
        crit = solve_point(scene, [int(m)], method=method, search=search, progress=progress)
        jac.result()
    eta, lam, code = crit["eta"][0], crit["lam_i"][0], crit["result"][0]
    ok = code == status_code(RESULTS.ok)
    out = run("ratio_jacobian", _ratio_derivatives, scene, mf, jnp.where(ok, eta, 1.5), jnp.where(ok, lam, 1.0),
              jac_method)
    order = [k for k in PARAMETERS if f"d_{k}" in out] + sorted(k[2:] for k in out if k.startswith("d_")
                                                                and k[2:] not in PARAMETERS and k != "d_Gv")
    grad = {k: jnp.where(ok, out[f"d_{k}"], jnp.nan) for k in order}
    return {"ratio": crit["ratio"][0], "result": code, "grad": grad}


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


def _extreme(scene, modes, method, search, tie_rtol, progress=None) -> dict:
    """The extreme over `modes` by the host search, and the derivatives of the critical ratio of
    m_cr at its root (the Jacobian program)."""
    return _extremes([scene], modes, method, search, tie_rtol, progress)[0]


def _extremes(scenes, modes, method, search, tie_rtol, progress=None) -> list[dict]:
    """`_extreme` of several scenes of one structure: one batched search, a Jacobian per scene."""
    m = check_modes(modes)
    scenes = [canonical_scene(sc) for sc in scenes]
    jac_method = _jacobian_method(method)
    with ThreadPoolExecutor(1) as pool:  # the Jacobian compiles while the search runs
        jac = pool.submit(prepare, "ratio_jacobian", _ratio_derivatives, scenes[0], jnp.ones(()), jnp.ones(()),
                          jnp.ones(()), jac_method)
        crit = solve_points(scenes, m, method=method, search=search, progress=progress)
        jac.result()
    rows = []
    for i, sc in enumerate(scenes):
        code, m_cr = int(crit["extreme_result"][i]), int(crit["extreme_m"][i])
        ok = code == CODES.ok
        j = int(np.flatnonzero(m == m_cr)[0]) if ok else 0
        eta, lam = float(crit["eta"][i, j]), float(crit["lam_i"][i, j])
        ratio, gap = crit["extreme_ratio"][i], crit["extreme_gap"][i]
        d = run("ratio_jacobian", _ratio_derivatives, sc, jnp.asarray(float(m[j])), jnp.asarray(eta if ok else 1.5),
                jnp.asarray(lam if ok else 1.0), jac_method)
        out = dict(ratio=ratio, m=crit["extreme_m"][i], result=np.int32(code), gap=gap,
                   near_tie=bool(ok and gap < tie_rtol * abs(ratio)))
        out.update({k: (np.asarray(v) if ok else np.nan) for k, v in d.items()})
        rows.append(out)
    return rows


def extreme_sensitivity(
    scene: Scene,
    modes,
    *,
    method: AbstractImpedanceMethod | None = None,
    search: GrowthSearch | None = None,
    tie_rtol: float = 1e-3,
    progress=None,
    **settings,
) -> ExtremeSensitivity:
    """Extreme CGR over `modes` and its derivatives (all scene parameters).

    The critical states of all modes come from the search of `critical_ratios` (`method`, default
    its default method); the derivative is taken at m_cr by the implicit function theorem (module
    docstring), with `method` or by default `OuterRiccati`. See `ExtremeSensitivity` for `near_tie`.
    """
    search = replace(GrowthSearch() if search is None else search, **settings)  # e.g. eta_max=20.0
    out = _extreme(scene, modes, method, search, tie_rtol, progress)
    grad = {k[2:]: jnp.asarray(out[k]) for k in out if k.startswith("d_")}
    a = {k: jnp.asarray(out[k]) for k in ("ratio", "m", "result", "gap", "near_tie")}
    return ExtremeSensitivity(**a, grad=grad)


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


def sensitivity_map(
    scene: Scene,
    modes,
    betas,
    Jms,
    *,
    method: AbstractImpedanceMethod | None = None,
    search: GrowthSearch | None = None,
    tie_rtol: float = 1e-3,
    progress=None,
    **settings,
) -> SensitivityMap:
    """d(extreme CGR)/d(beta) and d(extreme CGR)/d(J_m) over the grid `betas` x `Jms`.

    `scene` fixes the other parameters; it must be electric (a `beta` to vary) with a Gent
    material (a `J_m` to vary). Every grid point runs the program of `extreme_sensitivity`
    (compiled once; new values never recompile).
    """
    if scene.electric is None:
        raise ValueError("sensitivity_map needs an electric scene (beta is varied): give V > 0 or electric=True")
    entry = energy_of(scene.material)
    if entry is None or "Jm" not in entry.keys:
        name = type(scene.material).__name__ if entry is None else entry.name
        raise ValueError(f"sensitivity_map varies J_m: it needs a Gent material (gent or gent-gent); got {name}")
    betas = np.atleast_1d(np.asarray(betas, np.float64))
    Jms = np.atleast_1d(np.asarray(Jms, np.float64))
    if not bool(np.all(betas >= 0)):
        raise ValueError(f"betas must be >= 0; got {betas}")
    if not bool(np.all(Jms > 0)):
        raise ValueError(f"Jms must be > 0; got {Jms}")
    search = replace(GrowthSearch() if search is None else search, **settings)  # e.g. eta_max=20.0
    scenes = [eqx.tree_at(lambda s: (s.electric.beta, s.material.Jm), scene, (jnp.asarray(b), jnp.asarray(J)))
              for b in betas for J in Jms]
    rows = _extremes(scenes, modes, method, search, tie_rtol, progress)
    shape = (betas.size, Jms.size)
    grid = lambda k: jnp.asarray(np.array([np.asarray(r[k]) for r in rows]).reshape(shape))
    return SensitivityMap(beta=jnp.asarray(betas), Jm=jnp.asarray(Jms), ratio=grid("ratio"), m=grid("m"),
                          result=grid("result"), gap=grid("gap"), near_tie=grid("near_tie"),
                          dratio_dbeta=grid("d_beta"), dratio_dJm=grid("d_Jm"))
