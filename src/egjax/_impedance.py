"""Surface impedance through the thickness (Eq. 53-54, 58-62) and the bifurcation residual.

The Riccati equation of Eq. 54 is integrated in t = ln R, where d ln r / dt = J_g / lambda^3 is
regular; the paper's lambda form carries J_g / (lambda (J_g - lambda^3)), singular where
lambda^3 = J_g. With Z the impedance (S = Z U),

    dZ/dt = (J_g / lambda^3) (G21 + G22 Z - Z G11 - Z G12 Z),

and the base-state radial stress tau_rr, which enters G, is integrated alongside,
d tau_rr / dt = (J_g / lambda^3) 2 (tau_tt - tau_rr) (Eq. 26).

All requested modes are carried in one ODE (Z has shape (modes, n, n)): the moduli depend on
the base state only, so they are evaluated once per step for all modes.

Two starts are offered, each a strategy object:

- `OuterRiccati` (default): Z(r_o) = 0 (traction-free outer face, Eq. 61-62) integrated inwards;
  the shell bifurcates where det(Z(r_i) - Z_i) = 0, Z_i the follower-pressure impedance of
  Eq. 58. For thick shells compressed near the inner face (Gv < 1) the inner start develops a
  pole inside the shell and misses roots; the outer start does not (`tests/test_critical.py`, thick shell).
- `InnerRiccati`: the paper's route, Z(r_i) = Z_i (Eq. 58) integrated outwards, residual
  det Z(r_o) (Eq. 59).

Blow-up: once |Z| of a mode exceeds `blowup` (scaled by 1 + kappa^2) that mode is frozen and
reported `ok = False` (a pole inside the shell), never as a number; the other modes go on.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ._base_state import BaseState, local_state
from ._constitutive import principal_components
from ._results import RESULTS
from ._scene import Scene
from ._stroh import stroh_at, stroh_blocks, stroh_from_components

__all__ = [
    "METHOD_NAMES",
    "AbstractImpedanceMethod",
    "InnerRiccati",
    "OuterOrthonormal",
    "OuterRiccati",
    "LambdaRiccati",
    "DeterminantShooting",
    "Residual",
    "inner_impedance",
    "stroh_matrix",
]


def stroh_matrix(scene: Scene, state: BaseState, R, tau_rr, kappa):
    """Stroh matrix G at reference radius R (4x4 mechanical or 6x6 electroelastic, stacked over
    the shape of `kappa`), and the local base state."""
    loc = local_state(scene, R, state.lam_i, state.gamma, state.eta, state.c)
    return stroh_at(stroh_from_components(_components(scene, loc), tau_rr), kappa), loc


def _components(scene: Scene, loc):
    """Moduli components of Eq. 57 at a local state (`_constitutive.principal_components`), at the
    displacement the convention chooses (the paper's printed values need D_R = lambda^2 D_r)."""
    a = jnp.stack([loc.a**-2, loc.a, loc.a])
    D = None if scene.electric is None else scene.convention.moduli_displacement(loc.D, loc.lam)
    return principal_components(scene.material, scene.electric, a, D)


def inner_impedance(scene: Scene, kappa) -> Float[Array, "... n n"]:
    """Eq. 58: the incremental follower pressure on the inner face (stacked over kappa)."""
    k = jnp.asarray(kappa, jnp.float64)
    P = scene.P * jnp.ones_like(k)
    Z = jnp.stack([jnp.stack([-2.0 * P, P * k], -1), jnp.stack([P * k, -P], -1)], -2)
    if scene.electric is None:
        return Z
    return jnp.zeros(k.shape + (3, 3)).at[..., :2, :2].set(Z)


def _stiffness(scene, state):
    """The largest Stroh coefficient (|C0|, |C1|, |C2| of `_stroh`) at the two faces: the scale
    of the moduli through the shell (the elastic stretch is monotone in R, so the stiffest point
    is a face; near Gent locking the moduli grow like 1/(1 - (I1 - 3)/J_m)^2)."""
    Cs = []
    for R in (jnp.ones(()), scene.Ro):
        loc = local_state(scene, R, state.lam_i, state.gamma, state.eta, state.c)
        Cs.append(jnp.max(jnp.abs(stroh_from_components(_components(scene, loc), jnp.zeros(())))))
    return jnp.maximum(Cs[0], Cs[1])


def _bound(method, scene, state, kappa):
    """|Z| above which the impedance of a mode has a pole inside the shell: `blowup` times the
    natural size of an impedance, (1 + |P|)(1 + kappa^2) times the stiffness scale of the state
    (so that a stiff state near Gent locking, with moduli of 1e6, is not mistaken for a pole)."""
    return method.blowup * (1.0 + jnp.abs(scene.P)) * (1.0 + kappa**2) * jnp.maximum(1.0, _stiffness(scene, state))


def _masked_rms(active, err):
    """RMS of the error over the active modes: `err` is (per-mode array (M, ...), scalar)."""
    per_mode, rest = err
    w = active.reshape(active.shape + (1,) * (per_mode.ndim - active.ndim))
    count = jnp.sum(active) * (per_mode[0].size if per_mode.ndim > active.ndim else 1) + 1
    return jnp.sqrt((jnp.sum(jnp.where(w, per_mode**2, 0.0)) + jnp.sum(rest**2)) / count)


def _field(t, y, args):
    scene, state, kappa, bound, active = args
    Z, tau = y
    G, loc = stroh_matrix(scene, state, jnp.exp(t), tau, kappa)
    G11, G12, G21, G22 = stroh_blocks(G)
    dZ = G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z
    frozen = (jnp.max(jnp.abs(Z), axis=(-2, -1)) > bound) | ~active
    dZ = jnp.where(frozen[..., None, None], 0.0, dZ)
    return loc.dlog_r * dZ, loc.dlog_r * 2.0 * loc.hoop


class Residual(eqx.Module):
    """Bifurcation residual per mode and its bookkeeping."""

    value: Float[Array, " modes"]
    ok: Bool[Array, " modes"]
    num_steps: Int[Array, ""]
    code: Int[Array, " modes"]  # RESULTS code: 0 where ok, else why the value is unusable


class AbstractImpedanceMethod(eqx.Module):
    """A Riccati-based way of evaluating the bifurcation residual for one base state.

    **Arguments:**

    - `solver`: a Diffrax solver with an error estimate (default `Tsit5()`; `OuterRiccati`: `Dopri8()`).
    - `rtol`: relative tolerance of the `PIDController` for the refinement of a root (its
      absolute tolerance is rtol/100: the impedance is O(1) in units of the moduli).
    - `scan_rtol`: tolerance while bracketing along the path (only signs are needed there).
      (Python floats are compile-time constants; pass JAX arrays to vary tolerances without
      recompiling, as the work-precision benchmark does.)
    - `max_steps`: Diffrax step budget; exhausting it is reported as not ok.
    - `blowup`: |Z| / (1 + kappa^2) above which the impedance has a pole inside the shell.
    """

    solver: diffrax.AbstractAdaptiveSolver = diffrax.Tsit5()
    rtol: float = 1e-10
    scan_rtol: float = 1e-6
    max_steps: int = eqx.field(static=True, default=4096)
    blowup: float = eqx.field(static=True, default=1e2)

    def _integrate(self, field, t0, t1, y0, args, rtol, active):
        """One Diffrax solve with this method's solver, step budget and tolerances (forward-mode
        differentiable, never raising: failures come back in `sol.result`).

        The step-size controller measures the error over the modes being integrated only
        (`_masked_rms`): frozen or inactive modes have zero error, and counting them in an RMS
        would loosen the tolerance of a one-mode solve by the square root of the mode count."""
        norm = eqx.Partial(_masked_rms, jnp.asarray(active))
        return diffrax.diffeqsolve(
            diffrax.ODETerm(field),
            self.solver,
            t0,
            t1,
            None,
            y0,
            args=args,
            saveat=diffrax.SaveAt(t1=True),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * 1e-2, norm=norm),
            adjoint=diffrax.ForwardMode(),
            max_steps=self.max_steps,
            throw=False,
        )

    def _solve(self, scene, state, kappa, t0, t1, Z0, tau0, rtol, active):
        bound = _bound(self, scene, state, kappa)
        active = jnp.ones(kappa.shape, bool) if active is None else active
        sol = self._integrate(_field, t0, t1, (Z0, tau0), (scene, state, kappa, bound, active), rtol, active)
        return sol, bound

    def residual(self, scene: Scene, state: BaseState, m, *, scan: bool = False, active=None) -> Residual:
        """det of the boundary impedance mismatch for modes `m` (1-D array).

        `scan=True` uses `scan_rtol` (`scan` may be a traced boolean); modes where `active` is False are not integrated (their
        value is meaningless), which lets a batched scan skip modes it has already resolved.
        """
        raise NotImplementedError


