"""Parameter bundles of a scene: shell, loading, material, electric coupling, growth path.

A *scene* carries only the physics it uses (brief: "model no more than a scene needs"):
`electric=None` is a purely mechanical scene (4x4 Stroh system, 2x2 impedance), and
`NeoHookean` is its own material rather than a Gent model with a huge `J_m`.

All lengths are in units of the inner reference radius `R_i`, stresses and pressures in units
of the shear modulus `mu`, electric displacements in units of `sqrt(eps mu)` and the voltage as
`Vbar = V sqrt(eps/mu) / (R_o - R_i)` (Eq. 31).
"""

from __future__ import annotations

import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

__all__ = [
    "AbstractConvention",
    "AbstractMaterial",
    "Consistent",
    "Electric",
    "Gent",
    "NeoHookean",
    "Paper",
    "Scene",
    "make_scene",
]


def _concrete(x) -> float | None:
    """The Python value of a concrete scalar, or None under tracing / for arrays."""
    if isinstance(x, jax.core.Tracer):
        return None
    if isinstance(x, (int, float, np.number)):
        return float(x)
    try:
        a = np.asarray(x)  # numpy, not jnp: inside jit jnp.asarray of a constant is a tracer
    except (TypeError, jax.errors.ConcretizationTypeError):
        return None
    if a.ndim != 0 or not np.issubdtype(a.dtype, np.number):
        return None
    return float(a)


def _check(name: str, x, ok, allowed: str) -> None:
    """Raise a ValueError naming the parameter and its allowed range (concrete values only)."""
    if isinstance(x, jax.core.Tracer):
        return
    try:
        a = np.asarray(x)
    except jax.errors.ConcretizationTypeError:
        return
    if not bool(np.all(np.isfinite(a))) or not bool(np.all(ok(a))):
        raise ValueError(f"{name} must be {allowed}; got {x!r}")


def _f64(x) -> Float[Array, "..."]:
    return jnp.asarray(x, dtype=jnp.float64)


class AbstractMaterial(eqx.Module):
    """Elastic part omega(I1) of the energy (Eq. 30), as a function of I1 = tr(A^T A)."""

    def strain_energy(self, I1: Float[Array, ""]) -> Float[Array, ""]:
        raise NotImplementedError

    def locking_fraction(self, I1: Float[Array, ""]) -> Float[Array, ""]:
        """(I1 - 3)/J_m for a Gent material, 0 for materials without a limit."""
        return jnp.zeros_like(I1)


class NeoHookean(AbstractMaterial):
    """omega = (I1 - 3)/2, the J_m -> infinity limit of the Gent model."""

    def strain_energy(self, I1):
        return 0.5 * (I1 - 3.0)


class Gent(AbstractMaterial):
    """omega = -(J_m/2) ln(1 - (I1 - 3)/J_m) (Section 3.2, below Eq. 34)."""

    Jm: Float[Array, ""] = eqx.field(converter=_f64)

    def __check_init__(self):
        _check("Jm", self.Jm, lambda a: a > 0, "a positive number (J_m > 0; use NeoHookean for J_m = inf)")

    def strain_energy(self, I1):
        return -0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / self.Jm)

    def locking_fraction(self, I1):
        return (I1 - 3.0) / self.Jm


class Electric(eqx.Module):
    """Electric coupling omega* = (alpha K4 + beta K5)/2 (Eq. 30, eps = 1 in Eq. 31 units)."""

    alpha: Float[Array, ""] = eqx.field(converter=_f64)
    beta: Float[Array, ""] = eqx.field(converter=_f64)

    def __check_init__(self):
        _check("alpha", self.alpha, lambda a: a >= 0, "a number >= 0")
        _check("beta", self.beta, lambda a: a >= 0, "a number >= 0")
        a, b = _concrete(self.alpha), _concrete(self.beta)
        if a is not None and b is not None and a + b <= 0:
            raise ValueError("alpha + beta must be > 0 when the scene has an electric field; got 0")


