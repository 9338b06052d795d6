"""A sweep configuration: the TOML tables, checked before anything is computed.

Tables: `[scene]` fixed values (defaults: `egjax.DEFAULT_SCENE`), `[grid]` swept values (lists;
`m`, the modes searched for the extreme CGR, is required), `[output] path` (`.nc` or `.zarr`),
optional `[solver]` (`egjax.SolverSettings` and `chunk`), `[executor]` (how, not what: not in the
hash), `[material]` and `[dielectric]` (a name of the energy registry and its parameters, or for
the material `energy = "package.module:function"` with `params`). `[scene]` and `[grid]` take the
scene's numbers (Gv, P, V, Ro), the convention and any scalar parameter of the chosen energies by
its registry key (Jm, alpha, beta; c2, gamma6, d_sat); the energy tables take their own
parameters by field name. A `ConfigError` names the offending key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
from collections.abc import Mapping
from typing import Any

from .._checks import RANGES, ParameterError
from .._energies import DIELECTRICS, MATERIALS, ChoiceError, check_choice, keys_taken
from .._methods import METHOD_NAMES
from .._scene import CONVENTIONS as _SCENE_CONVENTIONS
from .._scenes import DEFAULT_SCENE as _DEFAULT
from .._settings import AUTO, SolverSettings
from .points import import_energy, material_spec, point_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "SweepConfig", "load_sweep_config"]



# The registry is read when a config is loaded (not when this module is imported), so that a new
# entry in MATERIALS / DIELECTRICS is a new [material] / [dielectric] name with its keys.
def energy_keys() -> tuple[str, ...]:
    """The scalar parameters of the registered energies, by key (Ogden's term lists go in [material])."""
    return tuple(dict.fromkeys(p.key for e in (*MATERIALS.values(), *DIELECTRICS.values()) for p in e.params
                               if not p.terms))


def numbers() -> dict[str, tuple]:
    """[scene] / [grid] number keys -> (allowed, predicate): `RANGES`, or an energy parameter's own
    range where RANGES has none."""
    own = {p.key: (p.allowed, p.ok) for e in (*MATERIALS.values(), *DIELECTRICS.values()) for p in e.params}
    return {k: RANGES[k] if k in RANGES else own[k] for k in ("Gv", "P", "V", "Ro", *energy_keys())}


def scene_keys() -> tuple[str, ...]:
    return (*numbers(), "convention")

CONVENTIONS = tuple(_SCENE_CONVENTIONS)  # the one registry of names (`egjax.CONVENTIONS`)
DEFAULT_SCENE = dict(_DEFAULT.params)
# chunk: points per saved part; 32 = two batches of `_api.MAX_BATCH` points, one per core
DEFAULT_SOLVER = dict(dataclasses.asdict(SolverSettings()), chunk=32)
SOLVER_KEYS = {"method": "a method name", **{k: RANGES[k][0] for k in ("rtol", "eta_max", "n_scan", "chunk")}}
EXECUTOR_KEYS = {
    "workers": "an integer >= 1 (worker processes of an embedded dask cluster)",
    "scheduler": "a scheduler address such as \"tcp://host:8786\"",
    "retries": "an integer >= 0 (retries of a failed task)",
}
SECTIONS = ("scene", "grid", "output", "solver", "executor", "material", "dielectric", "path")
# [path]: the path of every point (default: the growth path); along V or P at a fixed growth
PATH_KEYS = {
    "along": "one of \"growth\", \"V\", \"P\" (the traced load; growth is the growth search)",
    "gamma": "a number > 0 (the fixed radial growth along V or P; default 1)",
    "eta": "a number > 0 (the fixed hoop growth along V or P; default 1)",
    "load_max": "a number other than 0 (the end of the range; along P < 0 is external pressure; along V > 0)",
    "stretch_max": "a number > 1 (the bound of the elastic inner hoop stretch lambda_i/eta)",
    "stretch_min": "a number in (0, 1) (its lower bound, for a compressed shell)",
}


class ConfigError(ValueError):
    """A sweep configuration was refused (the message names the key or the file)."""


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """A validated sweep: fixed scene values, swept values (in the file's order), output, solver."""

    scene: dict[str, Any]
    grid: dict[str, list]
    path: str
    solver: dict[str, Any]
    executor: dict[str, Any] = dataclasses.field(default_factory=dict)  # how, not what: not in the hash
    material: dict[str, Any] = dataclasses.field(default_factory=dict)  # [material]; {} = Gent / neo-Hookean by Jm
    dielectric: dict[str, Any] = dataclasses.field(default_factory=dict)  # [dielectric]; {} = the paper's coupling
    load_path: dict[str, Any] = dataclasses.field(default_factory=dict)  # [path]; {} = the growth path

    @property
    def along(self) -> str:
        return self.load_path.get("along", "growth")

    @property
    def dims(self) -> list[str]:
        return list(self.grid)

    @property
    def point_dims(self) -> list[str]:
        return [d for d in self.grid if d != "m"]

    @property
    def settings(self) -> SolverSettings:
        """The solver settings of `[solver]` (without `chunk`, which is how the work is cut)."""
        return SolverSettings(**{k: v for k, v in self.solver.items() if k != "chunk"})

    def to_json(self) -> str:
        d = dict(scene=self.scene, grid=self.grid, output=dict(path=self.path), solver=self.solver)
        if self.material:
            d["material"] = self.material
        if self.dielectric:
            d["dielectric"] = self.dielectric
        if self.load_path:
            d["path"] = self.load_path
        return json.dumps(d, sort_keys=True, default=json_default)

    def points(self) -> list[dict]:
        """Every point of the grid (C order over the swept names), each a dict of scene values
        (and the specs of `[material]` and `[dielectric]`, `material_spec`)."""
        pdims = self.point_dims
        out = []
        for combo in itertools.product(*(self.grid[d] for d in pdims)):
            p = dict(self.scene)
            p.update(zip(pdims, combo, strict=True))
            if self.material:
                p["material"] = material_spec(self.material)
            if self.dielectric:
                p["dielectric"] = material_spec(self.dielectric)
            out.append(p)
        return out

    def digest(self) -> str:
        from .. import __version__

        return hashlib.sha256((self.to_json() + __version__).encode()).hexdigest()[:16]


def json_default(x):
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    raise TypeError(x)


def _number(where: str, key: str, x) -> float:
    allowed, ok = numbers()[key]
    if key == "Jm" and isinstance(x, str) and x.strip().lower() in ("inf", "infinity"):
        x = math.inf
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ConfigError(f"{where}.{key} must be {allowed}; got {x!r} ({type(x).__name__})")
    x = float(x)
    if math.isnan(x) or not ok(x) or (math.isinf(x) and key != "Jm"):
        raise ConfigError(f"{where}.{key} must be {allowed}; got {x!r}")
    return x


def _convention(where: str, x) -> str:
    if x not in CONVENTIONS:
        raise ConfigError(f"{where}.convention must be one of {CONVENTIONS}; got {x!r}")
    return x


def _solver(d: Mapping) -> dict:
    out = dict(DEFAULT_SOLVER)
    for k, v in d.items():
        if k not in SOLVER_KEYS:
            raise ConfigError(f"unknown key solver.{k}; allowed: {sorted(SOLVER_KEYS)}")
        if k == "method":
            if not isinstance(v, str) or v not in (AUTO, *METHOD_NAMES):
                raise ConfigError(f"solver.method must be one of {[AUTO, *sorted(METHOD_NAMES)]}; got {v!r}")
            out[k] = v
            continue
        allowed, ok = RANGES[k]
        integer = k in ("n_scan", "chunk")
        if k == "eta_max" and isinstance(v, str) and v.strip().lower() in ("inf", "infinity"):
            v = math.inf
        if isinstance(v, bool) or not isinstance(v, int if integer else (int, float)):
            raise ConfigError(f"solver.{k} must be {allowed}; got {v!r}")
        if math.isnan(v) or (math.isinf(v) and k != "eta_max") or not ok(v):
            raise ConfigError(f"solver.{k} must be {allowed}; got {v!r}")
        out[k] = v if integer else float(v)
    return out


def _read(source) -> tuple[dict, str]:
    """The TOML file as a dict and its folder; a file that cannot be read is a `ConfigError`
    naming it (no such file, a directory, no permission, not UTF-8, not TOML)."""
    try:
        with open(source, "rb") as f:
            raw = tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{source}: is a directory, not a TOML file") from None
    except PermissionError:
        raise ConfigError(f"{source}: not readable (permission denied)") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{source}: not a text file (TOML is UTF-8)") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source}: not valid TOML ({e})") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot be read ({e.strerror or e})") from None
    return raw, os.path.dirname(os.path.abspath(source))


