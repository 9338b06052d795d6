"""Spherically symmetric base state of a grown, pressurised, electrified shell (Eq. 16-34).

Kinematics (Eq. 17): r^3 = r_i^3 + J_g (R^3 - R_i^3), J_g = gamma eta^2, lambda = r/R, and the
elastic deformation A = diag(a^-2, a, a) with a = lambda/eta (Eq. 16). Gauss' law gives
D_r = c/r^2, hence D_R = lambda^2 D_r = c/R^2 (Eq. 19, 34). The stresses follow from the energy by
autodiff, tau = A dOmega/dA - q I (Eq. 8), and equilibrium d tau_rr/dr = 2 (tau_tt - tau_rr)/r
with tau_rr(r_i) = -P, tau_rr(r_o) = 0 gives (Eq. 27)

    P = int_{r_i}^{r_o} 2 (tau_tt - tau_rr) dr / r.

All through-thickness integrals are taken in t = ln R (dr/r = J_g/lambda^3 dt), which stays
regular where lambda_i = lambda_o (the lambda form of Eq. 27/32 divides by J_g - lambda^3, zero
for an isotropically grown free shell), with the tanh-sinh rule of `_quadrature`.

Voltage (docs/conventions.md): `Consistent` uses V = int E_r dr with the constitutive E (Eq. 13, 64)
(for a field linear in D, c = V / int e(r) dr with e = E_r/D_r; a root find otherwise:
`_constitutive.consistent_field_constant`); `Paper` uses Eq. 29, V = int D_r dr = c (1/r_i - 1/r_o).
Dimensionless V = Vbar (Ro - 1) in units of R_i (Eq. 31).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from ._constitutive import hoop_stress
from ._kinematics import first_invariant, growth_jacobian, stretches
from ._quadrature import TanhSinh, integrate
from ._results import RESULTS, status_code
from ._scene import Scene

__all__ = [
    "BaseState",
    "base_state_at",
    "newton",
    "pressure_voltage",
    "profile",
    "local_state",
    "voltage_for_stretch",
    "base_state_for_stretch",
]


class Local(eqx.Module):
    """Base-state fields at one reference radius R."""

    lam: Float[Array, ""]
    a: Float[Array, ""]
    A: Float[Array, "3 3"]
    D: Float[Array, " 3"]  # Eulerian D (radial component D_r = c / r^2)
    dlog_r: Float[Array, ""]  # d ln r / d ln R = J_g / lambda^3
    hoop: Float[Array, ""]  # tau_tt - tau_rr
    I1: Float[Array, ""]


def local_state(scene: Scene, R, lam_i, gamma, eta, c) -> Local:
    Jg = growth_jacobian(gamma, eta)
    r, lam = stretches(R, lam_i, Jg)
    a = lam / eta
    A = jnp.diag(jnp.stack([a**-2, a, a]))
    D = jnp.stack([c / r**2, 0.0 * r, 0.0 * r])
    hoop = hoop_stress(scene.material, scene.electric, jnp.stack([a**-2, a, a]), D)
    return Local(lam=lam, a=a, A=A, D=D, dlog_r=Jg / lam**3, hoop=hoop, I1=first_invariant(a))


def _outer_stretch(scene: Scene, lam_i, gamma, eta):
    """lambda_o = r_o/R_o (Eq. 17 at R = R_o)."""
    return stretches(scene.Ro, lam_i, growth_jacobian(gamma, eta))[1]


def _locking(scene: Scene, lam_i, lam_o, eta):
    """max (I1 - 3)/J_m over the two faces (`locking_fraction`; a(R) is monotone through the
    thickness, so the faces bound it): 1 is locked, 0 for materials without a limit."""
    frac = scene.material.locking_fraction
    return jnp.maximum(frac(first_invariant(lam_i / eta)), frac(first_invariant(lam_o / eta)))


def _field_constant(scene: Scene, lam_i, gamma, eta, rule=None):
    """c in D_r = c/r^2 for the scene's voltage: the convention decides (`AbstractConvention`);
    `rule` is the through-thickness quadrature (`_quadrature.TanhSinh` by default)."""
    if scene.electric is None:
        return jnp.zeros_like(lam_i)
    return scene.convention.field_constant(scene, lam_i, gamma, eta, rule=rule)


def _pressure_from_state(scene: Scene, lam_i, gamma, eta, c, upper=None, rule=None):
    """int_{R_i}^{R} 2 (tau_tt - tau_rr) dr/r, to R = upper (default R_o), with the tanh-sinh rule
    in ln R or (to R_o) with `rule`'s nodes (`_quadrature.Lobatto`)."""
    if rule is not None and not isinstance(rule, TanhSinh) and upper is None:
        R, w = rule.shell(scene.Ro, lam_i, gamma * eta**2)
        loc = jax.vmap(lambda Rk: local_state(scene, Rk, lam_i, gamma, eta, c))(R)
        return jnp.sum(w * 2.0 * loc.hoop)
    T = jnp.log(scene.Ro if upper is None else upper)

    def f(t):
        loc = jax.vmap(lambda R: local_state(scene, R, lam_i, gamma, eta, c))(jnp.exp(t))
        return 2.0 * loc.hoop * loc.dlog_r

    return integrate(f, T)