class AbstractConvention(eqx.Module):
    """How the voltage is defined and at which electric displacement the moduli are evaluated.

    See docs/conventions.md: the constitutive law (Eq. 13, 64) gives
    E = (alpha b_a^-1 + beta) D, so the potential difference is the integral of that field
    (`Consistent`); the paper's Eq. 29 defines V as the integral of D/eps instead, and its
    printed critical values come from moduli evaluated with the Lagrangian D_R of Eq. 34 in place
    of the Eulerian D (`Paper`).
    """

    name: eqx.AbstractClassVar[str]


class Consistent(AbstractConvention):
    """V = integral of E_r dr with E = (alpha b_a^-1 + beta) D; moduli at the Eulerian D."""

    name: ClassVar[str] = "consistent"


class Paper(AbstractConvention):
    """The paper as published: V from Eq. 29 and Eq. 57 evaluated with D_R (Eq. 34) for D."""

    name: ClassVar[str] = "paper"


class Scene(eqx.Module):
    """One configuration of the problem.

    **Arguments:**

    - `Ro`: outer/inner reference radius ratio R_o/R_i (> 1).
    - `P`: inner pressure Pbar = P/mu (Eq. 31).
    - `V`: dimensionless voltage Vbar (Eq. 31); must be 0 when `electric` is None.
    - `Gv`: growth-rate ratio of the path gamma = (eta - 1)/Gv + 1 (Section 5.1).
    - `material`: `Gent(Jm)` or `NeoHookean()`.
    - `electric`: `Electric(alpha, beta)` or None for a purely mechanical scene.
    - `convention`: `Consistent()` (default) or `Paper()`.
    """

    Ro: Float[Array, ""] = eqx.field(converter=_f64)
    P: Float[Array, ""] = eqx.field(converter=_f64)
    V: Float[Array, ""] = eqx.field(converter=_f64)
    Gv: Float[Array, ""] = eqx.field(converter=_f64)
    material: AbstractMaterial = NeoHookean()
    electric: Electric | None = None
    convention: AbstractConvention = Consistent()

    def __check_init__(self):
        _check("Ro", self.Ro, lambda a: a > 1, "a number > 1 (R_o/R_i)")
        _check("P", self.P, lambda a: np.isfinite(a), "a finite number")
        _check("V", self.V, lambda a: a >= 0, "a number >= 0")
        _check("Gv", self.Gv, lambda a: a > 0, "a number > 0")
        if self.electric is None:
            v = _concrete(self.V)
            if v is not None and v != 0.0:
                raise ValueError("V must be 0 in a scene without electric coupling (give alpha/beta)")

    @property
    def is_electric(self) -> bool:
        return self.electric is not None


def make_scene(
    *,
    Ro: ArrayLike = 1.1,
    P: ArrayLike = 0.0,
    V: ArrayLike = 0.0,
    Gv: ArrayLike = 0.5,
    Jm: ArrayLike | None = 20.0,
    alpha: ArrayLike = 0.0,
    beta: ArrayLike = 0.1,
    convention: str | AbstractConvention = "consistent",
    electric: bool | None = None,
) -> Scene:
    """Build a `Scene` from flat parameters, carrying only the physics it needs.

    `Jm=None` or `Jm=inf` selects `NeoHookean`. With `electric=None` the scene is electric
    exactly when `V` is not the concrete scalar 0 (a batched or traced `V` keeps the coupling).
    """
    if isinstance(convention, str):
        table = {"consistent": Consistent(), "paper": Paper()}
        if convention not in table:
            raise ValueError(f"convention must be 'consistent' or 'paper'; got {convention!r}")
        convention = table[convention]
    if Jm is None or (_concrete(Jm) is not None and math.isinf(_concrete(Jm)) and _concrete(Jm) > 0):
        material: AbstractMaterial = NeoHookean()
    else:
        material = Gent(Jm)
    if electric is None:
        v = _concrete(V)
        electric = not (v is not None and v == 0.0)
    coupling = Electric(alpha, beta) if electric else None
    return Scene(Ro=Ro, P=P, V=V, Gv=Gv, material=material, electric=coupling, convention=convention)