def load_sweep_config(source: str | os.PathLike | Mapping) -> SweepConfig:
    """Parse and validate a sweep configuration (a TOML file or an equivalent dict).

    Sections: `[scene]` fixed values (defaults `egjax.DEFAULT_SCENE`), `[grid]` swept values
    (lists; `m` is required: the modes searched for the extreme CGR), `[output] path` (`.nc` or
    `.zarr`), optional `[solver]` (`method`, `rtol`, `eta_max`, `n_scan`, `chunk`), `[executor]`,
    `[material]`, `[dielectric]` (module docstring), `[path]` (along V or P at a fixed growth:
    `along`, `gamma`, `eta`, `load_max`, `stretch_max`, `stretch_min`). Everything is checked before any
    computation; a `ConfigError` names the offending key.
    """
    if isinstance(source, Mapping):
        raw, base_dir = dict(source), "."
    else:
        raw, base_dir = _read(source)
    for k in raw:
        if k not in SECTIONS:
            raise ConfigError(f"unknown section [{k}]; allowed: " + ", ".join(f"[{s}]" for s in SECTIONS))
    for k in SECTIONS:
        if k in raw and not isinstance(raw[k], Mapping):
            raise ConfigError(f"[{k}] must be a table")
    scene = dict(DEFAULT_SCENE)
    given = {}  # key -> where the user gave it ("scene" or "grid"); defaults are not given
    for k, v in raw.get("scene", {}).items():
        if k not in scene_keys():
            raise ConfigError(f"unknown key scene.{k}; allowed: {list(scene_keys())}")
        scene[k] = _convention("scene", v) if k == "convention" else _number("scene", k, v)
        given[k] = "scene"
    grid: dict[str, list] = {}
    for k, vs in raw.get("grid", {}).items():
        if k not in (*scene_keys(), "m"):
            raise ConfigError(f"unknown key grid.{k}; allowed: {[*scene_keys(), 'm']}")
        if not isinstance(vs, list) or not vs:
            raise ConfigError(f"grid.{k} must be a non-empty list; got {vs!r}")
        if k == "m":
            if any(isinstance(v, bool) or not isinstance(v, int) or v < 2 for v in vs):
                raise ConfigError(f"grid.m must be a list of integers >= 2 (m = 1 is a rigid translation); got {vs!r}")
            vals: list = [int(v) for v in vs]
        elif k == "convention":
            vals = [_convention("grid", v) for v in vs]
        else:
            vals = [_number("grid", k, v) for v in vs]
        if len(set(vals)) != len(vals):
            raise ConfigError(f"grid.{k} has repeated values: {vs!r}")
        grid[k] = vals
        scene.pop(k, None)
        given[k] = "grid"
    if "m" not in grid:
        raise ConfigError("grid.m is required: the list of modes (integers >= 2) searched for the extreme CGR")
    path = _output(raw.get("output", {}), base_dir)
    material = _material_table(raw.get("material", {}))
    dielectric = _dielectric_table(raw.get("dielectric", {}))
    _check_energies(scene, grid, given, material, dielectric)
    # defaults of energy parameters the chosen energies do not take (J_m of the default scene with
    # a user's material) leave the scene, so that the configuration (its JSON, as workers and the
    # store read it back, and its hash) holds only what applies
    keep = _takes(material, dielectric) | {"alpha"}
    for k in [k for k in scene if k in energy_keys() and k not in keep and k not in given]:
        del scene[k]
    load_path = _path(raw.get("path", {}), grid, path)
    executor = _executor(raw.get("executor", {}))
    if load_path and executor:
        raise ConfigError("[path] along V or P runs in process: [executor] is for growth-path sweeps")
    return SweepConfig(scene=scene, grid=grid, path=path, solver=_solver(raw.get("solver", {})),
                       executor=executor, material=material, dielectric=dielectric, load_path=load_path)


