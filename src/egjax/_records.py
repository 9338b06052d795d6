"""Results as records: JSON-safe dicts, and one-line descriptions for text output, that state the
full scene (geometry, loads, growth path, material and dielectric with their parameters,
convention), the solver settings and the egjax version, so that a saved result says what it is.

Every `egjax ... --json` output is an `envelope`: `{"egjax_version", "kind", "scene", "solver",
...the results}`. Also here: the check that refuses an output file before anything is computed
(`check_output`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np

from ._energies import describe as describe_energy, record as energy_record
from ._render import describe_record
from ._results import STATUS, at_edge, status_name
from ._settings import SolverSettings

__all__ = ["BASE_SOLVER", "TRACE_SOLVER", "base_record", "cgr_record", "cgr_results", "check_output",
           "critical_record",
           "demo_record", "describe_scene", "envelope", "events_record", "figures_record", "limits_record",
           "number", "report_record", "scene_record", "sensitivity_map_record", "sensitivity_record",
           "solver_record", "sweep_record", "to_json", "warmup_record"]

# how the solvers without settings find their answer (stated with every such result)
BASE_SOLVER = {"method": "continuation from the unloaded shell: load ramp, then the growth; tangent predictor, "
                         "Newton corrector to round-off (egjax.base_state)"}
TRACE_SOLVER = {"method": "pseudo-arclength continuation of the branch, folds by Newton on F = F_lambda = 0 "
                          "(egjax.limit_points)"}


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def to_json(rec: dict[str, Any]) -> str:
    """A record as strict JSON: an infinite number as "inf" / "-inf" (a J_m, an eta_max), NaN as
    null."""
    import json

    return json.dumps(_json_safe(rec), allow_nan=False)


def number(x) -> float | None:
    """A finite number as a float, anything else (NaN, inf) as None (JSON null)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _json_number(x):
    """A JSON-safe scalar: inf as "inf" (a J_m, an eta_max), NaN as None."""
    x = float(x)
    return "inf" if math.isinf(x) else (None if math.isnan(x) else x)


def scene_record(scene, **override) -> dict[str, Any]:
    """The full scene: `Ro`, `P`, `V`, `Gv`, `material` and `dielectric` (registry records with
    their parameters; `dielectric` None without field), `convention`. `override` replaces entries
    (e.g. `V=[0.6, 0.8]` for a batch of voltages)."""
    out = dict(Ro=float(scene.Ro), P=float(scene.P), V=float(scene.V), Gv=float(scene.Gv),
               material=energy_record(scene.material), dielectric=energy_record(scene.electric),
               convention=scene.convention.name)
    out.update(override)
    return out


def describe_scene(scene, *, without: tuple[str, ...] = (), **override) -> str:
    """One line (`_render.describe_record` of `scene_record`): `Ro = 2, Pbar = 0, Vbar = 0.1,
    Gv = 0.2; Gent (Jm = 20); the paper's coupling (alpha = 0, beta = 0.5); consistent convention`."""
    return describe_record(scene_record(scene, **override), without=without)


def solver_record(settings: SolverSettings | None = None, *, method=None, search=None) -> dict[str, Any]:
    """The solver of a result: from `SolverSettings`, or from the method and search objects."""
    if settings is not None:
        return settings.to_dict()
    from ._methods import METHOD_NAMES

    names = {cls: key for key, cls in METHOD_NAMES.items()}
    return dict(method=names.get(type(method).__name__, type(method).__name__), rtol=float(method.rtol),
                root_rtol=float(search.rtol), eta_max=_json_number(search.eta_max), n_scan=int(search.n_scan))


def envelope(kind: str, scene=None, *, solver: dict | None = None, scene_fields: dict | None = None,
             **results) -> dict[str, Any]:
    """The JSON document of a result: `egjax_version`, `kind`, `scene` (the full scene, or given
    fields), `solver` where there is one, then the results."""
    from . import __version__

    out: dict[str, Any] = {"egjax_version": __version__, "kind": kind}
    if scene is not None:
        out["scene"] = scene_record(scene, **(scene_fields or {}))
    elif scene_fields is not None:
        out["scene"] = scene_fields
    if solver is not None:
        out["solver"] = solver
    out.update(results)
    return out


