"""The one registry of energies: every material and dielectric once, with its name, its parameters
(defaults, allowed ranges, what they are) and a label.

`make_scene(material="mooney-rivlin", c2=0.2)`, the command line's flags (`--material`, `--c2`,
...), the sweep's `[material]` / `[dielectric]` tables, the derivative labels of
`egjax.sensitivity`, the scene records of every result and the table on docs/energies.md are all
generated from `MATERIALS` and `DIELECTRICS` here. A new built-in energy is one class (a file of
`_energies/`) and one `Energy` entry below; nothing else names it.

A parameter's `key` is its flat name, unique over all energies: the `make_scene` keyword, the
sweep's `[scene]` / `[grid]` key, the derivative label and the command-line flag (`--key`, with
`-` for `_`). Where a class field would clash with another energy's (Ogden's `alpha` with the
electric coupling), the key carries the energy's name (`ogden_alpha`); inside the energy's own
`[material]` table the field name is used (`alpha = [...]`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import equinox as eqx
import numpy as np

from .._checks import RANGES, ParameterError
from .._defaults import SCENE
from ._abstract import AbstractDielectric, AbstractMaterial
from .dielectrics import Electric, ElectricK6, SaturatingDielectric
from .gent import Gent, GentGent
from .mooney_rivlin import MooneyRivlin
from .neo_hookean import NeoHookean
from .ogden import Ogden
from .user import FunctionMaterial

__all__ = ["DIELECTRICS", "ChoiceError", "Energy", "MATERIALS", "Parameter", "check_choice", "energy_of", "keys_taken",
           "parameters_of", "describe", "record"]


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One parameter of an energy.

    - `key`: the flat name (see the module docstring); `field`: the class field (default `key`).
    - `default`: the value when none is given (None: required).
    - `allowed`, `ok`: the allowed range in words and as a predicate (default: the `RANGES` entry
      of `key`); the class checks it again, and checks what involves several parameters.
    - `terms`: a list, one value per term (Ogden's mu_p, alpha_p).
    - `text`: what it is; `example`: a valid value (the docs' table, the registry's test).
    """

    key: str
    text: str
    default: float | None = None
    field: str | None = None
    allowed: str | None = None
    ok: Callable | None = None
    terms: bool = False
    example: Any = None

    def __post_init__(self):
        if self.field is None:
            object.__setattr__(self, "field", self.key)
        if self.allowed is None and self.key in RANGES:
            allowed, ok = RANGES[self.key]
            object.__setattr__(self, "allowed", allowed)
            object.__setattr__(self, "ok", ok if self.ok is None else self.ok)

    @property
    def flag(self) -> str:
        """The command-line flag of a scalar parameter (`--d-sat`)."""
        return "--" + self.key.replace("_", "-")

    def check(self, x) -> None:
        """Raise a `ParameterError` if a concrete value is outside the allowed range."""
        if self.ok is None:
            return
        a = np.asarray(x, float)
        if a.size == 0 or not np.all(np.isfinite(a)) or not np.all(self.ok(a)):
            raise ParameterError(self.key, self.allowed, a.tolist() if a.ndim else float(a))


@dataclasses.dataclass(frozen=True)
class Energy:
    """A registered material or dielectric: `name` (`make_scene(material=name)`, `--material
    name`, `[material] name = ...`), the class, its parameters, a `label` for text and the
    energy's `formula` (per unit shear modulus; for the docs)."""

    name: str
    cls: type
    label: str
    formula: str
    params: tuple[Parameter, ...] = ()
    note: str = ""

    @property
    def kind(self) -> str:
        return "dielectric" if issubclass(self.cls, AbstractDielectric) else "material"

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.params)

    @property
    def terms(self) -> tuple[Parameter, ...]:
        """The list-valued parameters (given together on the command line as `--name A:B,...`)."""
        return tuple(p for p in self.params if p.terms)

    def param(self, key: str) -> Parameter:
        return next(p for p in self.params if p.key == key)

    def build(self, values: Mapping[str, Any]):
        """The energy object from flat values (by key; defaults for those not given). A required
        parameter that is missing raises a `ParameterError` naming its key."""
        kwargs = {}
        for p in self.params:
            v = values.get(p.key, p.default)
            if v is None:
                raise ParameterError(p.key, f"{p.text} of {self.kind} {self.name!r}", None)
            kwargs[p.field] = list(v) if p.terms else v
        return self.cls(**kwargs)

    def values(self, obj) -> dict[str, Any]:
        """The parameters of an object of this energy by key (floats; lists for terms)."""
        out = {}
        for p in self.params:
            a = np.asarray(getattr(obj, p.field))
            out[p.key] = a.tolist() if p.terms else float(a)
        return out


