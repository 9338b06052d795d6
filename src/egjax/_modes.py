"""Incremental displacement field at a critical state (Eq. 60-62).

Following Eq. 61-62, the outer-face impedance Z_o (Z_o(r_o) = 0) is integrated inwards together
with the propagator Psi of the displacement equation dU/dt = (J_g/lambda^3)(G11 + G12 Z_o) U,
Psi(r_o) = I. At the inner face the mode satisfies (Z_o(r_i) - Z_i) U(r_i) = 0, so U(r_i) is the
null vector of that matrix and U(r) = Psi(r) Psi(r_i)^-1 U(r_i). (docs/conventions.md: Eq. 62 prints the
third component with a wrong sign; it is not used here, the null vector is computed directly.)
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._continuation import base_state
from ._defaults import RTOL
from ._impedance import inner_impedance, stroh_matrix
from ._kinematics import path_gamma
from ._methods import Integrator
from ._scene import Scene
from ._stroh import stroh_blocks

__all__ = ["ModeShape", "mode_shape"]


class ModeShape(eqx.Module):
    """The incremental field of mode m through the thickness, inner face first.

    `Y` is the Stroh vector [U, V, r D_r; r S_rr, r S_rt, Xi] (Eq. 48, 52; [U, V; r S_rr, r S_rt]
    without field) at the reference radii `R`, with the tractions from the outer impedance,
    S = Z_o U (so S(r_o) = 0), normalised to max |U| = 1."""

    R: Float[Array, " n"]
    U: Float[Array, " n"]  # radial amplitude, max |U| = 1
    V: Float[Array, " n"]  # hoop amplitude (same normalisation)
    K_uv: Float[Array, ""]  # U(r_o)/V(r_o), Eq. 60
    smallest_singular_value: Float[Array, ""]  # of Z_o(r_i) - Z_i relative to its norm (0 at a root)
    Y: Float[Array, "n s"] = None  # full Stroh vector at R


def _field(t, y, args):
    scene, state, kappa = args
    Z, Psi, tau = y
    G, loc = stroh_matrix(scene, state, jnp.exp(t), tau, kappa)
    G11, G12, G21, G22 = stroh_blocks(G)
    dZ = G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z
    dPsi = (G11 + G12 @ Z) @ Psi
    return loc.dlog_r * dZ, loc.dlog_r * dPsi, loc.dlog_r * 2.0 * loc.hoop


def mode_shape(scene: Scene, eta, m, *, n: int = 41, rtol: float = RTOL) -> ModeShape:
    """Mode m at growth eta on the scene's path (normally the critical eta of that mode)."""
    eta = jnp.asarray(eta, jnp.float64)
    state = base_state(scene, path_gamma(scene, eta), eta)
    kappa = jnp.sqrt(m * (m + 1.0))
    Zi = inner_impedance(scene, kappa)
    k = Zi.shape[-1]
    T = jnp.log(scene.Ro)
    ts = jnp.linspace(T, 0.0, n)
    integ = Integrator(solver=diffrax.Tsit5(), rtol=rtol, max_steps=8192)
    sol = integ.solve(_field, T, 0.0, (jnp.zeros((k, k)), jnp.eye(k), jnp.zeros(())), (scene, state, kappa), rtol,
                      saveat=diffrax.SaveAt(ts=ts))
    Z, Psi, _ = sol.ys
    Mi = Z[-1] - Zi
    _, s, vh = jnp.linalg.svd(Mi)
    u_i = vh[-1]
    U = jax.vmap(lambda P: P @ jnp.linalg.solve(Psi[-1], u_i))(Psi)  # ordered outer -> inner
    S = jnp.einsum("nij,nj->ni", Z, U)
    U, S = U[::-1], S[::-1]
    scale = U[jnp.argmax(jnp.abs(U[:, 0])), 0]
    U, S = U / scale, S / scale
    return ModeShape(R=jnp.exp(ts[::-1]), U=U[:, 0], V=U[:, 1], K_uv=U[-1, 0] / U[-1, 1],
                     smallest_singular_value=s[-1] / s[0], Y=jnp.concatenate([U, S], axis=1))
