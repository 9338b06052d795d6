"""The two abstract energies (`AbstractMaterial`, `AbstractDielectric`) and the invariants of Eq. 10."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = ["invariants", "AbstractMaterial", "AbstractDielectric"]


def invariants(A: Float[Array, "3 3"], Dg: Float[Array, " 3"] | None = None):
    """(I1, I2, K4, K5, K6) of Eq. 10 (I3 = det c_a = 1); the K's are 0 without D_g."""
    c = A.T @ A
    I1 = jnp.trace(c)
    I2 = 0.5 * (I1 * I1 - jnp.sum(c * c))
    if Dg is None:
        z = jnp.zeros_like(I1)
        return I1, I2, z, z, z
    cD = c @ Dg
    return I1, I2, Dg @ Dg, Dg @ cD, cD @ cD


class AbstractMaterial(eqx.Module):
    """Elastic energy W(A) per unit ground-state shear modulus.

    Override one of `energy(A)`, `w(I1, I2)` (isotropic) or `strain_energy(I1)`; with
    `principal = True`, `principal_energy(l)` in the principal stretches instead."""

    principal: ClassVar[bool] = False

    def energy(self, A: Float[Array, "3 3"]) -> Float[Array, ""]:
        I1, I2, *_ = invariants(A)
        return self.w(I1, I2)

    def w(self, I1: Float[Array, ""], I2: Float[Array, ""]) -> Float[Array, ""]:
        return self.strain_energy(I1)

    def strain_energy(self, I1: Float[Array, ""]) -> Float[Array, ""]:
        raise NotImplementedError(f"{type(self).__name__} must define energy(A), w(I1, I2) or strain_energy(I1)")

    def principal_energy(self, l: Float[Array, " 3"]) -> Float[Array, ""]:
        return self.energy(jnp.diag(l))

    def locking_fraction(self, I1: Float[Array, ""]) -> Float[Array, ""]:
        """(I1 - 3)/J_m for limiting-chain models (1 = locked), 0 for materials without a limit."""
        return jnp.zeros_like(I1)


class AbstractDielectric(eqx.Module):
    """Electric part Omega_e(A, D_g) of the energy.

    `linear`: the field E = A^-T dOmega_e/dD_g is linear in D (the consistent voltage is then a
    quotient); `paper`: the paper's coupling, for which the paper convention is defined."""

    linear: ClassVar[bool] = True
    paper: ClassVar[bool] = False

    def energy(self, A: Float[Array, "3 3"], Dg: Float[Array, " 3"]) -> Float[Array, ""]:
        raise NotImplementedError