def pressure_voltage(scene: Scene, lam_i, gamma, eta):
    """Pbar at which lambda_i is an equilibrium for the scene's Vbar (the scene's P is unused).

    This is the pressure-stretch relation of Eq. 27/32 (Fig. P&V a-c); with `V` in the scene it
    holds the voltage fixed.
    """
    c = _field_constant(scene, lam_i, gamma, eta)
    P = _pressure_from_state(scene, lam_i, gamma, eta, c)
    # at or past Gent locking there is no state, and NaN says so
    lock = _locking(scene, lam_i, _outer_stretch(scene, lam_i, gamma, eta), eta)
    return jnp.where(lock < 1.0, P, jnp.nan)


class BaseState(eqx.Module):
    """A solved base state. `result` is a `RESULTS` code."""

    lam_i: Float[Array, ""]
    lam_o: Float[Array, ""]
    gamma: Float[Array, ""]
    eta: Float[Array, ""]
    c: Float[Array, ""]
    locking: Float[Array, ""]  # max (I1 - 3)/J_m over the faces (0 for neo-Hookean)
    result: Int[Array, ""]


def _residual_and_c(lam_i, args, rule=None):
    """(F, c): the pressure residual of Eq. 27 and the field constant it was computed with."""
    scene, gamma, eta = args
    c = _field_constant(scene, lam_i, gamma, eta, rule)
    return _pressure_from_state(scene, lam_i, gamma, eta, c, rule=rule) - scene.P, c


def _residual(lam_i, args):
    return _residual_and_c(lam_i, args)[0]


def _finish(scene: Scene, lam_i, gamma, eta, converged, c=None, rule=None) -> BaseState:
    """The state at lambda_i (`c`: its field constant, if the caller has it)."""
    lam_o = _outer_stretch(scene, lam_i, gamma, eta)
    c = _field_constant(scene, lam_i, gamma, eta, rule) if c is None else c
    lock = _locking(scene, lam_i, lam_o, eta)
    ok = converged & jnp.isfinite(lam_i) & (lam_i > 0) & (lock < 1.0) & jnp.isfinite(c)
    # elementwise (lambda_i may be an array): codes chosen by jnp.where, named from the enumeration
    result = jnp.where(ok, status_code(RESULTS.ok), status_code(RESULTS.no_equilibrium))
    return BaseState(lam_i=lam_i, lam_o=lam_o, gamma=gamma, eta=eta, c=c, locking=lock, result=result)


def admissible_interval(scene: Scene, gamma, eta):
    """(lower, upper) of lambda_i for which both faces are below the Gent locking stretch
    ((0, inf) without a limit). From Eq. 17, a_o^3 = (a_i^3 - rho)/Ro^3 + rho with a = lambda/eta
    and rho = gamma/eta, increasing in a_i; the limits a_min < 1 < a_max solve
    a^-4 + 2 a^2 - 3 = J_m (uniaxial-in-r, equibiaxial-in-plane elastic stretch)."""
    Jm = getattr(scene.material, "Jm", None)
    if Jm is None:
        return jnp.zeros(()), jnp.full((), jnp.inf)
    f = lambda a: a**-4 + 2 * a * a - 3.0 - Jm
    df = lambda a: -4 * a**-5 + 4 * a
    # Newton from the dominant terms (2 a^2 for a > 1, a^-4 for a < 1): convex, monotone convergence
    # (12 steps, in a loop: the program holds one copy of the step).
    a0 = jnp.stack([jnp.sqrt((3.0 + Jm) / 2.0), (3.0 + Jm) ** -0.25])
    a_max, a_min = jax.lax.fori_loop(0, 12, lambda _, a: a - f(a) / df(a), a0)
    rho = gamma / eta
    inv = lambda ao: jnp.cbrt(jnp.maximum(scene.Ro**3 * (ao**3 - rho) + rho, 0.0))  # a_i giving a_o
    lo = jnp.maximum(a_min, inv(a_min))
    hi = jnp.minimum(a_max, inv(a_max))
    return lo * eta, hi * eta