def _path(d: Mapping, grid: Mapping, out: str) -> dict:
    """`[path]`: along V or P at a fixed growth (an empty table or along = "growth": the growth
    path, as without it)."""
    for k in d:
        if k not in PATH_KEYS:
            raise ConfigError(f"unknown key path.{k}; allowed: {sorted(PATH_KEYS)}")
    along = d.get("along", "growth")
    if along not in ("growth", "V", "P"):
        raise ConfigError(f"path.along must be {PATH_KEYS['along']}; got {along!r}")
    if along == "growth":
        extra = sorted(set(d) - {"along"})
        if extra:
            raise ConfigError(f"path.{extra[0]} applies along V or P only (the growth path sets its own growth)")
        return {}
    if along in grid:
        raise ConfigError(f"grid.{along} cannot be swept along {along}: it is the traced load")
    if out.endswith(".zarr"):
        raise ConfigError("[path] along V or P writes a netCDF store (output.path ending in .nc)")
    spec: dict[str, Any] = dict(along=along)
    checks = dict(gamma=lambda x: x > 0, eta=lambda x: x > 0, stretch_max=lambda x: x > 1,
                  stretch_min=lambda x: 0 < x < 1,
                  load_max=(lambda x: x > 0) if along == "V" else (lambda x: x != 0))
    for k in ("gamma", "eta", "load_max", "stretch_max", "stretch_min"):
        if k not in d:
            continue
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or not checks[k](v):
            allowed = PATH_KEYS[k] if not (k == "load_max" and along == "V") else "a voltage > 0 along V"
            raise ConfigError(f"path.{k} must be {allowed}; got {v!r}")
        spec[k] = float(v)
    return spec


