"""The points of a sweep: each point (a dict of flat scene values) to its `Scene` through the energy
registry, points grouped by the compiled solver their scenes need, and the chunk engine that
solves them.

All modes of one scene are solved together (they share the base state, `critical_modes`), so a
*point* is one scene and a point's result holds every mode. Points whose scenes have the same tree
structure and leaf shapes (convention, material and dielectric classes, electric or not) share one
compiled program, and are cut into chunks of `chunk` points (`_api.solve_points`): on a CPU one
point per call of the shared program, the points on a thread pool, one per core (a vmapped adaptive
solve would wait for its slowest lane); elsewhere the chunk's points vmapped in one call and, with
several devices, sharded along the point axis (`jax.sharding`).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence

import jax
import numpy as np

from .._api import solve_points as api_solve_points
from .._energies import DIELECTRICS, MATERIALS, energy_from_function
from .._scene import Scene, make_scene, scene_params
from .._settings import SolverSettings

__all__ = ["EXTREME", "FIELDS", "LOAD_FIELDS", "LOAD_POINT", "dtype_fill", "edge_flags", "fields", "import_energy",
           "material_spec", "plan_chunks", "point_scene", "solve_points", "structure"]

FIELDS = ("ratio", "eta", "gamma", "lambda_i", "lambda_o", "status", "eta_end")  # per point and mode
EXTREME = ("extreme_ratio", "m_cr", "extreme_status", "gap", "m_cr_at_edge")  # per point
# along a load path ([path] along = "V" or "P"): per point and mode, per point (the first event)
LOAD_FIELDS = ("critical_load", "lambda_i", "lambda_o", "status", "folds_before")
LOAD_POINT = ("first_load", "first_m", "first_event", "first_m_at_edge")
# the integer variables of a store: dtype and the fill of a point not (yet) computed; the rest float64, NaN
INTEGER = dict(status=np.int8, extreme_status=np.int8, first_event=np.int8, m_cr=np.int32, first_m=np.int32,
               m_cr_at_edge=np.int8, first_m_at_edge=np.int8)


def dtype_fill(field: str) -> tuple[type, float]:
    """The dtype of a store variable and what an unwritten point reads as (-1 for integers)."""
    return (INTEGER[field], -1) if field in INTEGER else (np.float64, np.nan)


def edge_flags(m, modes) -> np.ndarray:
    """1 where a mode m (-1: none) is an end of the modes searched (`_results.at_edge`), else 0."""
    from .._results import at_edge

    return np.array([int(at_edge(int(x), modes)) if x >= 0 else 0 for x in np.ravel(m)], np.int8).reshape(np.shape(m))


def fields(along: str = "growth") -> tuple[tuple, tuple]:
    """The store's variables per point and mode, and per point, for a sweep along `along`."""
    return (FIELDS, EXTREME) if along == "growth" else (LOAD_FIELDS, LOAD_POINT)
_API_NAME = dict(ratio="ratio", eta="eta", gamma="gamma", lambda_i="lam_i", lambda_o="lam_o", status="result",
                 eta_end="eta_end",
                 extreme_ratio="extreme_ratio", m_cr="extreme_m", extreme_status="extreme_result", gap="extreme_gap")


def material_spec(table: Mapping) -> tuple:
    """A hashable form of a `[material]` / `[dielectric]` table (part of a point)."""
    return tuple(sorted((k, tuple(v.items()) if isinstance(v, Mapping) else tuple(v) if isinstance(v, list) else v)
                        for k, v in table.items()))


def import_energy(spec: str):
    """The function of `energy = "package.module:function"`; an ImportError (or TypeError for
    something that is not a function) saying why not."""
    mod, _, fn = spec.partition(":")
    try:
        f = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as e:
        raise ImportError(f"material.energy {spec!r} cannot be imported ({e})") from None
    if not callable(f):
        raise TypeError(f"material.energy {spec!r} is not a function")
    return f


