"""Batched parameter sweeps: a TOML grid -> one labelled `xarray.Dataset` on disk (netCDF).

Layout of the work. The grid is the Cartesian product of the swept scene parameters (any of
Gv, P, V, beta, alpha, Jm, Ro, convention) and the modes `m`. All modes of one scene are solved
together (they share the base state, `critical_modes`), so a *point* is one scene and a point's
result holds every mode. Points are grouped by the structure their scene needs (convention,
neo-Hookean or Gent, electric coupling or none: a V = 0 point carries no electric unknowns) and
each group is cut into chunks of `chunk` points (`_api.solve_points`): on a CPU one point per call
of the shared compiled program, the points on a thread pool, one per core (a vmapped adaptive solve
would wait for its slowest lane); elsewhere the chunk's points vmapped in one call and, with
several devices, sharded along the point axis (`jax.sharding`).

Durability. Each finished chunk is written atomically (temporary file + `os.replace`) to
`<path>.parts/`; a rerun of the same configuration skips the chunks already there, so an
interrupted sweep loses at most the chunk in flight. The final store is written to a temporary
name and renamed, so it is never half written; the parts are removed afterwards. A configuration
whose hash differs from the one on disk is refused (pass `force=True` to start over).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._api import solve_points as api_solve_points
from ._checks import RANGES
from ._methods import AbstractImpedanceMethod
from ._results import STATUS_NAMES
from ._scene import CONVENTIONS as _SCENE_CONVENTIONS, make_scene
from ._search import GrowthSearch

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "SweepConfig", "load_sweep_config", "sweep"]

# name -> (allowed, predicate): the scene keys' entries of the one table `_checks.RANGES`.
NUMBERS: dict[str, tuple[str, Callable[[float], bool]]] = {k: RANGES[k] for k in ("Gv", "P", "V", "beta", "alpha", "Jm",
                                                                                 "Ro")}
SCENE_KEYS = (*NUMBERS, "convention")
CONVENTIONS = tuple(_SCENE_CONVENTIONS)  # the one registry of names (`egjax.CONVENTIONS`)
SOLVER_KEYS = {
    "method": "a method name",
    "rtol": "a number in (0, 1e-3]",
    "eta_max": "a number > 1 or \"inf\" (to within 1 % of the eta/gamma asymptote)",
    "n_scan": "an integer >= 4",
    "chunk": "an integer >= 1 (points per chunk)",
}
DEFAULT_SCENE = dict(Gv=0.5, P=0.0, V=0.0, beta=0.1, alpha=0.0, Jm=20.0, Ro=1.1, convention="consistent")
DEFAULT_SOLVER = dict(method="tabulated_riccati", rtol=1e-10, eta_max=math.inf, n_scan=48, chunk=8)
EXECUTOR_KEYS = {
    "workers": "an integer >= 1 (worker processes of an embedded dask cluster)",
    "scheduler": "a scheduler address such as \"tcp://host:8786\"",
    "retries": "an integer >= 0 (retries of a failed task)",
}


def _methods() -> dict[str, type]:
    from . import _methods

    return {name: getattr(_methods, cls) for name, cls in _methods.METHOD_NAMES.items()}


class ConfigError(ValueError):
    """A sweep configuration was refused (the message names the key)."""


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

    @property
    def dims(self) -> list[str]:
        return list(self.grid)

    @property
    def point_dims(self) -> list[str]:
        return [d for d in self.grid if d != "m"]

    def to_json(self) -> str:
        d = dict(scene=self.scene, grid=self.grid, output=dict(path=self.path), solver=self.solver)
        if self.material:
            d["material"] = self.material
        if self.dielectric:
            d["dielectric"] = self.dielectric
        return json.dumps(d, sort_keys=True, default=_json_default)

    def points(self) -> list[dict]:
        """Every point of the grid (C order over the swept names), each a dict of scene values
        (and the specs of `[material]` and `[dielectric]`)."""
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
        from . import __version__

        return hashlib.sha256((self.to_json() + __version__).encode()).hexdigest()[:16]


def _json_default(x):
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    raise TypeError(x)


def _number(where: str, key: str, x) -> float:
    allowed, ok = NUMBERS[key]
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
            from ._methods import METHOD_NAMES

            if not isinstance(v, str) or v not in METHOD_NAMES:
                raise ConfigError(f"solver.method must be one of {sorted(METHOD_NAMES)}; got {v!r}")
        elif k in ("n_scan", "chunk"):
            lo = 4 if k == "n_scan" else 1
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ConfigError(f"solver.{k} must be {SOLVER_KEYS[k]}; got {v!r}")
        else:
            if k == "eta_max" and isinstance(v, str) and v.strip().lower() in ("inf", "infinity"):
                v = math.inf
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"solver.{k} must be {SOLVER_KEYS[k]}; got {v!r}")
            bad = not (0 < v <= 1e-3) if k == "rtol" else not (v > 1 and not math.isnan(v))
            if bad:
                raise ConfigError(f"solver.{k} must be {SOLVER_KEYS[k]}; got {v!r}")
            v = float(v)
        out[k] = v
    return out


def load_sweep_config(source: str | os.PathLike | Mapping) -> SweepConfig:
    """Parse and validate a sweep configuration (a TOML file or an equivalent dict).

    Sections: `[scene]` fixed values (defaults `DEFAULT_SCENE`), `[grid]` swept values (lists;
    `m` is required: the modes searched for the extreme CGR), `[output] path` (`.nc`), optional
    `[solver]` (`method`, `rtol`, `eta_max`, `n_scan`, `chunk`). Everything is checked before any
    computation; a `ConfigError` names the offending key.
    """
    if isinstance(source, Mapping):
        raw = dict(source)
        base_dir = "."
    else:
        try:
            with open(source, "rb") as f:
                raw = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{source}: not valid TOML ({e})") from None
        base_dir = os.path.dirname(os.path.abspath(source))
    for k in raw:
        if k not in ("scene", "grid", "output", "solver", "executor", "material", "dielectric"):
            raise ConfigError(f"unknown section [{k}]; allowed: [scene], [grid], [output], [solver], [executor], "
                              "[material], [dielectric]")
    for k in ("scene", "grid", "output", "solver", "executor", "material", "dielectric"):
        if k in raw and not isinstance(raw[k], Mapping):
            raise ConfigError(f"[{k}] must be a table")
    scene = dict(DEFAULT_SCENE)
    for k, v in raw.get("scene", {}).items():
        if k not in SCENE_KEYS:
            raise ConfigError(f"unknown key scene.{k}; allowed: {list(SCENE_KEYS)}")
        scene[k] = _convention("scene", v) if k == "convention" else _number("scene", k, v)
    grid: dict[str, list] = {}
    for k, vs in raw.get("grid", {}).items():
        if k not in (*SCENE_KEYS, "m"):
            raise ConfigError(f"unknown key grid.{k}; allowed: {[*SCENE_KEYS, 'm']}")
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
    if "m" not in grid:
        raise ConfigError("grid.m is required: the list of modes (integers >= 2) searched for the extreme CGR")
    out = raw.get("output", {})
    for k in out:
        if k != "path":
            raise ConfigError(f"unknown key output.{k}; allowed: ['path']")
    path = out.get("path")
    if not isinstance(path, str) or not path.endswith((".nc", ".zarr")):
        raise ConfigError(f"output.path must be a name ending in .nc (netCDF) or .zarr (a store many workers "
                          f"write); got {path!r}")
    if not os.path.isabs(path):
        path = os.path.join(base_dir, path)
    material = _material_table(raw.get("material", {}))
    if material:
        takes_Jm = material.get("name") in ("gent", "gent-gent")
        if "Jm" in grid and not takes_Jm:
            what = material.get("name") or material.get("energy")
            raise ConfigError(f"grid.Jm does not apply to [material] {what!r}")
        if takes_Jm and math.isinf(scene.get("Jm", 20.0)) and "Jm" not in grid:
            raise ConfigError("scene.Jm must be finite for [material] gent / gent-gent")
    dielectric = _dielectric_table(raw.get("dielectric", {}), scene, grid)
    return SweepConfig(scene=scene, grid=grid, path=path, solver=_solver(raw.get("solver", {})),
                       executor=_executor(raw.get("executor", {})), material=material, dielectric=dielectric)


DIELECTRIC_PARAMS = {"paper": (), "k6": ("gamma6",), "saturating": ("d_sat",)}  # alpha, beta: [scene] / [grid]


def _dielectric_table(d: Mapping, scene: Mapping, grid: Mapping) -> dict:
    """`[dielectric]`: `name` (one of `egjax.DIELECTRICS`) and its fixed parameter (`gamma6` for
    k6, `d_sat` for saturating); alpha and beta come from [scene] or [grid] as for the paper's
    coupling. Other dielectrics need the consistent convention; saturating has no alpha."""
    if not d:
        return {}
    d = dict(d)
    name = _named_table("dielectric", d, DIELECTRIC_PARAMS)
    out: dict[str, Any] = dict(name=name)
    for k, v in d.items():
        allowed, ok = RANGES[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not ok(v):
            raise ConfigError(f"dielectric.{k} must be {allowed}; got {v!r}")
        out[k] = float(v)
    if name != "paper":
        convs = grid.get("convention", [scene.get("convention", "consistent")])
        if "paper" in convs:
            raise ConfigError(f"[dielectric] {name}: the paper convention is defined for the paper's coupling only")
    if name == "saturating" and ("alpha" in grid or scene.get("alpha", 0.0) != 0.0):
        raise ConfigError("[dielectric] saturating has no K4 term: scene.alpha must be 0 and alpha not swept")
    return out


def _dielectric_of(spec: tuple | None, alpha: float = 0.0, beta: float = 0.1):
    """The dielectric of a point's `[dielectric]` spec (None: the paper's coupling)."""
    from ._energies import Electric, ElectricK6, SaturatingDielectric

    d = dict(spec or (("name", "paper"),))
    return {"paper": lambda: Electric(alpha, beta), "k6": lambda: ElectricK6(alpha, beta, d.get("gamma6")),
            "saturating": lambda: SaturatingDielectric(beta, d.get("d_sat"))}[d["name"]]()


MATERIAL_PARAMS = {"neo-hookean": (), "gent": (), "mooney-rivlin": ("c2",), "gent-gent": ("c2",),
                   "ogden": ("mu", "alpha")}  # J_m of gent / gent-gent comes from [scene] or [grid]


def _named_table(section: str, d: dict, params: Mapping[str, tuple[str, ...]]) -> str:
    """Pop `name` from a `[material]`/`[dielectric]` table and check it and the keys it needs: the
    remaining keys of `d` are then exactly the named entry's parameters."""
    name = d.pop("name", None)
    if name not in params:
        raise ConfigError(f"{section}.name must be one of {sorted(params)}; got {name!r}")
    for k in params[name]:
        if k not in d:
            raise ConfigError(f"{section}.{k} is required for {name!r}")
    for k in d:
        if k not in params[name]:
            raise ConfigError(f"unknown key {section}.{k} for {name!r}; allowed: {list(params[name])}")
    return name