def newton(fn, x0, lo, hi, extra0=None, *, rtol: float = 1e-13, atol: float = 1e-14, max_steps: int = 64,
           active=True):
    """Scalar Newton iteration for fn(x) -> (f, df/dx, extra), iterates clipped to [lo, hi].

    The steps and the termination are those of `optimistix.Newton(rtol, atol)` with Cauchy
    termination (stop when the step is below atol + rtol |x| and |f| below atol, or after
    `max_steps`), written out so that the loop's own last evaluation serves as the convergence
    check and the continuation's tangent: the compiled program then holds one copy of the
    pressure residual and its derivative instead of three (`_continuation.advance`).

    `extra0`: a value with the structure of `extra` (its initial value in the loop). `active=False`
    skips the iteration (a lane of a vmapped batch with nothing to solve: it does not keep the
    batch's loop running).
    Returns (x, f, df, extra, x_eval): f, df, extra are evaluated at x_eval, the last iterate
    before the final step to x; a non-finite f stops the loop (x is then NaN).
    """

    def body(c):
        x, _, _, _, _, k, _ = c
        f, df, extra = fn(x)
        new = jnp.clip(x - f / df, lo, hi)
        diff = x - new
        done = ((jnp.abs(diff) < atol + rtol * jnp.abs(new)) & (jnp.abs(f) < atol)) | ~jnp.isfinite(new)
        return new, x, f, df, extra, k + 1, done

    def cond(c):
        return ~c[6] & (c[5] < max_steps)

    x0 = jnp.asarray(x0, jnp.float64)
    nan = jnp.full_like(x0, jnp.nan)
    init = (x0, x0, nan, nan, extra0, jnp.zeros((), jnp.int32), ~jnp.asarray(active, bool))
    x, x_eval, f, df, extra, _, _ = jax.lax.while_loop(cond, body, init)
    return x, f, df, extra, x_eval


def newton_converged(scene: Scene, lam_i, f, df):
    """The corrector converged: the residual is at round-off, or the next Newton step would move
    lambda_i by less than 1e-12 of itself (near Gent locking the residual is steep, |F_lambda| ~
    1e5 and more, and a converged lambda_i leaves a residual well above 1e-9)."""
    step = jnp.abs(f / df)
    return jnp.isfinite(f) & ((jnp.abs(f) < 1e-9 * (1.0 + jnp.abs(scene.P))) | (step <= 1e-12 * jnp.abs(lam_i)))


def bounded_guess(scene: Scene, gamma, eta, lam_guess, interval=None):
    """The admissible interval of lambda_i (`interval`, if the caller has it), padded off its
    ends, and the guess clipped into it."""
    lo, hi = admissible_interval(scene, gamma, eta) if interval is None else interval
    pad = 1e-9 * jnp.where(jnp.isfinite(hi), hi - lo, 1.0)
    lo, hi = lo + pad, jnp.where(jnp.isfinite(hi), hi - pad, jnp.inf)
    return lo, hi, jnp.clip(lam_guess, lo, hi)


def base_state_at(scene: Scene, gamma, eta, lam_guess, *, rtol: float = 1e-13) -> BaseState:
    """One Newton solve (`newton`) for lambda_i at (gamma, eta), from the guess `lam_guess`.

    The iterates are kept inside the admissible interval of lambda_i (`admissible_interval`:
    past the Gent locking stretch at a face there is no state, and the residual is NaN), which
    lets Newton converge to states within a fraction of a per cent of locking. Used along a
    continuation path; `base_state` performs the continuation itself. Differentiable (forward
    and reverse mode) by the implicit function theorem: no derivative passes through the iterations.
    """
    sg = jax.lax.stop_gradient
    args = sg((scene, gamma, eta))
    lo, hi, guess = bounded_guess(*args, sg(lam_guess))

    def fn(lam):
        f, df = jax.jvp(lambda l: _residual(l, args), (lam,), (jnp.ones_like(lam),))
        return f, df, None

    lam0, f, df, _, _ = newton(fn, guess, lo, hi, rtol=rtol)
    # Differentiable by the implicit function theorem, as a root find should be: the value is
    # lambda_i itself (the numerator is zero), the derivative that of one Newton step with F_lambda
    # frozen, -F_theta / F_lambda.
    F = _residual(lam0, (scene, gamma, eta))
    lam_i = lam0 - (F - sg(F)) / jnp.where(df != 0, df, 1.0)
    return _finish(scene, lam_i, gamma, eta, newton_converged(scene, lam0, f, df))


