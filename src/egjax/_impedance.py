"""Surface impedance through the thickness (Eq. 53-54, 58-62) and the bifurcation residual.

The Riccati equation of Eq. 54 is integrated in t = ln R, where d ln r / dt = J_g / lambda^3 is
regular; the paper's lambda form carries J_g / (lambda (J_g - lambda^3)), singular where
lambda^3 = J_g (NOTES.md). With Z the impedance (S = Z U),

    dZ/dt = (J_g / lambda^3) (G21 + G22 Z - Z G11 - Z G12 Z),

and the base-state radial stress tau_rr, which enters G, is integrated alongside,
d tau_rr / dt = (J_g / lambda^3) 2 (tau_tt - tau_rr) (Eq. 26).

All requested modes are carried in one ODE (Z has shape (modes, n, n)): the moduli depend on
the base state only, so they are evaluated once per step for all modes.

Two starts are offered, each a strategy object:

- `OuterRiccati` (default): Z(r_o) = 0 (traction-free outer face, Eq. 61-62) integrated inwards;
  the shell bifurcates where det(Z(r_i) - Z_i) = 0, Z_i the follower-pressure impedance of
  Eq. 58. For thick shells compressed near the inner face (Gv < 1) the inner start develops a
  pole inside the shell and misses roots; the outer start does not (NOTES.md).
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
from ._moduli import moduli_principal
from ._scene import Paper, Scene
from ._stroh import stroh_blocks, stroh_electroelastic, stroh_mechanical

__all__ = [
    "METHOD_NAMES",
    "AbstractImpedanceMethod",
    "InnerRiccati",
    "OuterOrthonormal",
    "OuterRiccati",
    "Residual",
    "inner_impedance",
    "stroh_matrix",
]


def stroh_matrix(scene: Scene, state: BaseState, R, tau_rr, kappa):
    """Stroh matrix G at reference radius R (4x4 mechanical or 6x6 electroelastic, stacked over
    the shape of `kappa`), and the local base state."""
    loc = local_state(scene, R, state.lam_i, state.gamma, state.eta, state.c)
    a = jnp.stack([loc.a**-2, loc.a, loc.a])
    if scene.electric is None:
        A0 = moduli_principal(scene.material, None, a, None)
        return stroh_mechanical(A0, tau_rr, kappa), loc
    # The paper's printed values come from Eq. 57 evaluated at D_R = lambda^2 D_r (NOTES.md).
    D = loc.D * loc.lam**2 if isinstance(scene.convention, Paper) else loc.D
    A0, G0, K0 = moduli_principal(scene.material, scene.electric, a, D)
    return stroh_electroelastic(A0, G0, K0, tau_rr, kappa), loc


def inner_impedance(scene: Scene, kappa) -> Float[Array, "... n n"]:
    """Eq. 58: the incremental follower pressure on the inner face (stacked over kappa)."""
    k = jnp.asarray(kappa, jnp.float64)
    P = scene.P * jnp.ones_like(k)
    Z = jnp.stack([jnp.stack([-2.0 * P, P * k], -1), jnp.stack([P * k, -P], -1)], -2)
    if scene.electric is None:
        return Z
    return jnp.zeros(k.shape + (3, 3)).at[..., :2, :2].set(Z)


def _bound(method, scene, kappa):
    return method.blowup * (1.0 + jnp.abs(scene.P)) * (1.0 + kappa**2)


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
    Z: Float[Array, "modes n n"]  # impedance at the far face
    num_steps: Int[Array, ""]


class AbstractImpedanceMethod(eqx.Module):
    """A Riccati-based way of evaluating the bifurcation residual for one base state.

    **Arguments:**

    - `solver`: a Diffrax solver with an error estimate (default `Tsit5()`).
    - `rtol`, `atol`: tolerances of the `PIDController` for the refinement of a root.
    - `scan_rtol`: tolerance while bracketing along the path (only signs are needed there).
    - `max_steps`: Diffrax step budget; exhausting it is reported as not ok.
    - `blowup`: |Z| / (1 + kappa^2) above which the impedance has a pole inside the shell.
    """

    solver: diffrax.AbstractAdaptiveSolver = diffrax.Tsit5()
    rtol: float = eqx.field(static=True, default=1e-10)
    atol: float = eqx.field(static=True, default=1e-12)
    scan_rtol: float = eqx.field(static=True, default=1e-6)
    max_steps: int = eqx.field(static=True, default=4096)
    blowup: float = eqx.field(static=True, default=1e2)

    def _solve(self, scene, state, kappa, t0, t1, Z0, tau0, rtol, active, saveat=None):
        bound = _bound(self, scene, kappa)
        active = jnp.ones(kappa.shape, bool) if active is None else active
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(_field),
            self.solver,
            t0,
            t1,
            None,
            (Z0, tau0),
            args=(scene, state, kappa, bound, active),
            saveat=saveat if saveat is not None else diffrax.SaveAt(t1=True),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * 1e-2),
            adjoint=diffrax.ForwardMode(),
            max_steps=self.max_steps,
            throw=False,
        )
        return sol, bound

    def residual(self, scene: Scene, state: BaseState, m, *, scan: bool = False, active=None) -> Residual:
        """det of the boundary impedance mismatch for modes `m` (1-D array).

        `scan=True` uses `scan_rtol`; modes where `active` is False are not integrated (their
        value is meaningless), which lets a batched scan skip modes it has already resolved.
        """
        raise NotImplementedError


def _finish(sol, bound, D, Zfar):
    ok = (sol.result == diffrax.RESULTS.successful) & (jnp.max(jnp.abs(Zfar), axis=(-2, -1)) <= bound)
    return Residual(jnp.linalg.det(D), ok & jnp.isfinite(jnp.linalg.det(D)), Zfar, sol.stats["num_steps"])


class OuterRiccati(AbstractImpedanceMethod):
    """Z(r_o) = 0 integrated to the inner face; residual det(Z(r_i) - Z_i) (default)."""

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        rtol = self.scan_rtol if scan else self.rtol
        sol, bound = self._solve(scene, state, kappa, jnp.log(scene.Ro), 0.0, jnp.zeros_like(Zi), jnp.zeros(()), rtol, active)
        Z = sol.ys[0][-1]
        return _finish(sol, bound, Z - Zi, Z)


class InnerRiccati(AbstractImpedanceMethod):
    """Z(r_i) = Z_i (Eq. 58) integrated to the outer face; residual det Z(r_o) (Eq. 59)."""

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        rtol = self.scan_rtol if scan else self.rtol
        sol, bound = self._solve(scene, state, kappa, 0.0, jnp.log(scene.Ro), Zi, -scene.P, rtol, active)
        Z = sol.ys[0][-1]
        return _finish(sol, bound, Z, Z)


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
    the bifurcations, and no blow-up can hide a root (NOTES.md, "a root can sit next to a pole").
    """

    def residual(self, scene, state, m, *, scan=False, active=None):
        kappa = jnp.sqrt(m * (m + 1.0))
        Zi = inner_impedance(scene, kappa)
        n = Zi.shape[-1]
        active = jnp.ones(kappa.shape, bool) if active is None else active
        Phi0 = jnp.broadcast_to(jnp.concatenate([jnp.eye(n), jnp.zeros((n, n))]), kappa.shape + (2 * n, n))
        rtol = self.scan_rtol if scan else self.rtol
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(_frame_field),
            self.solver,
            jnp.log(scene.Ro),
            0.0,
            None,
            (Phi0, jnp.zeros(())),
            args=(scene, state, kappa, active),
            saveat=diffrax.SaveAt(t1=True),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * 1e-2),
            adjoint=diffrax.ForwardMode(),
            max_steps=self.max_steps,
            throw=False,
        )
        Phi = sol.ys[0][-1]
        U, S = Phi[..., :n, :], Phi[..., n:, :]
        value = jnp.linalg.det(S - Zi @ U)
        ok = (sol.result == diffrax.RESULTS.successful) & jnp.isfinite(value)
        Z = S @ jnp.linalg.pinv(U)
        return Residual(value, ok, Z, sol.stats["num_steps"])


# Names used by configuration files and the CLI (`[solver] method = "outer_riccati"`).
METHOD_NAMES = {
    "outer_riccati": "OuterRiccati",
    "inner_riccati": "InnerRiccati",
    "outer_orthonormal": "OuterOrthonormal",
}
