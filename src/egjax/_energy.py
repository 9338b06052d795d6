"""The energy Omega(A, D_g), written once (Eq. 10, 30), in invariants.

No eigendecomposition is used: the base state is equibiaxial, and `eigh` has NaN gradients at
repeated eigenvalues. The moduli of `_moduli.py` are Hessians of these functions.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from ._scene import AbstractMaterial, Electric

__all__ = ["invariants", "omega_elastic", "omega"]


def invariants(A: Float[Array, "3 3"], Dg: Float[Array, " 3"]):
    """I1 = tr c_a, K4 = D_g . D_g, K5 = (c_a D_g) . D_g with c_a = A^T A (Eq. 10)."""
    c = A.T @ A
    return jnp.trace(c), Dg @ Dg, Dg @ (c @ Dg)


def omega_elastic(material: AbstractMaterial, A: Float[Array, "3 3"]) -> Float[Array, ""]:
    """Mechanical energy omega(A) of a scene without electric field."""
    return material.strain_energy(jnp.sum(A * A))


def omega(
    material: AbstractMaterial, electric: Electric, A: Float[Array, "3 3"], Dg: Float[Array, " 3"]
) -> Float[Array, ""]:
    """Dimensionless Omega(A, D_g) = omega(I1) + (alpha K4 + beta K5)/2 (Eq. 30, 31)."""
    I1, K4, K5 = invariants(A, Dg)
    return material.strain_energy(I1) + 0.5 * (electric.alpha * K4 + electric.beta * K5)