def _material_table(d: Mapping) -> dict:
    """`[material]`: `name` (one of `egjax.MATERIALS`) and its fixed parameters, or `energy =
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
        _import_energy(spec)  # refused now if it cannot be imported
        return dict(energy=spec, params={k: float(v) for k, v in params.items()})
    name = _named_table("material", d, MATERIAL_PARAMS)
    out: dict[str, Any] = dict(name=name)
    for k, v in d.items():
        if k == "c2":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not RANGES["c2"][1](v):
                raise ConfigError(f"material.c2 must be {RANGES['c2'][0]}; got {v!r}")
            out[k] = float(v)
        else:  # ogden mu, alpha: lists of numbers, one per term
            if not (isinstance(v, list) and v
                    and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise ConfigError(f"material.{k} must be a non-empty list of numbers; got {v!r}")
            out[k] = [float(x) for x in v]
    if name == "ogden":
        try:
            from ._energies import Ogden

            Ogden(out["mu"], out["alpha"])
        except ValueError as e:
            raise ConfigError(f"[material] ogden: {e}") from None
    return out


def _import_energy(spec: str):
    import importlib

    mod, _, fn = spec.partition(":")
    try:
        f = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as e:
        raise ConfigError(f"material.energy {spec!r} cannot be imported ({e})") from None
    if not callable(f):
        raise ConfigError(f"material.energy {spec!r} is not a function")
    return f


def material_spec(table: Mapping) -> tuple:
    """A hashable form of a `[material]` table (part of a point's structure)."""
    return tuple(sorted((k, tuple(v.items()) if isinstance(v, Mapping) else tuple(v) if isinstance(v, list) else v)
                        for k, v in table.items()))


def _material_of(spec: tuple | None, Jm: float):
    """The material of a point: from its `[material]` spec, or Gent(Jm) / neo-Hookean."""
    from ._energies import Gent, GentGent, MooneyRivlin, NeoHookean, Ogden, energy_from_function

    if spec is None:
        return NeoHookean() if math.isinf(Jm) else Gent(Jm)
    d = dict(spec)
    if "energy" in d:
        return energy_from_function(_import_energy(d["energy"]), **dict(d.get("params", ())))
    name = d["name"]
    return {"neo-hookean": lambda: NeoHookean(), "gent": lambda: Gent(Jm),
            "mooney-rivlin": lambda: MooneyRivlin(d["c2"]), "gent-gent": lambda: GentGent(Jm, d["c2"]),
            "ogden": lambda: Ogden(list(d["mu"]), list(d["alpha"]))}[name]()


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


# ------------------------------------------------------------------------------------ computation
VARYING = ("Gv", "P", "V", "beta", "alpha", "Jm", "Ro")
FIELDS = ("ratio", "eta", "gamma", "lambda_i", "lambda_o", "status", "eta_end")
EXTREME = ("extreme_ratio", "m_cr", "extreme_status", "gap")


def _structure(p: Mapping) -> tuple:
    """What the scene of point p needs at compile time: convention, material kind, coupling."""
    return (p["convention"], math.isinf(p["Jm"]), p["V"] != 0.0, p.get("material"), p.get("dielectric"))


def _template(key: tuple):
    conv, nh, electric, spec, dspec = key
    return make_scene(Ro=1.5, P=0.0, V=1.0 if electric else 0.0, Gv=0.5,
                      material=_material_of(spec, math.inf if nh else 20.0),
                      convention=conv, electric=_dielectric_of(dspec) if electric else False)


def _with(template, x):
    """The template scene with the numbers of one point (x ordered as VARYING)."""
    sc = eqx.tree_at(lambda s: (s.Gv, s.P, s.V, s.Ro), template, (x[0], x[1], x[2], x[6]))
    if template.electric is not None:
        sc = eqx.tree_at(lambda s: s.electric.beta, sc, x[3])
        if hasattr(sc.electric, "alpha"):
            sc = eqx.tree_at(lambda s: s.electric.alpha, sc, x[4])
    if hasattr(sc.material, "Jm"):
        sc = eqx.tree_at(lambda s: s.material.Jm, sc, x[5])
    return sc


def plan_chunks(points: Sequence[Mapping], chunk: int) -> list[tuple[int, tuple, list[int]]]:
    """(group, structure, point indices) per chunk; groups in order of first appearance."""
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(points):
        groups.setdefault(_structure(p), []).append(i)
    return [(g, key, idx[s:s + chunk]) for g, (key, idx) in enumerate(groups.items())
            for s in range(0, len(idx), chunk)]


def make_method(solver: Mapping) -> AbstractImpedanceMethod:
    return _methods()[solver["method"]](rtol=solver["rtol"])


def make_search(solver: Mapping) -> GrowthSearch:
    """The growth-path search of a solver table: the root is refined to min(rtol, 1e-9)/10."""
    return GrowthSearch(n_scan=solver["n_scan"], eta_max=solver["eta_max"], rtol=min(solver["rtol"], 1e-9) / 10.0)


def _scene_of(template, p: Mapping):
    x = np.array([p[v] if not (v == "Jm" and math.isinf(p[v])) else 1.0 for v in VARYING])
    return _with(template, jnp.asarray(x))


def solve_points(
    points: Sequence[Mapping],
    modes: Sequence[int],
    solver: Mapping | None = None,
    *,
    devices: Sequence | None = None,
    progress: bool = True,
    skip: Callable[[int], bool] | None = None,
    save: Callable[[int, list[int], dict], None] | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    desc: str = "egjax sweep",
):
    """Solve a list of points (dicts with every scene name) for `modes`, chunk by chunk.

    Every point of one structure runs the same compiled program (`_api.solve_points`): one point
    at a time on one CPU device; with several devices, `len(devices)` points at a time, vmapped
    and sharded over the devices. Without `save`, returns (per-mode dict of arrays (n, M),
    per-point dict of arrays (n,)); with it, each chunk's results go to `save(k, indices, out)`
    and chunks with `skip(k)` true are not computed (the resumable sweep), and the method used is
    returned.
    """
    solver = dict(DEFAULT_SOLVER, **(solver or {}))
    jobs = plan_chunks(points, solver["chunk"])
    modes_s = sorted(modes)
    devices = list(jax.devices() if devices is None else devices)
    method, search = make_method(solver), make_search(solver)
    from tqdm.auto import tqdm

    done = sum(bool(skip(k)) for k in range(len(jobs))) if skip else 0
    collected = {}
    bar = tqdm(total=len(jobs), initial=done, desc=desc, unit="chunk", disable=not progress, file=sys.stderr)
    say = (lambda msg: bar.write(f"egjax: {msg}", file=sys.stderr)) if progress else None
    for k, (_, key, idx) in enumerate(jobs):
        if skip is not None and skip(k):
            continue
        template = _template(key)
        scenes = [_scene_of(template, points[i]) for i in idx]
        res = api_solve_points(scenes, modes_s, method=method, search=search, progress=say,
                               batch=1 if len(devices) == 1 else len(devices),
                               devices=devices if len(devices) > 1 else None)
        out = {f: res[_API_NAME[f]] for f in FIELDS + EXTREME}
        if save is not None:
            save(k, idx, out)
        else:
            collected[k] = (idx, out)
        done += 1
        bar.update(1)
        if on_chunk is not None:
            on_chunk(done, len(jobs))
    bar.close()
    if save is not None:
        return method
    n, M = len(points), len(modes_s)
    per_mode = {f: np.full((n, M), np.nan) for f in FIELDS}
    per_point = {f: np.full((n,), np.nan) for f in EXTREME}
    for idx, out in collected.values():
        for f in FIELDS:
            per_mode[f][idx] = out[f]
        for f in EXTREME:
            per_point[f][idx] = out[f]
    return per_mode, per_point


_API_NAME = dict(ratio="ratio", eta="eta", gamma="gamma", lambda_i="lam_i", lambda_o="lam_o", status="result",
                 eta_end="eta_end",
                 extreme_ratio="extreme_ratio", m_cr="extreme_m", extreme_status="extreme_result", gap="extreme_gap")


def _atomic_save(path: str, **arrays) -> None:
    tmp = path + ".tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class _Manifest:
    """`manifest.json` in the parts folder: the config hash and the SHA-256 of every finished part.

    A part is reused only if its file is there and its checksum matches (a part truncated or
    damaged, e.g. by a full disk, is recomputed, never merged); the manifest itself is rewritten
    atomically after each part."""

    def __init__(self, path: str, digest: str, cfg: SweepConfig):
        self.path = path
        if os.path.exists(path):
            try:
                with open(path) as f:
                    data = json.load(f)
            except (OSError, json.JSONDecodeError):
                data = {}  # a damaged manifest: start the parts over (the checksums are gone with it)
            if data and data.get("config_hash") != digest:
                raise ConfigError(f"{os.path.dirname(path)} holds chunks of a different sweep; "
                                  "remove it or use --force")
            self.data = data or dict(config_hash=digest, config=json.loads(cfg.to_json()), parts={})
        else:
            self.data = dict(config_hash=digest, config=json.loads(cfg.to_json()), parts={})
        self.data.setdefault("parts", {})
        self._write()

    def _write(self):
        tmp = f"{self.path}.tmp{os.getpid()}"
        with open(tmp, "w") as f:
            json.dump(self.data, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def record(self, name: str, sha: str):
        self.data["parts"][name] = sha
        self._write()

    def verified(self, path: str, name: str) -> bool:
        sha = self.data["parts"].get(name)
        if sha is None or not os.path.exists(path):
            return False
        if _sha256(path) != sha:
            os.remove(path)  # damaged: recompute
            del self.data["parts"][name]
            self._write()
            return False
        return True


class _Lock:
    """`PATH.lock`: one `egjax sweep` per output at a time. The file holds host and pid; a lock
    left by a process that no longer runs on this host is stale and taken over."""

    def __init__(self, path: str):
        self.path = path

    def __enter__(self):
        import socket

        me = f"{socket.gethostname()} {os.getpid()}"
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    with open(self.path) as f:
                        host, pid = f.read().split()
                except (OSError, ValueError):
                    host, pid = "", "0"
                if host == socket.gethostname() and not _alive(int(pid)):
                    os.remove(self.path)  # stale: its process is gone
                    continue
                raise ConfigError(f"another egjax sweep (pid {pid} on {host or 'an unknown host'}) is writing "
                                  f"{self.path[:-5]}; wait for it, or remove {self.path} if it is no longer "
                                  "running") from None
            with os.fdopen(fd, "w") as f:
                f.write(me)
            return self
        raise ConfigError(f"could not take the lock {self.path}")

    def __exit__(self, *exc):
        try:
            os.remove(self.path)
        except FileNotFoundError:
            pass
        return False


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _preflight(final: str, n_points: int, n_modes: int) -> None:
    """Refuse before computing if the output cannot be written: an unwritable directory, or less
    free space than the store and its parts need (with a margin)."""
    folder = os.path.dirname(os.path.abspath(final)) or "."
    if not os.path.isdir(folder):
        raise ConfigError(f"output.path: the directory {folder} does not exist")
    probe = os.path.join(folder, f".egjax-write-test-{os.getpid()}")
    try:
        with open(probe, "wb") as f:
            f.write(b"0" * 4096)
        os.remove(probe)
    except OSError as e:
        raise ConfigError(f"output.path: cannot write in {folder} ({e.strerror})") from None
    need = 3 * (n_points * n_modes * len(FIELDS) + n_points * len(EXTREME)) * 8 + (1 << 20)
    free = shutil.disk_usage(folder).free
    if free < need:
        raise ConfigError(f"output.path: {free} bytes free in {folder}, the sweep needs about {need}")


def sweep(
    config: SweepConfig | str | os.PathLike | Mapping,
    *,
    progress: bool = True,
    force: bool = False,
    devices: Sequence | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    executor=None,
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int | None = None,
):
    """Run (or resume) a sweep and return its `xarray.Dataset` (also written to `config.path`).

    - `progress`: a tqdm bar per chunk (or task) on stderr.
    - `force`: discard a finished store or parts of a different configuration and start over.
    - `devices`: devices to shard each chunk over (default all of `jax.devices()`).
    - `on_chunk(done, total)`: called after each chunk is saved (tests use it to interrupt).
    - `executor`: run the points as independent tasks on this pool (a `distributed.Client`, a
      `concurrent.futures.ProcessPoolExecutor`, ...); `workers=N` starts an embedded dask cluster
      of N worker processes, `scheduler=ADDRESS` joins a running one (`[executor]` in the config
      says the same); `retries` per task (default 2). See `egjax._distributed`.
    - An output path ending in `.zarr` is a store written by region, by many workers (or in
      process); `egjax._distributed.export_netcdf` writes its netCDF file.

    Data variables: `ratio`, `eta`, `gamma`, `lambda_i`, `lambda_o`, `status` over all grid
    dimensions; `extreme_ratio`, `m_cr`, `extreme_status`, `gap` over the grid without `m`
    (Eq. 63 over the listed modes). Status codes are CF flags (`flag_values`, `flag_meanings`).
    """
    import xarray as xr

    from . import _distributed

    cfg = config if isinstance(config, SweepConfig) else load_sweep_config(config)
    workers = workers if workers is not None else cfg.executor.get("workers")
    scheduler = scheduler if scheduler is not None else cfg.executor.get("scheduler")
    retries = retries if retries is not None else cfg.executor.get("retries", _distributed.RETRIES)
    if workers is not None and scheduler is not None:
        raise ConfigError("workers and scheduler exclude each other: start a cluster here, or join one")
    distributed = executor is not None or workers is not None or scheduler is not None
    digest = cfg.digest()
    final = cfg.path
    if final.endswith(".zarr"):
        _preflight(final, 1, 1)
        with _Lock(final + ".lock"):
            return _distributed.sweep_zarr(cfg, executor=executor, workers=workers, scheduler=scheduler,
                                           retries=retries, force=force, progress=progress)
    parts = final + ".parts"
    if os.path.exists(final) and not force:
        with xr.open_dataset(final, engine="h5netcdf") as ds:
            if ds.attrs.get("config_hash") == digest:
                return ds.load()
        raise ConfigError(f"output.path {final} holds a different sweep; remove it or use --force")
    pdims = cfg.point_dims
    shape = [len(cfg.grid[d]) for d in pdims]
    points = cfg.points()
    modes = sorted(cfg.grid["m"])
    M = len(modes)
    _preflight(final, len(points), M)
    with _Lock(final + ".lock"):
        if force:
            shutil.rmtree(parts, ignore_errors=True)
        os.makedirs(parts, exist_ok=True)
        manifest = _Manifest(os.path.join(parts, "manifest.json"), digest, cfg)
        if distributed:  # independent tasks on a pool; this process alone writes the parts
            tasks = _distributed.plan_tasks(cfg)
            names = [f"task{k}.npz" for k in range(len(tasks))]
            todo = [k for k in range(len(tasks)) if not manifest.verified(os.path.join(parts, names[k]), names[k])]

            def keep(res):
                path = os.path.join(parts, names[res["task"]])
                _atomic_save(path, index=np.asarray(res["index"]), **res["arrays"])
                manifest.record(names[res["task"]], _sha256(path))

            with _distributed._pool(executor, workers, scheduler) as ex:
                failures = _distributed.run_tasks(cfg, todo, executor=ex, retries=retries, progress=progress,
                                                  on_result=keep)
            if failures:
                raise _distributed.SweepIncomplete(failures, parts)
            ds = _assemble(cfg, digest, final, parts, names, points, pdims, shape, modes, M, make_method(cfg.solver))
            ds.attrs["tasks_run"] = len(todo)
            return ds
        jobs = plan_chunks(points, cfg.solver["chunk"])
        names = [f"g{g}_c{k}.npz" for k, (g, _, _) in enumerate(jobs)]

        def store(k, idx, out):
            path = os.path.join(parts, names[k])
            _atomic_save(path, index=np.asarray(idx), **out)
            manifest.record(names[k], _sha256(path))

        def have(k):
            return manifest.verified(os.path.join(parts, names[k]), names[k])

        method = solve_points(points, modes, cfg.solver, devices=devices, progress=progress, skip=have, save=store,
                              on_chunk=on_chunk)
        return _assemble(cfg, digest, final, parts, names, points, pdims, shape, modes, M, method)


_LONG_NAMES = dict(
    ratio="critical growth ratio eta/gamma (Eq. 59, path of Section 5.1)",
    eta_end="eta where the search of a mode without a root ended: the end of the path (no_bifurcation), a fold "
            "or Gent locking (no_equilibrium, gent_locking), or the failed grid point; NaN where ok",
    extreme_ratio="extreme CGR over m (Eq. 63): max for Gv < 1, min for Gv > 1",
    m_cr="mode of the extreme CGR (-1 where extreme_status is not ok)",
    gap="distance of the extreme to the runner-up mode (derivative jumps where small)",
)


def variable_attrs(field: str) -> dict:
    """The attributes of a store variable: CF status flags, long names."""
    if field in ("status", "extreme_status"):
        return dict(flag_values=np.arange(len(STATUS_NAMES), dtype=np.int8),
                    flag_meanings=" ".join(STATUS_NAMES[i] for i in range(len(STATUS_NAMES))))
    return {"long_name": _LONG_NAMES[field]} if field in _LONG_NAMES else {}


def dataset_attrs(cfg: SweepConfig, digest: str, method: AbstractImpedanceMethod | None = None) -> dict:
    """The attributes of a store: the configuration and its hash, versions, the method."""
    from . import __version__

    method = make_method(cfg.solver) if method is None else method
    return dict(config=cfg.to_json(), config_hash=digest, egjax_version=__version__, method=repr(method),
                newton_rtol=min(cfg.solver["rtol"], 1e-9) / 10.0, jax_version=jax.__version__,
                fixed=json.dumps({k: v for k, v in cfg.scene.items()}, default=_json_default))


def _assemble(cfg, digest, final, parts, names, points, pdims, shape, modes, M, method):
    import xarray as xr

    # Assemble the store from the parts (all of them: a resumed run reads what an earlier one did).
    n = len(points)
    per_mode = {f: np.full((n, M), np.nan) for f in FIELDS}
    per_point = {f: np.full((n,), np.nan) for f in EXTREME}
    for name in names:
        with np.load(os.path.join(parts, name)) as z:
            idx = z["index"]
            for f in FIELDS:
                per_mode[f][idx] = z[f]
            for f in EXTREME:
                per_point[f][idx] = z[f]
    coords = {d: np.asarray(cfg.grid[d]) for d in pdims}
    coords["m"] = np.asarray(modes)
    data = {}
    for f in FIELDS:
        arr = per_mode[f].reshape(*shape, M)
        data[f] = xr.DataArray(arr.astype(np.int8) if f == "status" else arr, dims=[*pdims, "m"],
                               attrs=variable_attrs(f))
    for f in EXTREME:
        arr = per_point[f].reshape(shape)
        if f in ("m_cr", "extreme_status"):
            arr = arr.astype(np.int8 if f == "extreme_status" else np.int32)
        data[f] = xr.DataArray(arr, dims=pdims, attrs=variable_attrs(f))
    attrs = dataset_attrs(cfg, digest, method)
    ds = xr.Dataset(data, coords=coords, attrs=attrs).transpose(*cfg.dims)
    tmp = final + ".tmp"
    ds.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, final)
    shutil.rmtree(parts, ignore_errors=True)
    return ds
