"""Parameter bundles of a scene: shell, loading, material, electric coupling, growth path.

A *scene* carries only the physics it uses (brief: "model no more than a scene needs"):
`electric=None` is a purely mechanical scene (4x4 Stroh system, 2x2 impedance), and
`NeoHookean` is its own material rather than a Gent model with a huge `J_m`.

All lengths are in units of the inner reference radius `R_i`, stresses and pressures in units
of the shear modulus `mu`, electric displacements in units of `sqrt(eps mu)` and the voltage as
`Vbar = V sqrt(eps/mu) / (R_o - R_i)` (Eq. 31).
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._checks import ParameterError, check, check_range, concrete, f64
from ._defaults import SCENE
from ._energies import DIELECTRICS, MATERIALS, AbstractDielectric, AbstractMaterial, NeoHookean
from ._kinematics import growth_jacobian, radius

__all__ = [
    "AbstractConvention",
    "CONVENTIONS",
    "Consistent",
    "DIELECTRICS",
    "MATERIALS",
    "Paper",
    "Scene",
    "convention_of",
    "make_scene",
    "require_electric",
    "scene_params",
]


_concrete, _check, _f64 = concrete, check, f64


class AbstractConvention(eqx.Module):
    """How the voltage fixes the field constant c of D_r = c/r^2, and at which electric
    displacement the moduli are evaluated: the two things the conventions differ in
    (docs/conventions.md). The constitutive law (Eq. 13, 64) gives the field
    E = A^-T dOmega/dD_g, whose integral is the potential difference (`Consistent`); the paper's
    Eq. 29 defines V as the integral of D/eps instead, and its printed critical values come from
    moduli evaluated with the Lagrangian D_R of Eq. 34 in place of the Eulerian D (`Paper`).
    """

    name: eqx.AbstractClassVar[str]

    @abc.abstractmethod
    def field_constant(self, scene: Scene, lam_i, gamma, eta, rule=None):
        """c for the scene's voltage at the state (lam_i, gamma, eta); `rule`: the quadrature of
        its through-thickness integrals (`_quadrature`), if it has any."""

    @abc.abstractmethod
    def moduli_displacement(self, D, lam):
        """The displacement the moduli see at a point of Eulerian D and hoop stretch lam."""

    def check(self, scene: Scene) -> None:
        """Refuse a scene this convention is not defined for (a clear ValueError)."""

    def shared(self, scene: Scene) -> AbstractConvention:
        """The convention as compiled programs carry it (`_api.canonical_scene`): by default itself."""
        return self


def _either_where_defined(conv, scene):
    """`Either` where both conventions are defined (no field, or the paper's coupling), so that the
    two share one compiled program; `conv` itself otherwise."""
    if scene.electric is None or type(scene.electric).paper:
        return Either(paper=jnp.asarray(1.0 if conv.name == "paper" else 0.0))
    return conv


class Consistent(AbstractConvention):
    """V = integral of E_r dr with the constitutive field (any energy); moduli at the Eulerian D."""

    name: ClassVar[str] = "consistent"

    def field_constant(self, scene, lam_i, gamma, eta, rule=None):
        from ._constitutive import consistent_field_constant

        return consistent_field_constant(scene, lam_i, gamma, eta, rule)

    def moduli_displacement(self, D, lam):
        return D

    def shared(self, scene):
        return _either_where_defined(self, scene)


class Paper(AbstractConvention):
    """The paper as published: V from Eq. 29 (V = int D_r dr = c (1/r_i - 1/r_o)) and Eq. 57
    evaluated with D_R = lambda^2 D_r (Eq. 34) for D. Defined for the paper's coupling only."""

    name: ClassVar[str] = "paper"

    def field_constant(self, scene, lam_i, gamma, eta, rule=None):
        V = scene.V * (scene.Ro - 1.0)
        r_o = radius(scene.Ro, lam_i, growth_jacobian(gamma, eta))
        return V / (1.0 / lam_i - 1.0 / r_o)

    def moduli_displacement(self, D, lam):
        return D * lam**2

    def check(self, scene):
        if scene.electric is not None and not type(scene.electric).paper:
            raise ValueError(f"convention 'paper' is defined for the paper's coupling (alpha K4 + beta K5)/2 "
                             f"(Electric) only; got {type(scene.electric).__name__}: use convention='consistent'")

    def shared(self, scene):
        return _either_where_defined(self, scene)


class Either(AbstractConvention):
    """`Paper` where the array `paper` is 1, `Consistent` where it is 0: the form in which
    compiled programs carry the two conventions of a scene both are defined for, so that one
    program serves both (the demo's two columns, `egjax cgr --convention paper` after
    `--convention consistent`). Both field constants and both displacements are computed and
    one is kept (`jnp.where`), which costs a few scalar operations per step; the kept values are
    those of the convention itself. The flag is a float (0 or 1) so that a scene holding it can
    be differentiated (`jax.jacfwd` takes float leaves only); its derivative is never used. Not a
    user-facing name (not in `CONVENTIONS`)."""

    paper: Float[Array, ""]
    name: ClassVar[str] = "either"

    def field_constant(self, scene, lam_i, gamma, eta, rule=None):
        return jnp.where(self.paper > 0.5, Paper().field_constant(scene, lam_i, gamma, eta),
                         Consistent().field_constant(scene, lam_i, gamma, eta, rule))

    def moduli_displacement(self, D, lam):
        paper, consistent = Paper().moduli_displacement(D, lam), Consistent().moduli_displacement(D, lam)
        return jnp.where(self.paper > 0.5, paper, consistent)


CONVENTIONS: dict[str, type[AbstractConvention]] = {"consistent": Consistent, "paper": Paper}


def convention_of(name: str | AbstractConvention) -> AbstractConvention:
    """The convention object of a name of `CONVENTIONS` (or the object itself)."""
    if isinstance(name, AbstractConvention):
        return name
    if name not in CONVENTIONS:
        raise ValueError(f"convention must be one of {sorted(CONVENTIONS)}; got {name!r}")
    return CONVENTIONS[name]()


class Scene(eqx.Module):
    """One configuration of the problem.

    **Arguments:**

    - `Ro`: outer/inner reference radius ratio R_o/R_i (> 1).
    - `P`: inner pressure Pbar = P/mu (Eq. 31).
    - `V`: dimensionless voltage Vbar (Eq. 31); must be 0 when `electric` is None.
    - `Gv`: growth-rate ratio of the path gamma = (eta - 1)/Gv + 1 (Section 5.1).
    - `material`: an `AbstractMaterial` (`Gent(Jm)`, `NeoHookean()`, `MooneyRivlin(c2)`, ...).
    - `electric`: an `AbstractDielectric` (`Electric(alpha, beta)`, ...) or None for a purely
      mechanical scene.
    - `convention`: `Consistent()` (default) or `Paper()`.
    """

    Ro: Float[Array, ""] = eqx.field(converter=_f64)
    P: Float[Array, ""] = eqx.field(converter=_f64)
    V: Float[Array, ""] = eqx.field(converter=_f64)
    Gv: Float[Array, ""] = eqx.field(converter=_f64)
    material: AbstractMaterial = NeoHookean()
    electric: AbstractDielectric | None = None
    convention: AbstractConvention = Consistent()

    def __check_init__(self):
        for name in ("Ro", "P", "V", "Gv"):
            check_range(name, getattr(self, name))
        if not isinstance(self.material, AbstractMaterial):
            raise TypeError(f"material must be an egjax.AbstractMaterial; got {type(self.material).__name__}")
        if self.electric is not None and not isinstance(self.electric, AbstractDielectric):
            raise TypeError(f"electric must be an egjax.AbstractDielectric or None; got {type(self.electric).__name__}")
        if self.electric is None:
            v = _concrete(self.V)
            if v is not None and v != 0.0:
                raise ValueError(f"V must be 0 in a scene without electric coupling; got V = {v:g}: {_BUILD}")
        self.convention.check(self)


def as_scene(scene) -> Scene:
    """A `Scene`, or a named reference scene (`egjax.DEFAULT_SCENE`, `egjax.SCENES[...]`) as its
    `Scene` (`.scene()`), so that `critical_ratios(egjax.DEFAULT_SCENE, [8])` is the default
    scene's; anything else is refused with a TypeError naming what is expected."""
    if isinstance(scene, Scene):
        return scene
    # a `_scenes.ReferenceScene` by what it has (that module imports this one: no import back)
    if callable(getattr(scene, "scene", None)) and hasattr(scene, "params"):
        return scene.scene()
    raise TypeError(f"scene must be an egjax.Scene (make_scene(...)) or a reference scene such as egjax.DEFAULT_SCENE; "
                    f"got {type(scene).__name__}")


def require_electric(scene: Scene, what: str) -> None:
    """Refuse an operation that needs the electric coupling on a scene without one (a clear
    ValueError naming what is missing), rather than solving the mechanical problem instead."""
    if scene.electric is None:
        raise ValueError(f"{what} needs the electric coupling, and this scene has none (electric=None): {_BUILD}")


_BUILD = ("build the scene with its electric parameters, e.g. make_scene(..., beta=0.1) (or alpha, dielectric=..., "
          "electric=True)")


def make_scene(
    *,
    Ro: ArrayLike = SCENE["Ro"],
    P: ArrayLike = SCENE["P"],
    V: ArrayLike = SCENE["V"],
    Gv: ArrayLike = SCENE["Gv"],
    Jm: ArrayLike | None = SCENE["Jm"],
    alpha: ArrayLike | None = None,
    beta: ArrayLike | None = None,
    convention: str | AbstractConvention = SCENE["convention"],
    electric: bool | AbstractDielectric | str | None = "auto",
    material: str | AbstractMaterial | None = None,
    dielectric: str | None = None,
    **params,
) -> Scene:
    """Build a `Scene` from flat parameters, carrying only the physics it needs.

    The energies are named and parametrised as in the registry (`MATERIALS`, `DIELECTRICS`: every
    parameter by its key):

    - `material`: a name of `MATERIALS` with its parameters as keywords (`c2=` for
      `"mooney-rivlin"`; `Jm=`, `c2=` for `"gent-gent"`; `ogden_mu=[...]`, `ogden_alpha=[...]` for
      `"ogden"`), or an `AbstractMaterial`. Without it, `Jm` selects Gent, and `Jm=None` or
      `Jm=inf` the neo-Hookean material.
    - `dielectric`: a name of `DIELECTRICS` (default `"paper"`, the coupling of Eq. 30 with
      `alpha`, `beta`; `"k6"` adds `gamma6=`, `"saturating"` takes `beta`, `d_sat=` and no alpha).
    - `electric`: an `AbstractDielectric` (instead of `dielectric`), True/False, `"auto"` (the
      default) or None. `"auto"` keeps the physics the call asks for: the scene is electric when
      `V` is not the concrete scalar 0 (a batched or traced `V` keeps the coupling) or when any
      electric parameter is given (`alpha`, `beta`, `dielectric` or one of its keywords), so that
      `make_scene(V=0, beta=0.5)` is the dielectric shell at zero voltage, ready for
      `branch(..., along="V")`; with no electric parameter and V = 0 the scene is mechanical
      (4x4 Stroh system). None decides by the voltage alone: for callers that fill every
      parameter from defaults (the command line, sweeps), whose V = 0 points carry no field.
      `alpha`, `beta` default to the default scene's (0 and 0.5) where the scene is electric.

    The keyword defaults are those of `egjax.DEFAULT_SCENE` (one place, `_defaults.SCENE`: the
    command line and sweep configs start from the same scene), so `make_scene()` is the default
    scene: Ro = 2, Gv = 0.2, Vbar = 0.1, Gent J_m = 20, alpha = 0, beta = 0.5, consistent. A
    mechanical scene says `V=0` (and no electric parameter). `Jm`, `alpha` and `beta` are ignored by energies that do
    not take them (but alpha must be 0 for a dielectric without K4 term); any other keyword that
    the chosen energies do not take is refused.
    """
    conv = convention_of(convention)
    auto = isinstance(electric, str) and electric == "auto"
    if not (auto or electric is None or isinstance(electric, (bool, AbstractDielectric))):
        raise ValueError(f"electric must be 'auto', True, False, None or an egjax.AbstractDielectric; got {electric!r}")
    asked = alpha is not None or beta is not None or dielectric is not None  # electric parameters given
    alpha = SCENE["alpha"] if alpha is None else alpha
    beta = SCENE["beta"] if beta is None else beta
    values = dict(params, Jm=Jm, alpha=alpha, beta=beta)
    takes = {"Jm", "alpha", "beta"}
    if isinstance(material, AbstractMaterial):
        mat = material
    else:
        if material is None:
            j = _concrete(Jm)
            material = "neo-hookean" if Jm is None or (j is not None and math.isinf(j) and j > 0) else "gent"
        if material not in MATERIALS:
            raise ValueError(f"material must be one of {sorted(MATERIALS)}; got {material!r}")
        mat = MATERIALS[material].build(values)
        takes |= set(MATERIALS[material].keys)
    if isinstance(electric, AbstractDielectric):
        if dielectric is not None:
            raise ValueError("give the dielectric as electric=<object> or as dielectric=<name>, not both")
        coupling = electric
    else:
        dielectric = "paper" if dielectric is None else dielectric
        if dielectric not in DIELECTRICS:
            raise ValueError(f"dielectric must be one of {sorted(DIELECTRICS)}; got {dielectric!r}")
        entry = DIELECTRICS[dielectric]
        takes |= set(entry.keys)
        asked = asked or bool(set(params) & (set(entry.keys) - {"alpha", "beta"}))
        if "alpha" not in entry.keys and _concrete(alpha) != 0.0:
            raise ParameterError("alpha", f"0 for dielectric {dielectric!r} (its energy has no K4 term)",
                                 _concrete(alpha))
        if electric is None or isinstance(electric, str):
            v = _concrete(V)
            electric = not (v is not None and v == 0.0) or (electric is not None and asked)
        coupling = entry.build(values) if electric else None
    unknown = sorted(set(params) - takes)
    if unknown:
        raise TypeError(f"make_scene got parameters that neither the material nor the dielectric takes: {unknown}")
    return Scene(Ro=Ro, P=P, V=V, Gv=Gv, material=mat, electric=coupling, convention=conv)


def scene_params(scene: Scene) -> dict:
    """The flat parameters of a scene, the inverse of `make_scene`: `make_scene(**scene_params(s))`
    rebuilds `s` (the same tree, equal leaves). Registered energies by their registry name and
    keys (`material="gent", Jm=20.0`, `dielectric="k6", gamma6=0.2`, ...), a user's own energy
    or convention as the object itself, `electric=False` for a scene without field. Concrete
    scenes only (the values are read as Python numbers)."""
    from ._energies import energy_of

    scene = as_scene(scene)
    out = dict(Ro=float(scene.Ro), P=float(scene.P), V=float(scene.V), Gv=float(scene.Gv),
               convention=scene.convention)
    mat = energy_of(scene.material)
    if mat is None:
        out["material"] = scene.material
    else:
        out.update(material=mat.name, **mat.values(scene.material))
    if scene.electric is None:
        out["electric"] = False
    elif (diel := energy_of(scene.electric)) is None:
        out["electric"] = scene.electric
    else:
        out.update(dielectric=diel.name, electric=True, **diel.values(scene.electric))
    if "Jm" not in out:
        out["Jm"] = None  # (not the default J_m: a material without one)
    return out