def point_scene(p: Mapping) -> Scene:
    """The scene of a point: its numbers and convention, the energies of its `[material]` and
    `[dielectric]` specs (`material_spec`) with their parameters, the Gent (or, at J_m = inf,
    neo-Hookean) material and the paper's coupling where there are none; no field at V = 0
    (`make_scene`, which ignores the default J_m and alpha = 0 where an energy has neither)."""
    values = {k: v for k, v in p.items() if k not in ("material", "dielectric", "convention")}
    material = dielectric = None
    mat = dict(p.get("material") or ())
    if "energy" in mat:
        material = energy_from_function(import_energy(mat["energy"]), **dict(mat.get("params", ())))
    elif mat:
        material = mat.pop("name")
        values.update(_by_key(material, mat, "material"))
    diel = dict(p.get("dielectric") or ())
    if diel:
        dielectric = diel.pop("name")
        values.update(_by_key(dielectric, diel, "dielectric"))
    return make_scene(**values, convention=p["convention"], material=material, dielectric=dielectric,
                      electric=None)  # a grid's V = 0 points carry no field (identical physics, 4x4)


def _entry(name: str, kind: str):
    return (DIELECTRICS if kind == "dielectric" else MATERIALS)[name]


def _by_key(name: str, table: Mapping, kind: str) -> dict:
    """A table's parameters (by field name) as flat registry keys."""
    fields = {p.field: p.key for p in _entry(name, kind).params}
    return {fields[k]: (list(v) if isinstance(v, tuple) else v) for k, v in table.items()}


def structure(scene: Scene) -> tuple:
    """What the compiled solver of a scene depends on: its tree structure (convention, material and
    dielectric classes, electric or not) and the shapes of its leaves (Ogden's number of terms)."""
    leaves, treedef = jax.tree.flatten(scene)
    return treedef, tuple(np.shape(x) for x in leaves)


def plan_chunks(scenes: Sequence[Scene], chunk: int) -> list[tuple[int, tuple, list[int]]]:
    """(group, structure, point indices) per chunk; groups in order of first appearance."""
    groups: dict[tuple, list[int]] = {}
    for i, sc in enumerate(scenes):
        groups.setdefault(structure(sc), []).append(i)
    return [(g, key, idx[s:s + chunk]) for g, (key, idx) in enumerate(groups.items())
            for s in range(0, len(idx), chunk)]