def cgr_results(sol, Gv: float) -> list[dict[str, Any]]:
    """Per voltage of a `CGRSolution` (of a scene with growth-rate ratio `Gv`): every mode (status,
    eta, gamma, ratio, lambda_i, lambda_o, and where the search of a mode that did not bifurcate
    ended: eta_end and the ratio there) and the extreme (ratio, m, status)."""
    # NumPy copies first: indexing a JAX array element by element is one dispatched operation per
    # element (thousands for a map), a NumPy index is a memory read
    c, e = ({f.name: np.asarray(getattr(x, f.name)) for f in dataclasses.fields(x)
             if hasattr(getattr(x, f.name), "shape")} for x in (sol.critical, sol.extreme))
    res = []
    for i, V in enumerate(np.asarray(sol.voltages)):
        ms = []
        for j, m in enumerate(np.asarray(sol.modes)):
            end = number(c["eta_end"][i, j])
            ms.append({"m": int(m), "status": status_name(c["result"][i, j]), "eta": number(c["eta"][i, j]),
                       "gamma": number(c["gamma"][i, j]), "ratio": number(c["ratio"][i, j]),
                       "lambda_i": number(c["lam_i"][i, j]), "lambda_o": number(c["lam_o"][i, j]),
                       # where the search of a non-ok mode ended: the end of the path (no_bifurcation),
                       # the fold or locking point (no_equilibrium, gent_locking), or the failed point
                       "eta_end": end, "ratio_end": None if end is None else end / ((end - 1) / Gv + 1)})
        ok = status_name(e["result"][i]) == STATUS.ok
        m_cr = int(e["m"][i]) if ok else None
        res.append({"V": float(V), "modes": ms, "extreme": {"ratio": number(e["ratio"][i]), "m": m_cr,
                                                             "status": status_name(e["result"][i]),
                                                             "at_edge": at_edge(m_cr, sol.modes)}})
    return res


def base_record(scene, out: dict, *, gamma: float, eta: float, lambda_i: float | None = None,
                seconds: float | None = None) -> dict[str, Any]:
    """The record of `base_profile`'s result (`egjax base`)."""
    status = status_name(out["result"])
    prof = None if status != STATUS.ok else {k: [float(v) for v in out[k]] for k in ("R", "lambda", "tau_rr", "tau_tt",
                                                                                "D_R")}
    V = number(out["V"])
    shown_V = V if lambda_i is not None else float(scene.V)  # with a prescribed stretch, the solved voltage
    return envelope("base", scene, solver=BASE_SOLVER, scene_fields=dict(V=shown_V),
                    prescribed_lambda_i=lambda_i, lambda_i=number(out["lam_i"]), lambda_o=number(out["lam_o"]),
                    Pbar=float(scene.P), Vbar=V, gamma=gamma, eta=eta, status=status,
                    convention=scene.convention.name, material=describe_energy(scene.material), profile=prof,
                    seconds=seconds)


def limits_record(scene, along: str, gamma: float, eta: float, points, seconds: float | None = None,
                  png: str | None = None) -> dict:
    """The record of `limit_points` (`egjax limits`): the traced parameter is marked in the scene;
    `status` (`ok`, `no_fold`, `no_equilibrium`) and `end` (where the trace stopped and why, and
    its range) come from the `Limits` it returned."""
    growth = dict(gamma=gamma, eta=eta) if along != "growth" else {}
    traced = {"V": dict(V="traced"), "P": dict(P="traced"), "growth": {}}[along]
    return envelope("limits", scene, solver=TRACE_SOLVER, scene_fields=traced, along=along, **growth,
                    status=points.status, end=points.end, points=list(points), convention=scene.convention.name,
                    seconds=seconds, png=png)


