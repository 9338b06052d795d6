"""Energies as objects: the elastic part W(A) and the electric part of Omega(A, D_g) (Eq. 30).

Omega(A, D_g) = W(A) + Omega_e(A, D_g), dimensionless by the ground-state shear modulus mu (and
eps for the electric part, Eq. 31). A user writes only the energy; every derivative (stress,
field, moduli) is taken in `_constitutive.py`.

Materials (incompressible, det A = 1, normalised so that the ground-state shear modulus is 1):

- `AbstractMaterial`: override `energy(A)`, or `w(I1, I2)` (isotropic, I3 = 1), or
  `strain_energy(I1)`; optionally `locking_fraction(I1)` (1 = locked).
- `NeoHookean`: W = (I1 - 3)/2.
- `Gent(Jm)`: W = -(J_m/2) ln(1 - (I1 - 3)/J_m).
- `MooneyRivlin(c2)`: W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2, 0 <= c2 < 1.
- `GentGent(Jm, c2)`: W = -(1 - c2)(J_m/2) ln(1 - (I1 - 3)/J_m) + (c2/2)... with the I2 term
  3 c2/2 ln(I2/3) (Pucci-Saccomandi), ground-state shear modulus 1.
- `Ogden(mu, alpha)`: W = sum_p mu_p/alpha_p (l1^a_p + l2^a_p + l3^a_p - 3) with
  sum_p mu_p alpha_p = 2. It is given in the principal stretches (`principal = True`): the
  constitutive layer differentiates W(l1, l2, l3) by autodiff and builds the shear moduli by the
  classical principal-axis formulas with their equal-stretch limit; no eigendecomposition is
  ever differentiated.
- `energy_from_function(f, **params)`: a user's plain function f(I1, I2, **params).

Electric parts (`AbstractDielectric`, `energy(A, Dg)`):

- `Electric(alpha, beta)`: (alpha K4 + beta K5)/2, the paper's coupling.
- `ElectricK6(alpha, beta, gamma6)`: (alpha K4 + beta K5 + gamma6 K6)/2, K6 = (c_a^2 D_g).D_g.
- `SaturatingDielectric(beta, d_sat)`: (beta/2) K5 (1 + K5/(2 d_sat^2)): the field grows faster
  than linearly with D (the polarisation saturates); beta K5/2 in the small-field limit.

K4 = D_g.D_g, K5 = (c_a D_g).D_g, K6 = (c_a^2 D_g).D_g with c_a = A^T A (Eq. 10).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._checks import check, f64

__all__ = [
    "AbstractMaterial",
    "NeoHookean",
    "Gent",
    "MooneyRivlin",
    "GentGent",
    "Ogden",
    "FunctionMaterial",
    "energy_from_function",
    "AbstractDielectric",
    "Electric",
    "ElectricK6",
    "SaturatingDielectric",
    "invariants",
]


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


# ------------------------------------------------------------------------------------ materials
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


class NeoHookean(AbstractMaterial):
    """W = (I1 - 3)/2, the J_m -> infinity limit of the Gent model."""

    def strain_energy(self, I1):
        return 0.5 * (I1 - 3.0)


class Gent(AbstractMaterial):
    """W = -(J_m/2) ln(1 - (I1 - 3)/J_m) (Section 3.2, below Eq. 34)."""

    Jm: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        check("Jm", self.Jm, lambda a: a > 0, "a positive number (J_m > 0; use NeoHookean for J_m = inf)")

    def strain_energy(self, I1):
        return -0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / self.Jm)

    def locking_fraction(self, I1):
        return (I1 - 3.0) / self.Jm


class MooneyRivlin(AbstractMaterial):
    """W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2, 0 <= c2 < 1 (ground-state shear modulus 1)."""

    c2: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        check("c2", self.c2, lambda a: (a >= 0) & (a < 1), "a number in [0, 1) (the I2 share of the shear modulus)")

    def w(self, I1, I2):
        return 0.5 * ((1.0 - self.c2) * (I1 - 3.0) + self.c2 * (I2 - 3.0))


class GentGent(AbstractMaterial):
    """W = -(1 - c2)(J_m/2) ln(1 - (I1 - 3)/J_m) + (3 c2/2) ln(I2/3) (Pucci-Saccomandi), 0 <= c2 < 1;
    c2 = 0 is the Gent model."""

    Jm: Float[Array, ""] = eqx.field(converter=f64)
    c2: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        check("Jm", self.Jm, lambda a: a > 0, "a positive number (J_m > 0)")
        check("c2", self.c2, lambda a: (a >= 0) & (a < 1), "a number in [0, 1) (the I2 share of the shear modulus)")

    def w(self, I1, I2):
        return -(1.0 - self.c2) * 0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / self.Jm) + 1.5 * self.c2 * jnp.log(I2 / 3.0)

    def locking_fraction(self, I1):
        return (I1 - 3.0) / self.Jm


class Ogden(AbstractMaterial):
    """W = sum_p mu_p/alpha_p (l1^alpha_p + l2^alpha_p + l3^alpha_p - 3), sum_p mu_p alpha_p = 2
    (ground-state shear modulus 1), mu_p alpha_p > 0 for each term."""

    mu: Float[Array, " N"] = eqx.field(converter=lambda x: jnp.atleast_1d(f64(x)))
    alpha: Float[Array, " N"] = eqx.field(converter=lambda x: jnp.atleast_1d(f64(x)))
    principal: ClassVar[bool] = True

    def __check_init__(self):
        if self.mu.shape != self.alpha.shape:
            raise ValueError(f"ogden: mu and alpha must have one value per term; got {self.mu.shape} and "
                             f"{self.alpha.shape}")
        check("ogden mu*alpha", self.mu * self.alpha, lambda a: a > 0, "positive for every term")
        check("ogden alpha", self.alpha, lambda a: a != 0, "non-zero")
        check("ogden sum(mu*alpha)", jnp.sum(self.mu * self.alpha), lambda a: abs(a - 2.0) < 1e-9,
              "2 (the ground-state shear modulus is the unit)")

    def principal_energy(self, l):
        return jnp.sum(self.mu / self.alpha * (jnp.sum(l[:, None] ** self.alpha[None, :], axis=0) - 3.0))

    def energy(self, A):
        raise NotImplementedError("Ogden is defined in the principal stretches; egjax evaluates it on principal axes")


class FunctionMaterial(AbstractMaterial):
    """A user's plain function of the invariants, W = fn(I1, I2, **params) (`energy_from_function`)."""

    fn: Callable = eqx.field(static=True)
    params: dict[str, Any]

    def w(self, I1, I2):
        return self.fn(I1, I2, **self.params)