def _codes(ok, failure: int):
    return jnp.where(ok, 0, failure).astype(jnp.int32)


def _finish(sol, bound, D, Zfar):
    solved = sol.result == diffrax.RESULTS.successful
    bounded = jnp.max(jnp.abs(Zfar), axis=(-2, -1)) <= bound
    det = jnp.linalg.det(D)
    ok = solved & bounded & jnp.isfinite(det)
    # A frozen (blown-up) mode is a pole; a failed solve of a bounded impedance is the ODE's failure.
    code = jnp.where(ok, 0, jnp.where(bounded, RESULTS.ode_failed._value, RESULTS.riccati_blowup._value))
    return Residual(det, ok, sol.stats["num_steps"], code.astype(jnp.int32))


class OuterRiccati(AbstractImpedanceMethod):
    """Z(r_o) = 0 integrated to the inner face; residual det(Z(r_i) - Z_i) (default).

    Default solver Dopri8 (the other methods default to Tsit5): on the work-precision chart
    (benchmarks/results/work_precision.csv) it reaches errors <= 1e-10 of the critical ratio
    1.4-1.7x faster than Tsit5 in all three benchmark scenes (e.g. Ro = 2, m = 40: 2e-11 in 0.14 s
    against 3e-11 in 0.20 s at rtol 1e-10).
    """

    solver: diffrax.AbstractAdaptiveSolver = diffrax.Dopri8()

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        rtol = jnp.where(scan, self.scan_rtol, self.rtol)
        sol, bound = self._solve(scene, state, kappa, jnp.log(scene.Ro), 0.0, jnp.zeros_like(Zi), jnp.zeros(()), rtol, active)
        Z = sol.ys[0][-1]
        return _finish(sol, bound, Z - Zi, Z)