MATERIALS: dict[str, Energy] = {e.name: e for e in (
    Energy("neo-hookean", NeoHookean, "neo-Hookean", "(I1 - 3)/2", note="the J_m -> infinity limit of Gent"),
    Energy("gent", Gent, "Gent", "-(J_m/2) ln(1 - (I1 - 3)/J_m)",
           (Parameter("Jm", "limiting chain extensibility J_m", SCENE["Jm"],
                      allowed="a finite number > 0 (J_m = inf is the neo-Hookean material)",
                      ok=lambda x: (x > 0) & np.isfinite(x), example=20.0),),
           note="the paper's material (Section 3.2)"),
    Energy("mooney-rivlin", MooneyRivlin, "Mooney-Rivlin", "((1 - c2)(I1 - 3) + c2 (I2 - 3))/2",
           (Parameter("c2", "the weight c2 of I2", example=0.2),)),
    Energy("gent-gent", GentGent, "Gent-Gent", "-(1 - c2)(J_m/2) ln(1 - (I1 - 3)/J_m) + (3 c2/2) ln(I2/3)",
           (Parameter("Jm", "limiting chain extensibility J_m", SCENE["Jm"], allowed="a finite number > 0",
                      ok=lambda x: (x > 0) & np.isfinite(x), example=20.0),
            Parameter("c2", "the weight c2 of I2", example=0.2)),
           note="Pucci-Saccomandi; c2 = 0 is Gent"),
    Energy("ogden", Ogden, "Ogden", "sum_p mu_p/alpha_p (l1^alpha_p + l2^alpha_p + l3^alpha_p - 3)",
           (Parameter("ogden_mu", "term moduli mu_p (sum_p mu_p alpha_p = 2)", field="mu", terms=True,
                      example=[1.2, 0.1]),
            Parameter("ogden_alpha", "term exponents alpha_p", field="alpha", terms=True, example=[1.5, 2.0])),
           note="in the principal stretches"),
)}

DIELECTRICS: dict[str, Energy] = {e.name: e for e in (
    Energy("paper", Electric, "the paper's coupling", "(alpha K4 + beta K5)/2",
           (Parameter("alpha", "electric coupling alpha (Eq. 30)", SCENE["alpha"], example=0.0),
            Parameter("beta", "electric coupling beta (Eq. 30)", SCENE["beta"], example=0.5)),
           note="Eq. 30; the paper convention is defined for it"),
    Energy("k6", ElectricK6, "K6 coupling", "(alpha K4 + beta K5 + gamma6 K6)/2",
           (Parameter("alpha", "electric coupling alpha (Eq. 30)", SCENE["alpha"], example=0.0),
            Parameter("beta", "electric coupling beta (Eq. 30)", SCENE["beta"], example=0.5),
            Parameter("gamma6", "K6 coupling gamma6, K6 = (c_a^2 D_g).D_g", example=0.2))),
    Energy("saturating", SaturatingDielectric, "saturating dielectric", "(beta/2) K5 (1 + K5/(2 d_sat^2))",
           (Parameter("beta", "electric coupling beta (Eq. 30)", SCENE["beta"], allowed="a number > 0",
                      ok=lambda x: x > 0, example=0.5),
            Parameter("d_sat", "the displacement d_sat", example=0.5)),
           note="E not linear in D; no K4 term (no alpha)"),
)}