def energy_from_function(fn: Callable, **params) -> FunctionMaterial:
    """Wrap W = fn(I1, I2, **params) as a material (params are differentiable leaves), e.g.

        yeoh = egjax.energy_from_function(lambda I1, I2, c2: 0.5 * (I1 - 3) + c2 * (I1 - 3) ** 2, c2=0.05)
    """
    if not callable(fn):
        raise TypeError(f"energy_from_function needs a function fn(I1, I2, **params); got {fn!r}")
    return FunctionMaterial(fn=fn, params={k: f64(v) for k, v in params.items()})


# ------------------------------------------------------------------------------------ dielectrics
class AbstractDielectric(eqx.Module):
    """Electric part Omega_e(A, D_g) of the energy.

    `linear`: the field E = A^-T dOmega_e/dD_g is linear in D (the consistent voltage is then a
    quotient); `paper`: the paper's coupling, for which the paper convention is defined."""

    linear: ClassVar[bool] = True
    paper: ClassVar[bool] = False

    def energy(self, A: Float[Array, "3 3"], Dg: Float[Array, " 3"]) -> Float[Array, ""]:
        raise NotImplementedError


class Electric(AbstractDielectric):
    """Omega_e = (alpha K4 + beta K5)/2 (Eq. 30, eps = 1 in Eq. 31 units): the paper's coupling."""

    alpha: Float[Array, ""] = eqx.field(converter=f64)
    beta: Float[Array, ""] = eqx.field(converter=f64)
    paper: ClassVar[bool] = True

    def __check_init__(self):
        check("alpha", self.alpha, lambda a: a >= 0, "a number >= 0")
        check("beta", self.beta, lambda a: a >= 0, "a number >= 0")
        _positive_sum(self.alpha, self.beta)

    def energy(self, A, Dg):
        _, _, K4, K5, _ = invariants(A, Dg)
        return 0.5 * (self.alpha * K4 + self.beta * K5)


class ElectricK6(AbstractDielectric):
    """Omega_e = (alpha K4 + beta K5 + gamma6 K6)/2, K6 = (c_a^2 D_g).D_g."""

    alpha: Float[Array, ""] = eqx.field(converter=f64)
    beta: Float[Array, ""] = eqx.field(converter=f64)
    gamma6: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        for name in ("alpha", "beta", "gamma6"):
            check(name, getattr(self, name), lambda a: a >= 0, "a number >= 0")
        _positive_sum(self.alpha, self.beta + self.gamma6)

    def energy(self, A, Dg):
        _, _, K4, K5, K6 = invariants(A, Dg)
        return 0.5 * (self.alpha * K4 + self.beta * K5 + self.gamma6 * K6)


class SaturatingDielectric(AbstractDielectric):
    """Omega_e = (beta/2) K5 (1 + K5/(2 d_sat^2)), d_sat > 0: E = beta (1 + K5/d_sat^2) b_a D,
    so D grows like E^(1/3) at strong fields; beta K5/2 (the paper's coupling with alpha = 0) as
    d_sat -> infinity."""

    beta: Float[Array, ""] = eqx.field(converter=f64)
    d_sat: Float[Array, ""] = eqx.field(converter=f64)
    linear: ClassVar[bool] = False

    def __check_init__(self):
        check("beta", self.beta, lambda a: a > 0, "a number > 0")
        check("d_sat", self.d_sat, lambda a: a > 0, "a number > 0 (the saturation displacement)")

    def energy(self, A, Dg):
        _, _, _, K5, _ = invariants(A, Dg)
        return 0.5 * self.beta * K5 * (1.0 + K5 / (2.0 * self.d_sat**2))


def _positive_sum(a, b):
    from ._checks import concrete

    a, b = concrete(a), concrete(b)
    if a is not None and b is not None and a + b <= 0:
        raise ValueError("alpha + beta must be > 0 when the scene has an electric field; got 0")