def sweep_method(cfg):
    """The impedance method every point of the sweep `cfg` is solved with, the one its store names
    (for `method = "auto"`: the table of its thickest shell), whichever process solves them."""
    return cfg.settings.impedance_method([point_scene(p) for p in cfg.points()])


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
    load_path: Mapping | None = None,
    method=None,
):
    """Solve a list of points (dicts with every scene name) for `modes`, chunk by chunk.

    `solver`: a `[solver]` table (`SolverSettings` fields and `chunk`; defaults for those not
    given). Every point of one structure runs the same compiled program (`_api.solve_points`):
    one point at a time on one CPU device; with several devices, `len(devices)` points at a time,
    vmapped and sharded over the devices. Without `save`, returns (per-mode dict of arrays (n, M),
    per-point dict of arrays (n,)); with it, each chunk's results go to `save(k, indices, out)` and
    chunks with `skip(k)` true are not computed (the resumable sweep), and the method used is
    returned. `load_path` (a `[path]` table along V or P): each point's `critical_loads` instead
    (`LOAD_FIELDS`, `LOAD_POINT`). `method`: the impedance method (default: the settings' method
    for these points); a worker passes the one its whole sweep is solved with, so that every point
    of a store is solved with the method the store names.
    """
    solver = dict(solver or {})
    chunk = solver.pop("chunk", 32)
    settings = SolverSettings(**solver)
    scenes = [point_scene(p) for p in points]
    jobs = plan_chunks(scenes, chunk)
    modes_s = sorted(modes)
    devices = list(jax.devices() if devices is None else devices)
    method = method or settings.impedance_method(scenes)  # a worker is given the sweep's: no choice made again
    search = settings.growth_search()
    from tqdm import tqdm  # (tqdm.auto warns in a kernel without ipywidgets; the bar goes to stderr anyway)

    done = sum(bool(skip(k)) for k in range(len(jobs))) if skip else 0
    collected = {}
    bar = tqdm(total=len(jobs), initial=done, desc=desc, unit="chunk", disable=not progress, file=sys.stderr)
    say = (lambda msg: bar.write(f"egjax: {msg}", file=sys.stderr)) if progress else None
    for k, (_, _, idx) in enumerate(jobs):
        if skip is not None and skip(k):
            continue
        if load_path:
            out = _load_points([scenes[i] for i in idx], modes_s, load_path, settings, say)
        else:
            res = api_solve_points([scenes[i] for i in idx], modes_s, method=method, search=search, progress=say,
                                   batch=None if len(devices) == 1 else len(devices),
                                   devices=devices if len(devices) > 1 else None)
            out = {f: res[_API_NAME[f]] for f in FIELDS + EXTREME if f in _API_NAME}
            out["m_cr_at_edge"] = edge_flags(out["m_cr"], modes_s)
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
    per, point = fields(load_path.get("along", "growth") if load_path else "growth")
    per_mode = {f: np.full((n, M), np.nan) for f in per}
    per_point = {f: np.full((n,), np.nan) for f in point}
    for idx, out in collected.values():
        for f in per:
            per_mode[f][idx] = out[f]
        for f in point:
            per_point[f][idx] = out[f]
    return per_mode, per_point


def _load_points(scenes: Sequence[Scene], modes: Sequence[int], load_path: Mapping, settings: SolverSettings,
                 say) -> dict:
    """`critical_loads` of each scene along the `[path]` (`LOAD_FIELDS`, `LOAD_POINT` arrays)."""
    from .._events import _KIND, EVENTS
    from .._load_path import LoadSearch, critical_loads
    from .._results import STATUS_NAMES

    along = load_path["along"]
    n, M = len(scenes), len(modes)
    out = {f: np.full((n, M), np.nan) for f in LOAD_FIELDS}
    out.update({f: np.full((n,), np.nan) for f in LOAD_POINT})
    from .._methods._choice import Auto

    method = Auto(rtol=settings.rtol) if settings.method == "auto" else settings.impedance_method(list(scenes))
    for i, sc in enumerate(scenes):
        if along == "V" and sc.electric is None:  # the traced voltage needs the field: the default coupling
            sc = make_scene(**dict(scene_params(sc), electric=True, dielectric="paper"))
        path = critical_loads(sc, along, modes, gamma=load_path.get("gamma", 1.0), eta=load_path.get("eta", 1.0),
                              load_max=load_path.get("load_max"), stretch_max=load_path.get("stretch_max"),
                              stretch_min=load_path.get("stretch_min"), method=method,
                              search=LoadSearch(n_scan=int(settings.n_scan)), progress=say)
        for j, r in enumerate(path.results):
            out["critical_load"][i, j] = np.nan if r["load"] is None else r["load"]
            out["lambda_i"][i, j] = np.nan if r["lam_i"] is None else r["lam_i"]
            out["lambda_o"][i, j] = np.nan if r["lam_o"] is None else r["lam_o"]
            out["status"][i, j] = STATUS_NAMES.index(r["status"])
            out["folds_before"][i, j] = np.nan if r["folds_before"] is None else r["folds_before"]
        first = path.first
        out["first_load"][i] = first.get("load", np.nan)
        out["first_m"][i] = first.get("m", -1)
        out["first_event"][i] = EVENTS.index(_KIND.get(first["kind"], "fold"))
    out["first_m_at_edge"] = edge_flags(out["first_m"], modes)
    return out