def _output(out: Mapping, base_dir: str) -> str:
    for k in out:
        if k != "path":
            raise ConfigError(f"unknown key output.{k}; allowed: ['path']")
    path = out.get("path")
    if path is None:
        raise ConfigError("output.path is required: a file name ending in .nc (netCDF) or .zarr, e.g. [output] "
                          "path = \"sweep.nc\"")
    if not isinstance(path, str) or not path.endswith((".nc", ".zarr")):
        raise ConfigError(f"output.path must be a name ending in .nc (netCDF) or .zarr (a store many workers "
                          f"write); got {path!r}")
    return path if os.path.isabs(path) else os.path.join(base_dir, path)


def _named_table(section: str, d: dict, registry: Mapping) -> str:
    """Pop `name` from a `[material]`/`[dielectric]` table and check it and its keys (the named
    entry's parameters by field name)."""
    name = d.pop("name", None)
    if name not in registry:
        raise ConfigError(f"{section}.name must be one of {sorted(registry)}; got {name!r}")
    fields = [p.field for p in registry[name].params]
    for k in d:
        if k not in fields:
            raise ConfigError(f"unknown key {section}.{k} for {name!r}; allowed: {fields}")
    return name


def _table_values(section: str, name: str, d: Mapping, registry: Mapping) -> dict:
    """The parameters of a named table, checked against their registry ranges (by field name)."""
    out: dict[str, Any] = dict(name=name)
    for p in registry[name].params:
        if p.field not in d:
            continue
        v = d[p.field]
        if p.terms:
            if not (isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                      for x in v)):
                raise ConfigError(f"{section}.{p.field} must be a non-empty list of numbers; got {v!r}")
            out[p.field] = [float(x) for x in v]
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{section}.{p.field} must be {p.allowed}; got {v!r}")
        try:
            p.check(v)
        except ParameterError:
            raise ConfigError(f"{section}.{p.field} must be {p.allowed}; got {v!r}") from None
        out[p.field] = float(v)
    return out


def _material_table(d: Mapping) -> dict:
    """`[material]`: `name` (one of `egjax.MATERIALS`) and its parameters, or `energy =
    "package.module:function"` (W = function(I1, I2, **params)) with `params = {...}`."""
    if not d:
        return {}
    d = dict(d)
    if ("name" in d) == ("energy" in d):
        raise ConfigError("[material] needs exactly one of name = \"mooney-rivlin\" (etc.) and energy = "
                          "\"package.module:function\"")
    if "energy" in d:
        spec = d.pop("energy")
        params = d.pop("params", {})
        if d:
            raise ConfigError(f"unknown key material.{sorted(d)[0]}; with energy = ... allowed: ['energy', 'params']")
        if not isinstance(spec, str) or spec.count(":") != 1:
            raise ConfigError(f"material.energy must be \"package.module:function\"; got {spec!r}")
        if not isinstance(params, Mapping) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                  for v in params.values()):
            raise ConfigError(f"material.params must be a table of numbers; got {params!r}")
        try:
            import_energy(spec)  # refused now if it cannot be imported
        except (ImportError, TypeError) as e:
            raise ConfigError(str(e)) from None
        return dict(energy=spec, params={k: float(v) for k, v in params.items()})
    name = _named_table("material", d, MATERIALS)
    return _table_values("material", name, d, MATERIALS)


def _dielectric_table(d: Mapping) -> dict:
    """`[dielectric]`: `name` (one of `egjax.DIELECTRICS`) and its parameters (e.g. `gamma6` for
    k6, `d_sat` for saturating; alpha and beta usually from [scene] or [grid])."""
    if not d:
        return {}
    d = dict(d)
    name = _named_table("dielectric", d, DIELECTRICS)
    return _table_values("dielectric", name, d, DIELECTRICS)