def profile(scene: Scene, state: BaseState, n: int = 41, *, R=None):
    """Fields on n reference radii from the inner to the outer face (or at the radii `R`).

    Returns a dict of arrays: R, r, lambda, a (= lambda/eta), tau_rr, tau_tt, D_r, D_R.
    tau_rr(R) = -P + int_{R_i}^{R} 2 (tau_tt - tau_rr) dr/r (Eq. 28), tau_tt = tau_rr + hoop.
    """
    R = jnp.linspace(1.0, scene.Ro, n) if R is None else R
    loc = jax.vmap(lambda Rk: local_state(scene, Rk, state.lam_i, state.gamma, state.eta, state.c))(R)
    cum = jax.vmap(lambda Rk: _pressure_from_state(scene, state.lam_i, state.gamma, state.eta, state.c, upper=Rk))(R)
    tau_rr = cum - scene.P
    return {
        "R": R,
        "r": loc.lam * R,
        "lambda": loc.lam,
        "a": loc.a,
        "tau_rr": tau_rr,
        "tau_tt": tau_rr + loc.hoop,
        "D_r": loc.D[:, 0],
        "D_R": state.c / R**2,
    }


def voltage_for_stretch(scene: Scene, lam_i, gamma=1.0, eta=1.0):
    """Vbar at which lambda_i is an equilibrium under the scene's pressure (Fig. P&V d-f).

    For an energy quadratic in D_g (Eq. 30; a dielectric with `linear` fields) the field constant c
    is linear in V at fixed lambda_i and the electric part of the pressure quadratic:
    P(V) = p0 - (p0 - p1) V^2 with p0, p1 the pressures at V = 0 and 1. Otherwise (a saturating
    dielectric) that quadratic's root starts Newton on P(V) = P (the derivative by forward-mode
    autodiff). Returns NaN where no real voltage holds the state.
    """
    if scene.electric is None:
        raise ValueError("voltage_for_stretch needs a scene with electric coupling (alpha, beta)")

    def pressure(V):
        return pressure_voltage(eqx.tree_at(lambda s: s.V, scene, V), lam_i, gamma, eta)

    p0, p1 = pressure(jnp.zeros(())), pressure(jnp.ones(()))
    x = (p0 - scene.P) / (p0 - p1)
    V = jnp.where(x >= 0, jnp.sqrt(jnp.abs(x)), jnp.nan)
    if type(scene.electric).linear:
        return V

    def step(_, v):
        f, df = jax.jvp(pressure, (v,), (jnp.ones_like(v),))
        return v - (f - scene.P) / df

    Vn = jax.lax.fori_loop(0, 30, step, jnp.where(jnp.isfinite(V), V, 0.0))
    ok = jnp.isfinite(V) & (Vn >= 0) & (jnp.abs(pressure(Vn) - scene.P) <= 1e-10 * (1.0 + jnp.abs(scene.P)))
    return jnp.where(ok, Vn, jnp.nan)


def base_state_for_stretch(scene: Scene, lam_i, gamma=1.0, eta=1.0) -> tuple[Float[Array, ""], BaseState]:
    """The state with inner stretch `lam_i` under the scene's pressure, and the Vbar that holds it.

    Returns `(Vbar, state)`; the state's `result` is `no_equilibrium` where no real voltage holds
    `lam_i` (and `gent_locking` checks apply as in `base_state`). The scene's own V is unused."""
    lam_i = jnp.asarray(lam_i, jnp.float64)
    gamma = jnp.asarray(gamma, jnp.float64)
    eta = jnp.asarray(eta, jnp.float64)
    V = voltage_for_stretch(scene, lam_i, gamma, eta)
    sc = eqx.tree_at(lambda s: s.V, scene, jnp.where(jnp.isfinite(V), V, 0.0))
    st = _finish(sc, lam_i, gamma, eta, jnp.isfinite(V))
    # a prescribed stretch at or past the locking stretch is Gent locking, not a missing voltage
    locked = jnp.where(st.locking >= 1.0, status_code(RESULTS.gent_locking), st.result)
    st = eqx.tree_at(lambda s: s.result, st, locked)
    ok = st.result == status_code(RESULTS.ok)
    return jnp.where(ok, V, jnp.nan), eqx.tree_at(lambda s: (s.lam_i, s.lam_o, s.c), st,
                                                   (jnp.where(ok, st.lam_i, jnp.nan), jnp.where(ok, st.lam_o, jnp.nan),
                                                    jnp.where(ok, st.c, jnp.nan)))
