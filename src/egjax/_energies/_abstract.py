"""The two abstract energies (`AbstractMaterial`, `AbstractDielectric`) and the invariants of Eq. 10."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

__all__ = ["invariants", "family_invariants", "AbstractMaterial", "AbstractDielectric"]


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


def family_invariants(a, Dg, z):
    """`invariants` of A = diag(a) + z_3 E_21 + z_4 E_12 + diag(z_0, z_1, z_2) and
    D_g = Dg + z_5 e_1 + z_6 e_2 (the seven-parameter family on which the constitutive layer
    differentiates the energy, `_constitutive._family`), written for that block structure: with
    A_13 = A_23 = A_31 = A_32 = 0, c = A^T A has c_13 = c_23 = 0, so the invariants are sums of a
    few products (about a quarter of the operations of the general `invariants`, which matters for
    the size of every compiled program that differentiates the energy). Equal to
    `invariants(*_family(a, Dg, z))` to round-off (tests/test_tabulated.py). `Dg = None`: no field
    (the K's are None)."""
    A00, A11, A22, A10, A01 = a[0] + z[0], a[1] + z[1], a[2] + z[2], z[3], z[4]
    c00 = A00 * A00 + A10 * A10
    c11 = A01 * A01 + A11 * A11
    c01 = A00 * A01 + A10 * A11
    c22 = A22 * A22
    I1 = c00 + c11 + c22
    I2 = 0.5 * (I1 * I1 - (c00 * c00 + c11 * c11 + c22 * c22 + 2.0 * c01 * c01))
    if Dg is None:
        return I1, I2, None, None, None
    d0, d1, d2 = Dg[0] + z[5], Dg[1] + z[6], Dg[2]
    cD0, cD1, cD2 = c00 * d0 + c01 * d1, c01 * d0 + c11 * d1, c22 * d2
    K4 = d0 * d0 + d1 * d1 + d2 * d2
    K5 = d0 * cD0 + d1 * cD1 + d2 * cD2
    K6 = cD0 * cD0 + cD1 * cD1 + cD2 * cD2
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

    Override `energy(A, Dg)`, or `w(I1, I2, K4, K5, K6)` (isotropic: a function of the invariants
    of Eq. 10, which the constitutive layer then evaluates on its differentiation family with
    `family_invariants`).

    `linear`: the field E = A^-T dOmega_e/dD_g is linear in D (the consistent voltage is then a
    quotient); `paper`: the paper's coupling, for which the paper convention is defined."""

    linear: ClassVar[bool] = True
    paper: ClassVar[bool] = False

    def energy(self, A: Float[Array, "3 3"], Dg: Float[Array, " 3"]) -> Float[Array, ""]:
        return self.w(*invariants(A, Dg))

    def w(self, I1, I2, K4, K5, K6) -> Float[Array, ""]:
        raise NotImplementedError(f"{type(self).__name__} must define energy(A, Dg) or w(I1, I2, K4, K5, K6)")
