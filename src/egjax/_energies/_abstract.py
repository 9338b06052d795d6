"""The two abstract energies (`AbstractMaterial`, `AbstractDielectric`) and the invariants of Eq. 10."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = ["invariants", "AbstractMaterial", "AbstractDielectric"]


def invariants(A: Float[Array, "3 3"], Dg: Float[Array, " 3"] | None = None):
    """(I1, I2, K4, K5, K6) of Eq. 10 (I3 = det c_a = 1); the K's are 0 without D_g.

    I1 = tr c, I2 = (I1^2 - tr c^2)/2, K4 = D_g.D_g, K5 = D_g.c D_g, K6 = c D_g.c D_g with
    c = A^T A, written entry by entry (sums of products of the entries of A and D_g, no matrix
    products): the derivatives that the constitutive layer takes of energies built on these, vmapped
    over thousands of radii, are then elementwise operations that XLA fuses, where small batched
    matrix products are slow (benchmarks/README.md)."""
    a = [[A[i, j] for j in range(3)] for i in range(3)]
    c = [[a[0][i] * a[0][j] + a[1][i] * a[1][j] + a[2][i] * a[2][j] for j in range(3)] for i in range(3)]
    I1 = c[0][0] + c[1][1] + c[2][2]
    cc = sum(c[i][j] * c[i][j] for i in range(3) for j in range(3))
    I2 = 0.5 * (I1 * I1 - cc)
    if Dg is None:
        z = jnp.zeros_like(I1)
        return I1, I2, z, z, z
    d = [Dg[i] for i in range(3)]
    cD = [c[i][0] * d[0] + c[i][1] * d[1] + c[i][2] * d[2] for i in range(3)]
    K4 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    K5 = d[0] * cD[0] + d[1] * cD[1] + d[2] * cD[2]
    K6 = cD[0] * cD[0] + cD[1] * cD[1] + cD[2] * cD[2]
    return I1, I2, K4, K5, K6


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