class InnerRiccati(AbstractImpedanceMethod):
    """Z(r_i) = Z_i (Eq. 58) integrated to the outer face; residual det Z(r_o) (Eq. 59)."""

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        rtol = jnp.where(scan, self.scan_rtol, self.rtol)
        sol, bound = self._solve(scene, state, kappa, 0.0, jnp.log(scene.Ro), Zi, -scene.P, rtol, active)
        Z = sol.ys[0][-1]
        return _finish(sol, bound, Z, Z)


def _outer_frame(n: int, shape) -> Float[Array, "... 2n n"]:
    """[U; S] = [I; 0]: the n solutions with a traction-free outer face (S(r_o) = 0), per mode."""
    return jnp.broadcast_to(jnp.concatenate([jnp.eye(n), jnp.zeros((n, n))]), shape + (2 * n, n))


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
    """

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        n = Zi.shape[-1]
        active = jnp.ones(kappa.shape, bool) if active is None else active
        Phi0 = _outer_frame(n, kappa.shape)
        rtol = jnp.where(scan, self.scan_rtol, self.rtol)
        sol = self._integrate(_frame_field, jnp.log(scene.Ro), 0.0, (Phi0, jnp.zeros(())),
                              (scene, state, kappa, active), rtol, active)
        Phi = sol.ys[0][-1]
        U, S = Phi[..., :n, :], Phi[..., n:, :]
        value = jnp.linalg.det(S - Zi @ U)
        ok = (sol.result == diffrax.RESULTS.successful) & jnp.isfinite(value)
        return Residual(value, ok, sol.stats["num_steps"], _codes(ok, RESULTS.ode_failed._value))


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
        rtol = jnp.where(scan, self.scan_rtol, self.rtol)
        Jg = state.gamma * state.eta**2
        singular = jnp.abs(state.lam_o - state.lam_i) <= self.singular_tol * state.lam_i
        c3 = jnp.where(singular, 1.0, state.lam_i**3 - Jg)
        lam_o = jnp.where(singular, state.lam_i * (1.0 + 1e-3), state.lam_o)
        act = jnp.ones(kappa.shape, bool) if active is None else active
        act = act & ~singular
        bound = _bound(self, scene, state, kappa)

        def field(lam, y, args):
            t = jnp.log(c3 / (lam**3 - Jg)) / 3.0
            dZ, dtau = _field(t, y, args)
            f = lam**2 / (Jg - lam**3)  # dt/d lambda; times dlog_r = J_g/lambda^3 gives Eq. 54's factor
            return f * dZ, f * dtau

        sol = self._integrate(field, lam_o, state.lam_i, (jnp.zeros_like(Zi), jnp.zeros(())),
                              (scene, state, kappa, bound, act), rtol, act)
        Z = sol.ys[0][-1]
        r = _finish(sol, bound, Z - Zi, Z)
        ok = r.ok & ~singular
        code = jnp.where(singular, RESULTS.singular_coordinate._value, r.code).astype(jnp.int32)
        return Residual(r.value, ok, r.num_steps, code)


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
    """

    max_loss: float = eqx.field(static=True, default=1e-3)

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        n = Zi.shape[-1]
        act = jnp.ones(kappa.shape, bool) if active is None else active
        Y0 = _outer_frame(n, kappa.shape)
        rtol = jnp.where(scan, self.scan_rtol, self.rtol)
        sol = self._integrate(_shoot_field, jnp.log(scene.Ro), 0.0, (Y0, jnp.zeros(())), (scene, state, kappa, act),
                              rtol, act)
        Y = sol.ys[0][-1]
        Yn = Y / jnp.linalg.norm(Y, axis=-2, keepdims=True)
        sv = jnp.linalg.svd(Yn, compute_uv=False)
        cond = sv[..., 0] / sv[..., -1]
        U, S = Y[..., :n, :], Y[..., n:, :]
        scale = jnp.prod(jnp.linalg.norm(Y, axis=-2), axis=-1)  # det of the normalised combination
        value = jnp.linalg.det(S - Zi @ U) / scale
        solved = (sol.result == diffrax.RESULTS.successful) & jnp.isfinite(value) & jnp.isfinite(cond)
        # Refinement: relative error cond * rtol of the determinant at most max_loss; scan: only the
        # sign is used, so an error below 0.1 of the value suffices.
        precise = cond * rtol <= jnp.where(scan, 0.1, self.max_loss)
        ok = solved & precise
        code = jnp.where(ok, 0, jnp.where(solved, RESULTS.precision_loss._value, RESULTS.ode_failed._value))
        return Residual(value, ok, sol.stats["num_steps"], code.astype(jnp.int32))


# Names used by configuration files and the CLI (`[solver] method = "outer_riccati"`).
METHOD_NAMES = {
    "outer_riccati": "OuterRiccati",
    "inner_riccati": "InnerRiccati",
    "outer_orthonormal": "OuterOrthonormal",
    "lambda_riccati": "LambdaRiccati",
    "determinant_shooting": "DeterminantShooting",
}