class ChoiceError(ValueError):
    """A choice of energies that breaks one of `check_choice`'s rules; `key` is the parameter (or
    `material`, `dielectric`, `convention`) it concerns, the message spells it as the caller does."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(message)


def keys_taken(material: str | None, dielectric: str, *, user_material: bool = False) -> set[str]:
    """The flat keys that a choice of energies takes: the dielectric's and the material's (`material`
    None: the default material, which takes `Jm`; a user's own energy: none)."""
    if user_material:
        return set(DIELECTRICS[dielectric].keys)
    return set(DIELECTRICS[dielectric].keys) | ({"Jm"} if material is None else set(MATERIALS[material].keys))


def check_choice(material: str | None, dielectric: str, given: Iterable[str], *, spell: Callable[[str], str] = str,
                 conventions: Iterable[str] = (), Jm: Iterable[float] = (), alpha: Iterable[float] = (),
                 user_material: bool = False) -> None:
    """The rules of a choice of energies by name, stated once for the command line's flags and a
    sweep's configuration (each spells a key its own way: `spell("c2")` is `--c2` or
    `material.c2`; `spell("material")` is `--material` or `[material]`). Raises `ChoiceError`:

    1. a parameter in `given` that neither energy takes (`material` None: the default material,
       Gent, or neo-Hookean where J_m = inf, which takes `Jm`; `user_material`: a user's own
       energy, which takes none of the registry's keys); alpha is rule 5's;
    2. a required parameter of either energy not in `given`;
    3. J_m = inf (in `Jm`) for a named material that takes a finite J_m (inf is the neo-Hookean
       material);
    4. the paper convention (in `conventions`) with a dielectric other than the paper's coupling
       (the class attribute `paper`, which `Paper.check` reads for energy objects);
    5. alpha != 0 (in `alpha`) for a dielectric without K4 term (alpha = 0, the default scene's,
       is allowed).

    `make_scene` keeps its keyword semantics (J_m, alpha, beta defaults ignored where they do not
    apply) and checks the energy objects themselves."""
    mat = None if material is None or user_material else MATERIALS[material]
    diel = DIELECTRICS[dielectric]
    implicit = material is None and not user_material
    takes = keys_taken(material, dielectric, user_material=user_material)
    material_keys = {p.key for e in MATERIALS.values() for p in e.params}
    alpha = [float(a) for a in alpha]
    for key in given:
        if key in takes or (key == "alpha" and "alpha" not in diel.keys):  # alpha: rule 5 says it
            continue
        own = key in material_keys
        entry = (MATERIALS["gent"] if implicit else mat) if own else diel
        name = entry.name if entry is not None else str(material)
        these = ", ".join(dict.fromkeys(spell(k) for k in entry.keys)) if entry is not None else ""
        raise ChoiceError(key, f"{spell(key)} does not apply to {spell('material' if own else 'dielectric')} {name} "
                               f"(it takes {these or 'no parameters'})")
    for entry in (mat, diel):
        for p in entry.params if entry is not None else ():
            if p.default is None and p.key not in given:
                what = "; ".join(q.text for q in entry.terms) if p.terms else f"{p.text}: {p.allowed}"
                raise ChoiceError(p.key, f"{spell(entry.kind)} {entry.name} needs {spell(p.key)} ({what})")
    if mat is not None and "Jm" in mat.keys and any(math.isinf(float(j)) for j in Jm):
        raise ChoiceError("Jm", f"{spell('Jm')} = inf is the neo-Hookean material: {spell('material')} {mat.name} "
                                f"takes a finite J_m > 0 (or choose {spell('material')} neo-hookean)")
    if not diel.cls.paper and "paper" in conventions:
        raise ChoiceError("convention", f"{spell('dielectric')} {diel.name}: the paper convention is defined for the "
                                        f"paper's coupling only; use the consistent convention ({spell('convention')})")
    if "alpha" not in diel.keys and any(a != 0.0 for a in alpha):
        raise ChoiceError("alpha", f"{spell('alpha')} must be 0 for {spell('dielectric')} {diel.name} (its energy has "
                                   "no K4 term)")


def energy_of(obj) -> Energy | None:
    """The registry entry of an energy object (None for a user's own class or function)."""
    return next((e for e in (*MATERIALS.values(), *DIELECTRICS.values()) if e.cls is type(obj)), None)


def _leaves(obj, prefix: str = "") -> dict[str, Any]:
    """The float parameters of an unregistered energy by field name (array fields as name1,
    name2, ...; a user function's params by their keys)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        items = v.items() if isinstance(v, dict) else [(f.name, v)]
        for name, x in items:
            if eqx.is_inexact_array(x):
                out.update({prefix + name: x} if x.ndim == 0 else
                           {f"{prefix}{name}{i + 1}": x[i] for i in range(x.shape[0])})
    return out


def parameters_of(obj) -> dict[str, Any]:
    """The differentiable parameters of an energy object by label, in registry order, as they are
    (arrays, tracers or derivatives of the object's leaves): `Jm`; `ogden_mu1`, `ogden_mu2`, ...
    for a term parameter; a user function's params by their keys."""
    entry = energy_of(obj)
    if entry is None:
        return _leaves(obj)
    out = {}
    for p in entry.params:
        x = getattr(obj, p.field)
        out.update({f"{p.key}{i + 1}": x[i] for i in range(x.shape[0])} if p.terms else {p.key: x})
    return out


def _number(x) -> str:
    return f"{float(x):g}"


def describe(obj) -> str:
    """One line for text output: `Gent (J_m = 20)`, `the paper's coupling (alpha = 0, beta = 0.5)`."""
    entry = energy_of(obj)
    if entry is None:
        name = _user_name(obj)
        vals = {k: np.asarray(v) for k, v in _leaves(obj).items()}
    else:
        name, vals = entry.label, entry.values(obj)
    if not vals:
        return name
    if entry is not None:  # the class's own names read best in a sentence (Ogden's mu, alpha)
        vals = {entry.param(k).field: v for k, v in vals.items()}
    shown = ", ".join(f"{k} = " + (_number(v) if np.ndim(v) == 0 else "[" + ", ".join(map(_number, v)) + "]")
                      for k, v in vals.items())
    return f"{name} ({shown})"


def _user_name(obj) -> str:
    if isinstance(obj, FunctionMaterial):
        fn = obj.fn
        return f"the function {getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
    return f"{type(obj).__module__}.{type(obj).__qualname__}"


def record(obj) -> dict[str, Any] | None:
    """A JSON-safe record of an energy object: `{"name": "gent", "Jm": 20.0}`; a user's own energy
    by its class or function and its float parameters; None for no energy."""
    if obj is None:
        return None
    entry = energy_of(obj)
    if entry is None:
        vals = {k: float(v) for k, v in _leaves(obj).items() if np.ndim(v) == 0}
        return {"name": _user_name(obj), **vals}
    return {"name": entry.name, **entry.values(obj)}


def table_markdown() -> str:
    """The registry as the Markdown table of docs/energies.md (generated when the site is built)."""
    rows = ["| kind | name | class | energy | parameters (default; allowed) |", "|---|---|---|---|---|"]
    for entry in (*MATERIALS.values(), *DIELECTRICS.values()):
        ps = "; ".join(f"`{p.key}`: {p.text}" + (f" (default {p.default:g})" if p.default is not None else
                                                 " (required)") + (f", {p.allowed}" if p.allowed else "")
                       for p in entry.params) or "none"
        note = f" ({entry.note})" if entry.note else ""
        rows.append(f"| {entry.kind} | `{entry.name}` | `{entry.cls.__name__}` | {entry.formula}{note} | {ps} |")
    return "\n".join(rows)


def _check_registry() -> None:
    """Every key names one parameter (the same meaning wherever two energies share it), and every
    entry's class is an energy of its kind."""
    seen: dict[str, Parameter] = {}
    for entry in (*MATERIALS.values(), *DIELECTRICS.values()):
        assert issubclass(entry.cls, (AbstractMaterial, AbstractDielectric)), entry.name
        for p in entry.params:
            if p.key in seen:  # a shared key means the same quantity (its range may differ by energy)
                assert seen[p.key].text == p.text and seen[p.key].terms == p.terms, p.key
            seen[p.key] = p


_check_registry()
