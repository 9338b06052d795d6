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
from ._results import status_name
from ._settings import SolverSettings

__all__ = ["BASE_SOLVER", "TRACE_SOLVER", "check_output", "cgr_results", "describe_scene", "describe_solver",
           "envelope", "number", "scene_record", "solver_record"]

# how the solvers without settings find their answer (stated with every such result)
BASE_SOLVER = {"method": "continuation from the unloaded shell: load ramp, then the growth; tangent predictor, "
                         "Newton corrector to round-off (egjax.base_state)"}
TRACE_SOLVER = {"method": "pseudo-arclength continuation of the branch, folds by Newton on F = F_lambda = 0 "
                          "(egjax.limit_points)"}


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


def _g(x) -> str:
    return f"{float(x):g}"


def describe_scene(scene, *, without: tuple[str, ...] = (), **override) -> str:
    """One line: `Ro = 2, Pbar = 0, Vbar = 0.1, Gv = 0.2; Gent (Jm = 20); the paper's coupling
    (alpha = 0, beta = 0.5); consistent convention` (entries in `without` left out; `override`
    shows other values, e.g. `V="0.6, 0.8"`)."""
    nums = dict(Ro=scene.Ro, Pbar=scene.P, Vbar=scene.V, Gv=scene.Gv)
    nums.update({("Vbar" if k == "V" else "Pbar" if k == "P" else k): v for k, v in override.items()})
    shown = ", ".join(f"{k} = {v if isinstance(v, str) else _g(v)}" for k, v in nums.items()
                      if k not in without and {"Vbar": "V", "Pbar": "P"}.get(k, k) not in without)
    electric = "no field" if scene.electric is None else describe_energy(scene.electric)
    out = f"{shown}; {describe_energy(scene.material)}; {electric}"
    return out if "convention" in without else f"{out}; {scene.convention.name} convention"


def solver_record(settings: SolverSettings | None = None, *, method=None, search=None) -> dict[str, Any]:
    """The solver of a result: from `SolverSettings`, or from the method and search objects."""
    if settings is not None:
        return settings.to_dict()
    from ._methods import METHOD_NAMES

    names = {cls: key for key, cls in METHOD_NAMES.items()}
    return dict(method=names.get(type(method).__name__, type(method).__name__), rtol=float(method.rtol),
                root_rtol=float(search.rtol), eta_max=_json_number(search.eta_max), n_scan=int(search.n_scan))


def describe_solver(rec: dict[str, Any]) -> str:
    """One line from a `solver_record`."""
    if "rtol" not in rec:
        return rec["method"]
    end = "the eta/gamma asymptote" if rec["eta_max"] == "inf" else f"eta = {_g(rec['eta_max'])}"
    return (f"{rec['method']}, rtol {_g(rec['rtol'])} (root to {_g(rec['root_rtol'])}), growth path to {end}, "
            f"{rec['n_scan']} scan points")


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
        ok = status_name(e["result"][i]) == "ok"
        res.append({"V": float(V), "modes": ms, "extreme": {"ratio": number(e["ratio"][i]),
                                                             "m": int(e["m"][i]) if ok else None,
                                                             "status": status_name(e["result"][i])}})
    return res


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