def critical_record(scene, path, seconds: float | None = None, png: str | None = None) -> dict:
    """The record of `critical_loads` (`egjax critical`): per mode its first critical load
    (`modes`: m, status, load, lam_i, lam_o, the folds before it, the method), the ordered
    `events` along the path and the `first`, the folds and where the trace ended."""
    along = path.along
    growth = dict(gamma=path.gamma, eta=path.eta) if along != "growth" else {}
    traced = {"V": dict(V="traced"), "P": dict(P="traced"), "growth": {}}[along]
    load = {"V": "Vbar", "P": "Pbar", "growth": "eta"}[along]
    rows = [{k: (number(v) if isinstance(v, float) else v) for k, v in r.items()} for r in path.results]
    used = ", ".join(path.stats.get("methods", [])) or "the default method"
    solver = {"method": ("the growth search (egjax cgr) and the trace along growth for the folds" if along == "growth"
                         else TRACE_SOLVER["method"] + f"; the residual per mode by {used} on a scan of the branch, "
                         "roots refined in lambda_i (egjax.critical_loads)")}
    return envelope("critical", scene, solver=solver, scene_fields=traced, along=along, load=load, **growth,
                    modes=rows, events=path.events, first=path.first, folds=path.folds, end=path.end,
                    stats=path.stats, convention=scene.convention.name, png=png, seconds=seconds)


def events_record(scene, ev: dict, modes, *, png: str | None = None, seconds: float | None = None) -> dict:
    """The record of `first_events` (`egjax events`): one entry per (Vbar, Ro or Gv); `at_edge` where
    the first wrinkling mode is an end of the modes searched (`at_edge`: a mode beyond them may
    wrinkle first)."""
    from ._events import EVENTS

    x = ev["x_name"]

    def m_cr(i, j):
        return int(ev["m_cr"][i, j]) if ev["m_cr"][i, j] >= 0 else None

    pts = [{"V": float(V), x: float(xv), "event": EVENTS[int(ev["event"][i, j])], "eta": number(ev["eta"][i, j]),
            "m_cr": m_cr(i, j), "ratio": number(ev["ratio"][i, j]),
            "at_edge": EVENTS[int(ev["event"][i, j])] == "wrinkling" and at_edge(m_cr(i, j), modes)}
           for i, V in enumerate(ev["V"]) for j, xv in enumerate(ev["x"])]
    fields = {"V": [float(v) for v in ev["V"]], x: [float(v) for v in ev["x"]]}
    return envelope("events", scene, scene_fields=fields, modes=list(modes), points=pts, png=png, seconds=seconds,
                    convention=scene.convention.name)


def cgr_record(scene, sol, settings: SolverSettings, *, stats: dict, png: str | None = None) -> dict:
    """The record of `critical_ratios` (`egjax cgr`): per voltage, per mode."""
    Gv = float(scene.Gv)
    return envelope("cgr", scene, solver=settings.to_dict(), scene_fields=dict(V=[float(v) for v in sol.voltages]),
                    modes=[int(m) for m in sol.modes], results=cgr_results(sol, Gv), stats=stats,
                    convention=scene.convention.name, Gv=Gv, png=png)


def sensitivity_record(scene, out: dict, m: int, settings: SolverSettings, seconds: float | None = None) -> dict:
    """The record of `egjax.sensitivity` (`egjax sensitivity`): the ratio and its derivatives, with
    the solver settings it ran with."""
    return envelope("sensitivity", scene, solver=solver_record(settings),
                    ratio=number(out["ratio"]), status=status_name(out["result"]), m=m,
                    grad={k: number(v) for k, v in out["grad"].items()}, convention=scene.convention.name,
                    seconds=seconds)


def sensitivity_map_record(scene, smap, modes, settings: SolverSettings, *, png: str | None = None,
                           seconds: float | None = None) -> dict:
    """The record of `sensitivity_map` (`egjax sensitivity --map`): the (beta, J_m) grid replaces the
    scene's beta and J_m."""
    betas, Jms = [float(b) for b in np.asarray(smap.beta)], [float(j) for j in np.asarray(smap.Jm)]
    pts = [{"beta": b, "Jm": J, "ratio": number(smap.ratio[i, j]), "m_cr": int(smap.m[i, j]),
            "status": status_name(smap.result[i, j]), "near_tie": bool(smap.near_tie[i, j]),
            "dratio_dbeta": number(smap.dratio_dbeta[i, j]), "dratio_dJm": number(smap.dratio_dJm[i, j])}
           for i, b in enumerate(betas) for j, J in enumerate(Jms)]
    return envelope("sensitivity_map", scene, solver=solver_record(settings),
                    scene_fields=dict(beta=betas, Jm=Jms), modes=list(modes), map=pts, png=png, seconds=seconds,
                    convention=scene.convention.name)


