"""The Ogden material, given in the principal stretches (`principal = True`)."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._checks import ParameterError, check, f64
from ._abstract import AbstractMaterial

__all__ = ["Ogden"]


class Ogden(AbstractMaterial):
    """W = sum_p mu_p/alpha_p (l1^alpha_p + l2^alpha_p + l3^alpha_p - 3), sum_p mu_p alpha_p = 2
    (ground-state shear modulus 1), mu_p alpha_p > 0 for each term."""

    mu: Float[Array, " N"] = eqx.field(converter=lambda x: jnp.atleast_1d(f64(x)))
    alpha: Float[Array, " N"] = eqx.field(converter=lambda x: jnp.atleast_1d(f64(x)))
    principal: ClassVar[bool] = True

    def __check_init__(self):
        if self.mu.shape != self.alpha.shape:
            raise ParameterError("ogden mu and alpha", "one value per term each",
                                 f"{self.mu.shape} and {self.alpha.shape}", key="ogden_mu")
        check("ogden mu*alpha", self.mu * self.alpha, lambda a: a > 0, "positive for every term", key="ogden_mu")
        check("ogden alpha", self.alpha, lambda a: a != 0, "non-zero", key="ogden_alpha")
        check("ogden sum(mu*alpha)", jnp.sum(self.mu * self.alpha), lambda a: abs(a - 2.0) < 1e-9,
              "2 (the ground-state shear modulus is the unit)", key="ogden_mu")

    def principal_energy(self, l):
        return jnp.sum(self.mu / self.alpha * (jnp.sum(l[:, None] ** self.alpha[None, :], axis=0) - 3.0))

    def energy(self, A):
        raise NotImplementedError("Ogden is defined in the principal stretches; egjax evaluates it on principal axes")