def _choice(material: Mapping, dielectric: Mapping) -> tuple[str | None, str, bool]:
    """(material name or None, dielectric name, whether the material is a user's own energy)."""
    user = bool(material) and material.get("name") is None
    return (material.get("name") or material.get("energy")) if material else None, dielectric.get("name", "paper"), user


def _takes(material: Mapping, dielectric: Mapping) -> set:
    """The energy keys of [scene]/[grid] that the chosen material and dielectric take."""
    name, dname, user = _choice(material, dielectric)
    return keys_taken(name, dname, user_material=user)


def _check_energies(scene: Mapping, grid: Mapping, given: Mapping, material: Mapping, dielectric: Mapping) -> None:
    """The energies' parameters: each in one place (its table, or [scene]/[grid]), then the
    registry's rules (`check_choice`: keys that the chosen energies do not take, required ones,
    conflicting pairs), then one point's energy objects built."""
    name, dname, user = _choice(material, dielectric)
    tables = (("material", material, None if user or not material else MATERIALS[name]),
              ("dielectric", dielectric, DIELECTRICS[dname]))
    in_tables = set()
    for section, table, entry in tables:
        for p in entry.params if entry is not None else ():
            if p.field in table:
                if p.key in given:
                    raise ConfigError(f"{section}.{p.field} and {given[p.key]}.{p.key} give the same parameter twice")
                in_tables.add(p.key)

    def spell(key: str) -> str:
        if key in ("material", "dielectric"):
            return f"[{key}]"
        if key == "convention":
            return f"{given.get('convention', 'scene')}.convention"
        if key not in given and key not in in_tables:  # a required one: its table's field
            for section, _, entry in tables:
                if entry is not None and key in entry.keys:
                    return f"{section}.{entry.param(key).field}"
        return ".".join(_where(key, material, dielectric, given))

    def values(key: str) -> list:  # a key's values: from the table of the energy that takes it, or [scene]/[grid]
        for _, table, entry in tables:
            if entry is not None and key in entry.keys and entry.param(key).field in table:
                return [table[entry.param(key).field]]
        return list(grid.get(key, [scene[key]] if key in scene else []))

    try:
        check_choice(name, dname, [k for k in given if k in energy_keys()] + sorted(in_tables), spell=spell,
                     conventions=grid.get("convention", [scene.get("convention", DEFAULT_SCENE["convention"])]),
                     Jm=values("Jm"), alpha=values("alpha"), user_material=user)
    except ChoiceError as e:
        raise ConfigError(str(e)) from None
    # one point of each energy built now: what involves several parameters (Ogden's sum of mu alpha)
    probe = dict(scene, **{k: v[0] for k, v in grid.items() if k != "m"})
    if any(v != 0.0 for v in grid.get("V", [scene.get("V", 0.0)])):
        probe["V"] = 1.0  # a point with a field: the dielectric is built too
    if material:
        probe["material"] = material_spec(material)
    if dielectric:
        probe["dielectric"] = material_spec(dielectric)
    try:
        point_scene(probe)
    except ParameterError as e:
        section, field = _where(e.key, material, dielectric, given)
        raise ConfigError(e.named(f"{section}.{field}")) from None
    except ValueError as e:
        raise ConfigError(f"[material] / [dielectric]: {e}") from None


def _where(key: str, material: Mapping, dielectric: Mapping, given: Mapping) -> tuple[str, str]:
    """The config key of a registry parameter (for messages)."""
    for section, table, registry in (("material", material, MATERIALS), ("dielectric", dielectric, DIELECTRICS)):
        entry = registry.get(table.get("name")) if table else None
        for p in entry.params if entry is not None else ():
            if p.key == key and p.field in table:
                return section, p.field
    return given.get(key, "scene"), key


def _executor(d: Mapping) -> dict:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if k not in EXECUTOR_KEYS:
            raise ConfigError(f"unknown key executor.{k}; allowed: {sorted(EXECUTOR_KEYS)}")
        if k == "scheduler":
            if not isinstance(v, str) or not v.strip():
                raise ConfigError(f"executor.scheduler must be {EXECUTOR_KEYS[k]}; got {v!r}")
        elif isinstance(v, bool) or not isinstance(v, int) or v < (1 if k == "workers" else 0):
            raise ConfigError(f"executor.{k} must be {EXECUTOR_KEYS[k]}; got {v!r}")
        out[k] = v
    if "workers" in out and "scheduler" in out:
        raise ConfigError("executor.workers and executor.scheduler exclude each other: "
                          "start a cluster here, or join one")
    return out