def sweep_record(ds, path: str, config: str, *, already_complete: bool, devices: int, workers: int | None = None,
                 scheduler: str | None = None, export: str | None = None, png: str | None = None,
                 seconds: float | None = None) -> dict:
    """The summary of the sweep store at `path` (`egjax sweep`); the store's attributes hold its
    configuration (given as the record's scene). `ran_on` says what computed it: this process's
    `devices`, `workers` local processes, or the dask cluster at `scheduler`."""
    import json

    st = np.asarray(ds["extreme_status"].values).ravel()
    return envelope("sweep", scene_fields=json.loads(ds.attrs["config"]), path=path,
                    config=os.path.abspath(config), config_hash=ds.attrs.get("config_hash"),
                    dims={d: int(ds.sizes[d]) for d in ds["ratio"].dims},
                    points_ok=int((ds["status"].values == 0).sum()), points=int(ds["status"].size),
                    extreme_ok=int((st == 0).sum()), extreme_points=int(st.size), seconds=seconds, devices=devices,
                    extreme_at_edge=int((np.asarray(ds["m_cr_at_edge"].values) == 1).sum()) if "m_cr_at_edge" in ds
                    else None,
                    ran_on=(f"{workers} worker process(es)" if workers else f"the dask cluster at {scheduler}"
                            if scheduler else f"{devices} device(s)"), workers=workers, scheduler=scheduler,
                    already_complete=already_complete, tasks_run=ds.attrs.get("tasks_run"), export=export, png=png,
                    reused=dict(parts=int(ds.attrs["parts_reused"]), of=int(ds.attrs["parts"]), where=path + ".parts")
                    if ds.attrs.get("parts_reused") else None)


def demo_record(table: dict, modes, settings: SolverSettings, seconds: float | None = None) -> dict:
    """The record of `report.section_52` (`egjax demo`)."""
    from ._scenes import PAPER_TABLE, SECTION_52

    scene = scene_record(SECTION_52.scene())
    scene.update(V=[row[1] for row in PAPER_TABLE], Gv=[row[0] for row in PAPER_TABLE], convention="paper, consistent")
    return envelope("demo", scene_fields=scene, solver=settings.to_dict(), modes=list(modes), table=table["rows"],
                    max_relative_deviation=table["max_relative_deviation"], seconds=seconds)


def report_record(data: dict, markdown: str, out: str | None, seconds: float | None = None) -> dict:
    """The record of the reproduction report (`egjax report`)."""
    return envelope("report", report=data, markdown=markdown, out=out, seconds=seconds)


def warmup_record(kinds: list, modes, *, cache: str, compiled: int, padded_modes: int,
                  seconds: float | None = None) -> dict:
    """The record of `programs.warmup` (`egjax warmup`)."""
    return envelope("warmup", cache=cache, kinds=kinds, compiled=compiled, modes=list(modes),
                    padded_modes=padded_modes, seconds=seconds)


def figures_record(files: list, only: str, seconds: float | None = None) -> dict:
    """The record of `egjax figures`: the files written."""
    return envelope("figures", files=files, only=only, seconds=seconds)


def check_output(path: str, *, flag: str, suffix: str | None = None, force: bool = False,
                 companions: tuple[str, ...] = ()) -> str:
    """Refuse an output before computing: `suffix` (if given) must end the name, the folder must
    exist and take a new file, the path (and each of `companions`, the files written beside it)
    must not be a directory, and an existing file is overwritten only with `force`. Raises a
    ValueError naming `flag`; returns `path`."""
    if suffix is not None and not path.lower().endswith(suffix):
        raise ValueError(f"{flag} must name a {suffix} file; got {path!r}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"{flag}: the folder {folder} does not exist")
    for p in (path, *companions):
        if os.path.isdir(p):
            raise ValueError(f"{flag}: {p} is a folder, not a file")
        if os.path.exists(p) and not force:
            raise ValueError(f"{flag}: {p} exists; add --force to overwrite it")
    probe = os.path.join(folder, f".egjax-write-test-{os.getpid()}")
    try:
        with open(probe, "wb"):
            pass
        os.remove(probe)
    except OSError as e:
        raise ValueError(f"{flag}: cannot write in {folder} ({e.strerror or e})") from None
    return path
