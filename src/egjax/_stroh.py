"""Dimensionless Stroh matrix of axisymmetric perturbations (Eq. 52, Appendix B Eq. A1-A2).

The Stroh vector is Y = [U, V, r D_r; r S_rr, r S_rt, Xi] (Eq. 48, 52) and dY/dr = G Y / r. The
blocks are assembled from the moduli of `_moduli` (never hand-typed), the base-state radial
stress tau_rr and kappa = sqrt(m (m + 1)). q-bar is taken from Eq. A2,
q = A0_1212 - A0_1221 - tau_rr; with moduli at the Eulerian D this is the Lagrange multiplier of
the base state (NOTES.md). A mechanical scene uses the 4x4 system (U, V; r S_rr, r S_rt): the
same formulas with the electric rows and columns absent.

`kappa` may be an array: the matrices are then stacked over its shape (all modes share one set
of moduli, which do not depend on m).
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = ["stroh_mechanical", "stroh_electroelastic", "stroh_blocks"]


def _mech_coefficients(A0, tau):
    q = A0[0, 1, 0, 1] - A0[0, 1, 1, 0] - tau
    Lam = 2 * A0[0, 0, 0, 0] - 4 * A0[0, 0, 1, 1] + A0[1, 1, 1, 1] + A0[1, 1, 2, 2] + 3 * q
    Delta = 2 * A0[0, 0, 1, 1] - A0[0, 0, 0, 0] - A0[1, 1, 1, 1] - 2 * q
    Ups = A0[1, 1, 1, 1] - A0[1, 1, 2, 2] + q
    return Lam, Delta, Ups


def _mat(rows, k):
    """Stack a nested list of scalars/arrays broadcast to k's shape into (..., n, n)."""
    rows = [jnp.stack([jnp.broadcast_to(e, k.shape) for e in row], axis=-1) for row in rows]
    return jnp.stack(rows, axis=-2)


def stroh_mechanical(A0: Float[Array, "3 3 3 3"], tau, kappa) -> Float[Array, "... 4 4"]:
    """4x4 Stroh matrix of a scene without electric field (Eq. A1 without row/column 3)."""
    k = jnp.asarray(kappa, jnp.float64)
    w = A0[0, 1, 0, 1]
    s = A0[1, 0, 1, 0]
    Lam, Delta, Ups = _mech_coefficients(A0, tau)
    d = (w - tau) ** 2 / w
    one, zero = jnp.ones(()), jnp.zeros(())
    return _mat(
        [
            [-2.0 * one, k, zero, zero],
            [(tau - w) * k / w, (w - tau) / w, zero, 1.0 / w],
            [(s - d) * k**2 + 2 * Lam, (d - s - Lam) * k, one, (w - tau) * k / w],
            [(d - s - Lam) * k, -(k**2 * Delta + Ups - s + d), -k, (tau - 2 * w) / w],
        ],
        k,
    )


def stroh_electroelastic(A0, G0, K0, tau, kappa) -> Float[Array, "... 6 6"]:
    """6x6 Stroh matrix (Eq. A1, A2)."""
    k = jnp.asarray(kappa, jnp.float64)
    K22 = K0[1, 1]
    rho = G0[0, 1, 1] / K22
    w = A0[0, 1, 0, 1] - G0[0, 1, 1] ** 2 / K22
    s = A0[1, 0, 1, 0] - G0[0, 1, 1] ** 2 / K22
    Lam, Delta, Ups = _mech_coefficients(A0, tau)
    T = G0[1, 1, 0] - G0[0, 0, 0]
    d = (w - tau) ** 2 / w
    one, z = jnp.ones(()), jnp.zeros(())
    return _mat(
        [
            # G11 | G12
            [-2.0 * one, k, z, z, z, z],
            [(tau - w) * k / w, (w - tau) / w, z, z, 1.0 / w, rho * k / w],
            [-tau * rho * k**2 / w, tau * rho * k / w, -one, z, -rho * k / w, (-(rho**2) / w - 1.0 / K22) * k**2],
            # G21 | G22
            [(s - d) * k**2 + 2 * Lam, (d - s - Lam) * k, 2 * T, one, (w - tau) * k / w, -tau * rho * k**2 / w],
            [(d - s - Lam) * k, -(k**2 * Delta + Ups - s + d), -k * T, -k, (tau - 2 * w) / w, tau * k * rho / w],
            [-2 * T, k * T, -K0[0, 0], z, z, z],
        ],
        k,
    )


def stroh_blocks(G):
    n = G.shape[-1] // 2
    return G[..., :n, :n], G[..., :n, n:], G[..., n:, :n], G[..., n:, n:]
