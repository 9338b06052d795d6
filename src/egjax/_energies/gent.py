"""Limiting-chain materials: Gent (the paper's, Section 3.2) and Gent-Gent (an I2 term added)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._checks import check, check_range, f64
from ._abstract import AbstractMaterial

__all__ = ["Gent", "GentGent"]


class Gent(AbstractMaterial):
    """W = -(J_m/2) ln(1 - (I1 - 3)/J_m) (Section 3.2, below Eq. 34)."""

    Jm: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        check("Jm", self.Jm, lambda a: a > 0, "a finite number > 0 (J_m = inf is the neo-Hookean material)")

    def strain_energy(self, I1):
        return -0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / self.Jm)

    def locking_fraction(self, I1):
        return (I1 - 3.0) / self.Jm


class GentGent(AbstractMaterial):
    """W = -(1 - c2)(J_m/2) ln(1 - (I1 - 3)/J_m) + (3 c2/2) ln(I2/3) (Pucci-Saccomandi), 0 <= c2 < 1;
    c2 = 0 is the Gent model."""

    Jm: Float[Array, ""] = eqx.field(converter=f64)
    c2: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        check("Jm", self.Jm, lambda a: a > 0, "a finite number > 0")
        check_range("c2", self.c2)

    def w(self, I1, I2):
        return -(1.0 - self.c2) * 0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / self.Jm) + 1.5 * self.c2 * jnp.log(I2 / 3.0)

    def locking_fraction(self, I1):
        return (I1 - 3.0) / self.Jm
