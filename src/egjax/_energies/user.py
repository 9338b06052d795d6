"""A user's plain function of the invariants as a material (`energy_from_function`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import equinox as eqx

from .._checks import f64
from ._abstract import AbstractMaterial

__all__ = ["FunctionMaterial", "energy_from_function"]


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
