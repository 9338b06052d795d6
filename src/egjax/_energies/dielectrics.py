"""Electric parts of the energy: the paper's (alpha K4 + beta K5)/2, a K6 term, a saturating dielectric."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
from jaxtyping import Array, Float

from .._checks import ParameterError, check, check_range, concrete, f64
from ._abstract import AbstractDielectric

__all__ = ["Electric", "ElectricK6", "SaturatingDielectric"]


class Electric(AbstractDielectric):
    """Omega_e = (alpha K4 + beta K5)/2 (Eq. 30, eps = 1 in Eq. 31 units): the paper's coupling."""

    alpha: Float[Array, ""] = eqx.field(converter=f64)
    beta: Float[Array, ""] = eqx.field(converter=f64)
    paper: ClassVar[bool] = True

    def __check_init__(self):
        check_range("alpha", self.alpha)
        check_range("beta", self.beta)
        _positive_sum(self.alpha, self.beta)

    def w(self, I1, I2, K4, K5, K6):
        return 0.5 * (self.alpha * K4 + self.beta * K5)


class ElectricK6(AbstractDielectric):
    """Omega_e = (alpha K4 + beta K5 + gamma6 K6)/2, K6 = (c_a^2 D_g).D_g."""

    alpha: Float[Array, ""] = eqx.field(converter=f64)
    beta: Float[Array, ""] = eqx.field(converter=f64)
    gamma6: Float[Array, ""] = eqx.field(converter=f64)

    def __check_init__(self):
        for name in ("alpha", "beta", "gamma6"):
            check_range(name, getattr(self, name))
        _positive_sum(self.alpha, self.beta + self.gamma6)

    def w(self, I1, I2, K4, K5, K6):
        return 0.5 * (self.alpha * K4 + self.beta * K5 + self.gamma6 * K6)


class SaturatingDielectric(AbstractDielectric):
    """Omega_e = (beta/2) K5 (1 + K5/(2 d_sat^2)), d_sat > 0: E = beta (1 + K5/d_sat^2) D with
    K5 = |D|^2 (Eulerian D), so D grows like E^(1/3) at strong fields; beta K5/2 (the paper's
    coupling with alpha = 0) as d_sat -> infinity."""

    beta: Float[Array, ""] = eqx.field(converter=f64)
    d_sat: Float[Array, ""] = eqx.field(converter=f64)
    linear: ClassVar[bool] = False

    def __check_init__(self):
        check("beta", self.beta, lambda a: a > 0, "a number > 0")
        check_range("d_sat", self.d_sat)

    def w(self, I1, I2, K4, K5, K6):
        return 0.5 * self.beta * K5 * (1.0 + K5 / (2.0 * self.d_sat**2))


def _positive_sum(a, b):
    a, b = concrete(a), concrete(b)
    if a is not None and b is not None and a + b <= 0:
        raise ParameterError("alpha + beta", "> 0 when the scene has an electric field", a + b, key="beta")
