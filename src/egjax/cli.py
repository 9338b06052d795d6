"""Command line: `egjax base | limits | events | cgr | sensitivity | sweep | report | demo | warmup |
figures`. It parses flags, calls egjax's public functions and prints what they return; every
default comes from the library (the scene `egjax.DEFAULT_SCENE`, the energy registry
`egjax.MATERIALS` / `egjax.DIELECTRICS`, `egjax.SolverSettings`, `egjax.RANGES`).

Exit codes: 0 success; 2 bad input or a hostile environment (one line on stderr naming the flag,
config key or path; never a traceback); 1 when the computation did not answer: `base` or
`sensitivity` (one point) at a non-ok status, `sensitivity --map` with a point not ok, `cgr` when
an extreme is a method failure (`no_bifurcation`, `no_equilibrium` and `gent_locking` are answers),
`sweep` with tasks that failed after their retries.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time

from . import (
    CONVENTIONS,
    DEFAULT_SCENE,
    DIELECTRICS,
    MATERIALS,
    RANGES,
    SCENES,
    SECTION_52,
    ParameterError,
    SolverSettings,
    __version__,
    programs,
    records,
)

_SCENE = DEFAULT_SCENE.params  # the defaults shown in --help (`--scene NAME` starts from another scene)
_SOLVER = SolverSettings()


def _keys() -> dict:
    """The energies' scalar parameters by key, each once (a flag --key). The registry is read when
    the flags are made and parsed, not when this module is imported: a new entry in
    `egjax.MATERIALS` / `egjax.DIELECTRICS` is a new --material / --dielectric with its flags."""
    out: dict = {}
    for e in (*MATERIALS.values(), *DIELECTRICS.values()):
        for prm in e.params:
            if not prm.terms:
                out.setdefault(prm.key, prm)
    return out


def _terms_energies() -> dict:
    """The energies whose term lists make one flag (`--ogden MU1:ALPHA1,...`)."""
    return {e.name: e for e in MATERIALS.values() if e.terms}


def _allowed(flag: str) -> tuple:
    """--flag (without the dashes) -> (allowed, predicate): the one table `egjax.RANGES`, or an
    energy parameter's own range where RANGES has none."""
    key = flag.replace("-", "_")
    if key in RANGES:
        return RANGES[key]
    prm = _keys()[key]
    return prm.allowed, prm.ok


class InputError(Exception):
    """A flag was refused (the message names it)."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *a, **kw):
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*a, **kw)

    def error(self, message):  # one line, exit 2, no usage dump
        sys.stderr.write(f"egjax: error: {message}\n")
        sys.exit(2)


# ------------------------------------------------------------------------------------- parsing
def _num(flag: str, text, *, inf: bool = False) -> float:
    """A number of a flag, within its `RANGES` entry (`inf` where infinity is allowed)."""
    allowed, ok = _allowed(flag.lstrip("-"))
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{flag} must be {allowed}; got {text!r}") from None
    if math.isnan(x) or (math.isinf(x) and not inf) or not ok(x):
        raise InputError(f"{flag} must be {allowed}; got {text!r}")
    return x


def _nums(flag: str, text: str) -> list[float]:
    vals = [t for t in str(text).split(",") if t.strip()]
    return [_num(flag, t) for t in vals] or [_num(flag, "")]


def _modes(flag: str, text: str) -> list[int]:
    """`2-20`, `2,4,8` or a mix: integers >= 2, a range written low-high."""
    out: list[int] = []
    allowed, ok = RANGES["m"]
    for part in str(text).split(","):
        try:
            if "-" in part.strip()[1:]:
                a, b = (int(x) for x in part.split("-"))
                if b < a:
                    raise InputError(f"{flag}: the range {part.strip()} runs backwards; write {b}-{a}")
                out += list(range(a, b + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise InputError(f"{flag} must be {allowed}, like 2-20 or 2,4,8; got {text!r}") from None
    if not out or not all(ok(m) for m in out):
        raise InputError(f"{flag} must be {allowed}; got {text!r}")
    return sorted(set(out))


def _grid(flag: str, name: str, text: str) -> list[float]:
    """`START:STOP:N` (N points from START to STOP, START <= STOP) or a comma list."""
    import numpy as np

    if ":" not in text:
        try:
            return _nums(f"--{name}", text)
        except InputError as e:
            raise InputError(f"{flag} values: {e}") from None
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = _num(f"--{name}", parts[0]), _num(f"--{name}", parts[1]), int(parts[2])
        if n < 1:
            raise ValueError
    except (ValueError, InputError):
        raise InputError(f"{flag} must be START:STOP:N (N >= 1) or a comma list; got {text!r}") from None
    if b < a:
        raise InputError(f"{flag}: START {parts[0]} is above STOP {parts[1]}; write {parts[1]}:{parts[0]}:{n}")
    return [float(v) for v in np.linspace(a, b, n)]


def _given(args, dest: str) -> bool:
    return getattr(args, dest, None) is not None


def _value(args, flag: str, *, inf: bool = False) -> float:
    """The flag's number, or the default scene's (its growth for --gamma, --eta)."""
    dest = flag.lstrip("-").replace("-", "_")
    text = getattr(args, dest, None)
    if text is not None:
        return _num(flag, text, inf=inf)
    growth = dict(zip(("gamma", "eta"), args.ref.growth, strict=True))
    return growth[dest] if dest in growth else args.ref.params[dest]


def _grid_text(args, name: str) -> str:
    """The default axis `name` of a map around the scene (the default scene's where it has none)."""
    return {**DEFAULT_SCENE.grids, **args.ref.grids}[name]


def _points(args) -> int:
    return _points_default() if args.points is None else int(_num("--points", args.points))


def _points_default() -> int:
    """`base_profile`'s own default number of radii."""
    import inspect

    from . import base_profile

    return inspect.signature(base_profile).parameters["points"].default


def _terms(flag: str, entry, text: str) -> dict:
    """`--ogden MU1:ALPHA1,MU2:ALPHA2`: one value of each term parameter per term."""
    try:
        terms = [[float(x) for x in t.split(":")] for t in text.split(",")]
        if not terms or any(len(t) != len(entry.terms) or not all(math.isfinite(x) for x in t) for t in terms):
            raise ValueError
    except ValueError:
        shape = ":".join(p.field.upper() + "1" for p in entry.terms)
        raise InputError(f"{flag} must be {shape}[,...] (finite numbers, one group per term); got {text!r}") from None
    return {p.key: [t[i] for t in terms] for i, p in enumerate(entry.terms)}


def _flag_of(key: str) -> str:
    for name, entry in _terms_energies().items():
        if key in entry.keys:
            return f"--{name}"
    return "--" + key.replace("_", "-")


def _spell(key: str) -> str:
    """How the flags name a key in the registry's rules (`check_choice`): `--c2`, `--material`,
    `--ogden MU1:ALPHA1[,...]` for a term parameter."""
    if key in ("material", "dielectric", "convention"):
        return f"--{key}"
    for name, entry in _terms_energies().items():
        if key in entry.keys:
            return f"--{name} {':'.join(q.field.upper() + '1' for q in entry.terms)}[,...]"
    return _flag_of(key)


def _energies(args) -> tuple[str, str, dict]:
    """(material name, dielectric name, their parameters by key) from the flags, under the
    registry's rules (`check_choice`: a flag that the chosen energies do not take, a missing
    required one, a conflicting pair is refused)."""
    from . import ChoiceError, check_choice

    Jm = _value(args, "--Jm", inf=True) if "Jm" in args.ref.params or _given(args, "Jm") else None
    dname = args.dielectric or "paper"
    terms = _terms_energies()
    given = [k for k in _keys() if _given(args, k)] + [p.key for n, e in terms.items() if _given(args, n)
                                                        for p in e.terms]
    try:
        check_choice(args.material, dname, given, spell=_spell, conventions=[args.convention],
                     Jm=[Jm] if _given(args, "Jm") else [],
                     alpha=[_num("--alpha", args.alpha)] if _given(args, "alpha") else [])
    except ChoiceError as e:
        raise InputError(str(e)) from None
    name = args.material or ("neo-hookean" if _given(args, "Jm") and math.isinf(Jm) else "gent")  # --Jm inf
    values = {}
    for entry in (MATERIALS[name], DIELECTRICS[dname]):
        if entry.terms:
            values.update(_terms(_flag_of(entry.terms[0].key), entry, getattr(args, entry.name)))
        for p in entry.params:
            if p.terms:
                continue
            if _given(args, p.key):
                values[p.key] = _num(_flag_of(p.key), getattr(args, p.key), inf=p.key == "Jm")
            elif p.key in args.ref.params:
                values[p.key] = args.ref.params[p.key]
    return name, dname, values


def _scene(args, *, V: float = 0.0, Gv: float | None = None, electric=None):
    """The scene of the flags (`make_scene` by the registry's names) at voltage V; `electric=True`
    keeps the field where the command sets the voltage itself (a trace, a map, a batch)."""
    from . import make_scene

    material, dielectric, values = _energies(args)
    if electric is None and dielectric != "paper" and V == 0.0:
        electric = False  # no field: the scene carries no electric unknowns
    try:
        return make_scene(Ro=_value(args, "--Ro"), P=_value(args, "--P"), V=V,
                          Gv=_value(args, "--Gv") if Gv is None else Gv, convention=args.convention,
                          material=material, dielectric=dielectric, electric=electric, **values)
    except ParameterError as e:
        raise InputError(e.named(_flag_of(e.key))) from None


def _progress(args):
    """A progress callback printing on stderr (stdout stays clean for --json); None with -q."""
    return None if getattr(args, "quiet", False) else programs.say


def _start():
    """Before computing: a cache that cannot be written is refused (one line), then JAX in x64."""
    programs.check_cache()
    import jax

    jax.config.update("jax_enable_x64", True)


def _output(args, flag: str, path: str | None, *, suffix: str | None = ".png", plot: bool = True) -> str | None:
    """An output path, refused before computing (`records.check_output`): a PNG with its
    `.png.json` beside it."""
    if path is None:
        return None
    companions = (records.data_path(path),) if plot else ()
    try:
        return records.check_output(path, flag=flag, suffix=suffix, force=getattr(args, "force", False),
                                    companions=companions)
    except ValueError as e:
        raise InputError(str(e)) from None


def _emit(args, rec: dict) -> None:
    """Print a record: one JSON document with --json, else its text (`egjax.records.render`); with
    --csv also write its table (`egjax.records.to_csv`), whole."""
    csv_path = getattr(args, "csv_path", None)
    if csv_path is not None:
        try:
            with records.replacing(csv_path) as tmp, open(tmp, "w") as f:
                f.write(records.to_csv(rec))
        except OSError as e:
            raise InputError(f"--csv: cannot write {csv_path} ({e.strerror or e})") from None
        rec = dict(rec, csv=csv_path)
    if args.json:
        print(records.to_json(rec))
    else:
        print(records.render(rec) + (f"\n  wrote {csv_path} (the table as CSV)" if csv_path else ""))


# ---------------------------------------------------------------------------------------- base
def cmd_base(args) -> int:
    gamma, eta = _value(args, "--gamma"), _value(args, "--eta")
    points = _points(args)
    if args.lambda_i is not None:
        if _given(args, "V"):
            raise InputError("--lambda-i and --V exclude each other: with --lambda-i the voltage that holds the "
                             "stretch is solved for")
        lam_i = _num("--lambda-i", args.lambda_i)
        scene = _scene(args, electric=True)  # electric; the voltage is solved for
    else:
        lam_i = None
        scene = _scene(args, V=_value(args, "--V"))
    _start()
    from . import base_profile

    t0 = time.perf_counter()
    out = base_profile(scene, gamma, eta, lambda_i=lam_i, points=points, progress=_progress(args))
    rec = records.base_record(scene, out, gamma=gamma, eta=eta, lambda_i=lam_i, seconds=time.perf_counter() - t0)
    _emit(args, rec)
    return 0 if rec["status"] == records.STATUS.ok else 1


# -------------------------------------------------------------------------------------- limits
def _bound(flag: str, text, low: float, allowed: str):
    """The end of a traced range: None (the library's default), a number > low, or inf."""
    if text is None:
        return None
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{flag} must be {allowed} (or inf); got {text!r}") from None
    if math.isnan(x) or not x > low:
        raise InputError(f"{flag} must be {allowed} (or inf); got {text!r}")
    return x


def cmd_limits(args) -> int:
    along = args.along
    for flag, dest, where in (("--V", "V", ("V",)), ("--gamma", "gamma", ("growth",)), ("--eta", "eta", ("growth",)),
                              ("--Gv", "Gv", ("V", "P"))):
        if along in where and _given(args, dest):
            why = {"V": "the voltage is the traced parameter", "gamma": "the growth path sets gamma from --Gv",
                   "eta": "eta is the traced parameter", "Gv": "only --along growth follows a growth path"}[dest]
            raise InputError(f"{flag} does not apply with --along {along} ({why})")
    gamma, eta = _value(args, "--gamma"), _value(args, "--eta")
    start = {"V": 0.0, "P": 0.0, "growth": 1.0}[along]
    name = {"V": "Vbar", "P": "Pbar", "growth": "eta"}[along]
    mu_max = _bound("--max", args.max, start, f"the end of the traced {name} along {along}, a number > {start:g}")
    stretch_max = _bound("--stretch-max", args.stretch_max, 1.0, "the bound of the elastic inner hoop stretch "
                         "lambda_i/eta, a number > 1")
    # along V the trace sets the voltage itself; the scene's V only makes it electric
    png = _output(args, "--plot", args.plot)
    scene = _scene(args, electric=True) if along == "V" else _scene(args, V=_value(args, "--V"))
    _start()
    from . import limit_points

    t0 = time.perf_counter()
    pts = limit_points(scene, along, gamma, eta, mu_max=mu_max, stretch_max=stretch_max, progress=_progress(args))
    rec = records.limits_record(scene, along, gamma, eta, pts, seconds=time.perf_counter() - t0, png=png)
    if png is not None:
        from . import plot

        where = "" if along == "growth" else f" at gamma = {gamma:g}, eta = {eta:g}"
        fixed = records.describe_scene(scene, without=("Gv",) if along != "growth" else (), **rec["scene"])
        plot.limits_figure(rec, pts.branch, png, f"egjax {__version__}: limit points along {along}{where}; {fixed}")
    _emit(args, rec)
    return 0


# ------------------------------------------------------------------------------------ critical
def cmd_critical(args) -> int:
    along = args.along
    for flag, dest, where in (("--V", "V", ("V",)), ("--P", "P", ("P",)), ("--gamma", "gamma", ("growth",)),
                              ("--eta", "eta", ("growth",)), ("--Gv", "Gv", ("V", "P")),
                              ("--stretch-min", "stretch_min", ("growth",))):
        if along in where and _given(args, dest):
            why = {"V": "the voltage is the traced load", "P": "the pressure is the traced load",
                   "gamma": "the growth path sets gamma from --Gv", "eta": "eta is the traced parameter",
                   "Gv": "only --along growth follows a growth path",
                   "stretch_min": "the growth path does not compress the shell"}[dest]
            raise InputError(f"{flag} does not apply with --along {along} ({why})")
    gamma, eta = _value(args, "--gamma"), _value(args, "--eta")
    modes = _modes("--modes", args.modes or _range(args.ref.modes))
    png = _output(args, "--plot", args.plot)
    if along == "V":
        load_max = _bound("--max", args.max, 0.0, "the end of the traced Vbar along V, a number > 0")
    elif along == "P":
        load_max = _nonzero("--max", args.max)
    else:
        load_max = _bound("--max", args.max, 1.0, "the end of the growth path, eta > 1")
    stretch_max = _bound("--stretch-max", args.stretch_max, 1.0, "the bound of the elastic inner hoop stretch "
                         "lambda_i/eta, a number > 1")
    stretch_min = None
    if args.stretch_min is not None:
        stretch_min = _bound("--stretch-min", args.stretch_min, 0.0, "the lower bound of the elastic inner hoop "
                             "stretch lambda_i/eta, a number in (0, 1)")
        if not stretch_min < 1.0:
            raise InputError(f"--stretch-min must be the lower bound of the elastic inner hoop stretch lambda_i/eta, "
                             f"a number in (0, 1); got {args.stretch_min!r}")
    if along == "V":
        scene = _scene(args, electric=True)  # the path sets the voltage; the scene carries the field
    elif along == "P":
        scene = _scene(args, V=_value(args, "--V"))
    else:
        scene = _scene(args, V=_value(args, "--V"), Gv=_value(args, "--Gv"))
    _start()
    from . import METHOD_FAILURES, critical_loads

    t0 = time.perf_counter()
    path = critical_loads(scene, along, modes, gamma=gamma, eta=eta, load_max=load_max, stretch_max=stretch_max,
                          stretch_min=stretch_min, progress=_progress(args))
    rec = records.critical_record(scene, path, seconds=time.perf_counter() - t0, png=png)
    if png is not None:
        from . import plot

        where = "" if along == "growth" else f" at gamma = {path.gamma:g}, eta = {path.eta:g}"
        plot.critical_figure(rec, path.branch, png, f"egjax {__version__}: critical loads along {along}{where}; "
                             + records.describe_scene(scene, **rec["scene"]))
    _emit(args, rec)
    failed = sorted({r["status"] for r in path.results} & set(METHOD_FAILURES))
    if failed:
        sys.stderr.write(f"egjax: the computation failed for some modes: {', '.join(failed)}\n")
        return 1
    return 0


def _nonzero(flag: str, text):
    """The end of the range along P: None (the default), or a pressure other than 0 (< 0: external)."""
    if text is None:
        return None
    try:
        x = float(text)
    except (TypeError, ValueError):
        x = math.nan
    if math.isnan(x) or x == 0.0:
        raise InputError(f"{flag} must be the end of the traced Pbar along P, a number other than 0 (> 0 inflates, "
                         f"< 0 is external pressure; or inf, -inf); got {text!r}")
    return x


# -------------------------------------------------------------------------------------- events
def cmd_events(args) -> int:
    if args.Ro_grid is not None and args.Gv_grid is not None:
        raise InputError("--Ro-grid and --Gv-grid exclude each other: the map has one second axis")
    Vs = _grid("--V-grid", "V", args.V_grid or _grid_text(args, "V"))
    by_Gv = args.Gv_grid is not None
    xs = (_grid("--Gv-grid", "Gv", args.Gv_grid) if by_Gv else
          _grid("--Ro-grid", "Ro", args.Ro_grid or _grid_text(args, "Ro")))
    modes = _modes("--modes", args.modes or _range(args.ref.map_modes))
    png = _output(args, "--out", args.out)
    scene = _scene(args, electric=True)  # the map sets the voltage
    _start()
    from . import first_events

    t0 = time.perf_counter()
    ev = first_events(scene, modes, V=Vs, progress=_progress(args), **({"Gv": xs} if by_Gv else {"Ro": xs}))
    rec = records.events_record(scene, ev, modes, png=png, seconds=time.perf_counter() - t0)
    if png:
        from . import plot

        plot.events_figure(ev, png, f"egjax {__version__}: first event along the growth path; "
                           + records.describe_scene(scene, **rec["scene"]) + f"; modes {modes[0]}-{modes[-1]}", modes)
    _emit(args, rec)
    return 0


# ----------------------------------------------------------------------------------------- cgr
def cmd_cgr(args) -> int:
    png = _output(args, "--plot", args.plot)
    Gv = _value(args, "--Gv")
    Vs = _nums("--V", args.V) if args.V is not None else [args.ref["V"]]
    if len(set(Vs)) != len(Vs):
        raise InputError(f"--V has repeated values ({args.V}): list each voltage once")
    modes = _modes("--modes", args.modes or _range(args.ref.modes))
    settings = SolverSettings(rtol=_num("--rtol", args.rtol) if args.rtol is not None else _SOLVER.rtol,
                              eta_max=_num("--eta-max", args.eta_max, inf=True) if args.eta_max is not None else
                              _SOLVER.eta_max)
    scene = _scene(args, V=Vs[0], Gv=Gv, electric=True if len(Vs) > 1 else None)
    _start()
    from . import METHOD_FAILURES, critical_ratios

    t0, built0 = time.perf_counter(), programs.build_summary()["wall_s"]
    sol = critical_ratios(scene, modes, Vs, **settings.solver([scene]), progress=_progress(args))
    build = programs.build_summary()
    stats = dict(sol.stats)
    # compile_s: the wall-clock time of the builds (traced, compiled or loaded side by side), so
    # that run_s is the rest of the command's time
    stats.update({"compile_s": build["wall_s"] - built0, "trace_s": build["trace_s"], "compiled_from": build["source"],
                  "programs": build["programs"], "executables": build["executables"],
                  "xla_compiled": build["xla_compiled"], "xla_loaded": build["xla_loaded"],
                  "seconds": time.perf_counter() - t0, "device": _device()})
    stats["run_s"] = stats["seconds"] - stats["compile_s"]
    rec = records.cgr_record(scene, sol, settings, stats=stats, png=png)
    _why_no_equilibrium(rec, scene, _progress(args))
    if png is not None:
        from . import plot

        plot.cgr_figure(rec["results"], png, f"egjax {__version__}: " + records.describe_scene(scene, V=Vs)
                        + f"; {settings.method} rtol {settings.rtol:g}")
    _emit(args, rec)
    # Physics outcomes (no_bifurcation, no_equilibrium, gent_locking) are results; a method failure
    # (a pole, a failed refinement, ...) means the computation did not answer: exit 1.
    failed = sorted({r["extreme"]["status"] for r in rec["results"]} & set(METHOD_FAILURES))
    if failed:
        sys.stderr.write(f"egjax: the computation failed for some voltages: {', '.join(failed)}\n")
        return 1
    return 0


def _why_no_equilibrium(rec: dict, scene, progress) -> None:
    """A voltage at which no mode has a state past eta = 1 (every mode `no_equilibrium`, searched to
    eta = 1): the load ramp of the ungrown shell passed a fold before any growth. Say where: the
    pull-in voltage of the ungrown shell at the scene's pressure (`limit_points` along V), or the
    pressure maximum where the shell is not charged (a `note` on that voltage's results)."""
    import equinox as eqx

    from . import limit_points

    for r in rec["results"]:
        if not r["modes"] or any(mm["status"] != records.STATUS.no_equilibrium or mm["eta_end"] != 1.0
                                 for mm in r["modes"]):
            continue
        charged = r["V"] > 0 and scene.electric is not None
        along = "V" if charged else "P"
        sc = eqx.tree_at(lambda s: s.V, scene, 0.0) if charged else scene
        folds = [f for f in limit_points(sc, along, progress=progress) if f["status"] == records.STATUS.ok]
        if folds:
            f = folds[0]
            r["note"] = (f"no equilibrium before any growth: the ungrown shell pulls in at Vbar = {f['V']:.6g} "
                         f"(lambda_i = {f['lambda_i']:.6g}; egjax limits --along V)" if charged else
                         f"no equilibrium before any growth: the ungrown shell's pressure maximum is Pbar = "
                         f"{f['P']:.6g} (egjax limits --along P)")


def _device() -> str:
    import jax

    return str(jax.devices()[0])


# --------------------------------------------------------------------------------- sensitivity
def cmd_sensitivity(args) -> int:
    material, dielectric, _ = _energies(args)
    if args.map:
        if _given(args, "m"):
            raise InputError("--m and --map exclude each other: the map takes the extreme over --modes")
        return _sensitivity_map(args, material, dielectric)
    for flag, dest in (("--beta-grid", "beta_grid"), ("--Jm-grid", "Jm_grid"), ("--modes", "modes"), ("--out", "out")):
        if _given(args, dest):
            raise InputError(f"{flag} applies to --map only")
    m = _modes("--m", args.m if args.m is not None else str(args.ref.m_cr or DEFAULT_SCENE.m_cr))
    if len(m) != 1:
        raise InputError(f"--m must be one integer >= 2; got {args.m!r}")
    V = _value(args, "--V")
    # electric even at V = 0, so that the coupling's derivatives exist (none without a field)
    scene = _scene(args, V=V, electric=True)
    _start()
    from . import GrowthSearch, sensitivity

    t0 = time.perf_counter()
    # the API's defaults (`egjax.sensitivity`): the default method and search, which `SolverSettings()` name
    out = sensitivity(m[0], scene=scene, search=GrowthSearch(), progress=_progress(args))
    rec = records.sensitivity_record(scene, out, m[0], SolverSettings(), seconds=time.perf_counter() - t0)
    _emit(args, rec)
    return 0 if rec["status"] == records.STATUS.ok else 1


def _sensitivity_map(args, material: str, dielectric: str) -> int:
    if "Jm" not in MATERIALS[material].keys or dielectric != "paper":
        if args.material is None:  # --Jm inf
            raise InputError("--map varies J_m over --Jm-grid: it needs the Gent material (drop --Jm inf)")
        raise InputError("--map: the (beta, J_m) map is for the Gent material with the paper's coupling; drop "
                         "--material/--dielectric, or use egjax sensitivity without --map")
    betas = _grid("--beta-grid", "beta", args.beta_grid or _grid_text(args, "beta"))
    Jms = _grid("--Jm-grid", "Jm", args.Jm_grid or _grid_text(args, "Jm"))
    modes = _modes("--modes", args.modes or _range(args.ref.map_modes))
    png = _output(args, "--out", args.out)
    scene = _scene(args, V=_value(args, "--V"), electric=True)
    _start()
    from . import sensitivity_map

    t0 = time.perf_counter()
    smap = sensitivity_map(scene, modes, betas, Jms, progress=_progress(args))
    rec = records.sensitivity_map_record(scene, smap, modes, SolverSettings(), png=png,
                                         seconds=time.perf_counter() - t0)
    if png:
        from . import plot

        plot.sensitivity_map_figure(smap, png, f"egjax {__version__}: " + records.describe_scene(scene)
                                    + f" (beta, J_m varied); modes {modes[0]}-{modes[-1]}")
    _emit(args, rec)
    return 0 if all(p["status"] == records.STATUS.ok for p in rec["map"]) else 1


# --------------------------------------------------------------------------------------- sweep
def cmd_sweep(args) -> int:
    from . import ConfigError, load_sweep_config

    png = _output(args, "--plot", args.plot)
    workers = None
    if args.workers is not None:
        try:
            workers = int(args.workers)
        except ValueError:
            workers = 0
        if workers < 1 or str(workers) != args.workers.strip():
            raise InputError(f"--workers must be an integer >= 1 (worker processes); got {args.workers!r}")
    if workers is not None and args.scheduler is not None:
        raise InputError("--workers and --scheduler exclude each other: start a cluster here, or join one")
    export = _output(args, "--export", args.export, suffix=".nc", plot=False)
    try:
        cfg = load_sweep_config(args.config)
    except ConfigError as e:
        raise InputError(f"{e}" if str(e).startswith(str(args.config)) else f"{args.config}: {e}") from None
    if export is not None and not cfg.path.endswith(".zarr"):
        raise InputError("--export writes the netCDF file of a .zarr store; this sweep already writes netCDF")
    _start()
    import jax

    from . import SweepIncomplete, export_netcdf, sweep

    existed = os.path.exists(cfg.path) and not args.force and not cfg.path.endswith(".zarr")
    zarr = cfg.path.endswith(".zarr")
    keeps = f"{cfg.path} (its finished tasks)" if zarr else f"{cfg.path}.parts (its finished chunks)"
    _INTERRUPTED.append(f"{keeps} kept: the same command resumes from there")
    t0 = time.perf_counter()
    quiet = args.no_progress or args.quiet or args.json
    try:
        ds = sweep(cfg, progress=not quiet, force=args.force, workers=workers, scheduler=args.scheduler)
    except ConfigError as e:
        raise InputError(str(e)) from None
    except SweepIncomplete as e:
        sys.stderr.write(f"egjax: {' '.join(str(e).split())}\n")
        return 1
    if cfg.path.endswith(".zarr"):
        existed = ds.attrs.get("tasks_run") == 0
    if export is not None:
        export_netcdf(cfg.path, export)
    if png is not None:
        from . import plot

        plot.sweep_figure(ds, png)
    _emit(args, records.sweep_record(ds, cfg.path, args.config, already_complete=existed, devices=len(jax.devices()),
                                     workers=workers, scheduler=args.scheduler, export=export, png=png,
                                     seconds=time.perf_counter() - t0))
    return 0


# ---------------------------------------------------------------------------------------- demo
def cmd_demo(args) -> int:
    modes = _modes("--modes", args.modes or _range(SECTION_52.modes))
    eta_max = _num("--eta-max", args.eta_max, inf=True) if args.eta_max is not None else _SOLVER.eta_max
    _start()
    from . import report

    t0 = time.perf_counter()
    table = report.section_52(modes, eta_max=eta_max, progress=_progress(args))
    _emit(args, records.demo_record(table, modes, SolverSettings(eta_max=eta_max), seconds=time.perf_counter() - t0))
    return 0


# -------------------------------------------------------------------------------------- report
def cmd_report(args) -> int:
    out = _output(args, "--out", args.out, suffix=None, plot=False)
    _start()
    from . import report

    t0 = time.perf_counter()
    data = report.compute(progress=_progress(args))
    text = report.render(data)
    if out is not None:
        try:
            with records.replacing(out) as tmp, open(tmp, "w") as f:
                f.write(text)
        except OSError as e:
            raise InputError(f"--out: cannot write {out} ({e.strerror or e})") from None
    _emit(args, records.report_record(data, text, out, seconds=time.perf_counter() - t0))
    return 0


# -------------------------------------------------------------------------------------- warmup
def cmd_warmup(args) -> int:
    """Compile (or load) the solvers of the common kinds of scene into the cache."""
    modes = _modes("--modes", args.modes or _range(DEFAULT_SCENE.modes))
    if programs.cache_dir() is None:
        raise InputError("EGJAX_CACHE is empty: there is no cache to prepare")
    _start()
    t0 = time.perf_counter()
    kinds = programs.warmup(modes, progress=_progress(args))
    _emit(args, records.warmup_record(kinds, modes, cache=str(programs.cache_dir()), compiled=len(kinds),
                                      padded_modes=programs.mode_bucket(len(modes)), seconds=time.perf_counter() - t0))
    return 0


# ------------------------------------------------------------------------------------- figures
def cmd_figures(args) -> int:
    from . import plot

    convs = [c.strip() for c in args.conventions.split(",") if c.strip()]
    bad = [c for c in convs if c not in CONVENTIONS]
    if bad or not convs:
        raise InputError(f"--conventions must be a comma list of {', '.join(CONVENTIONS)}; got {args.conventions!r}")
    dpi = None if args.dpi is None else int(_num("--dpi", args.dpi))
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise InputError(f"--out: {args.out} is a file, not a folder")
    parent = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(parent):  # like every other output: only the file (here the folder) is made
        raise InputError(f"--out: the folder {parent} does not exist (egjax makes only the last folder of --out)")
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out: cannot make the folder {args.out} ({e.strerror or e})") from None
    for name in plot.figure_files(args.only, convs):
        _output(args, "--out", os.path.join(args.out, name))
    _start()
    plot.set_dpi(dpi)
    t0 = time.perf_counter()
    progress = not (args.no_progress or args.quiet or args.json)
    files = []
    if args.only in ("all", "base"):
        files += plot.base_state_figures(args.out, quick=args.quick)
    if args.only in ("all", "perturbation"):
        files += plot.perturbation_figures(args.out, quick=args.quick, conventions=convs, progress=progress,
                                           consistent_set=False)
    if args.only in ("all", "consistent"):
        files.append(plot.consistent_figure(os.path.join(args.out, "fig_consistent_set.png"), quick=args.quick,
                                            progress=progress))
    _emit(args, records.figures_record(files, args.only, seconds=time.perf_counter() - t0))
    return 0


# -------------------------------------------------------------------------------------- parser
def _range(modes) -> str:
    return f"{modes[0]}-{modes[1]}"


_MAP_MODES = _range(DEFAULT_SCENE.map_modes)
_GRIDS = DEFAULT_SCENE.grids
_GROWTH = dict(zip(("gamma", "eta"), DEFAULT_SCENE.growth, strict=True))


def _default(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _opt(p, flag: str, text: str, *, default=None, dest: str | None = None, metavar: str | None = None):
    """A flag whose default (from the library) is shown in its help; the value stays None when
    the flag is not given, so that a command can tell a given flag from a default."""
    shown = "" if default is None else f" (default: {_default(default)})"
    p.add_argument(flag, dest=dest or flag.lstrip("-").replace("-", "_"), default=None, metavar=metavar,
                   help=text + shown)


def _scene_flags(p, *, V: bool = True, Gv: bool = True, voltages: bool = False) -> None:
    """The scene's flags, their defaults those of `egjax.DEFAULT_SCENE` (or of `--scene NAME`)."""
    p.add_argument("--scene", default="default", choices=list(SCENES),
                   help="the scene the other flags change: " + "; ".join(f"{k}: {v.description}" for k, v in
                                                                         SCENES.items()) + " (default: default)")
    _opt(p, "--Ro", "outer/inner reference radius ratio R_o/R_i (> 1)", default=_SCENE["Ro"])
    _opt(p, "--P", "inner pressure Pbar = P/mu (Eq. 31)", default=_SCENE["P"])
    if V:
        _opt(p, "--V", "voltage(s) Vbar, comma separated (one batched solve)" if voltages else
             "voltage Vbar (>= 0, Eq. 31)", default=_SCENE["V"])
    if Gv:
        _opt(p, "--Gv", "growth-rate ratio of the growth path gamma = (eta - 1)/Gv + 1 (> 0)", default=_SCENE["Gv"])
    p.add_argument("--material", default=None, choices=list(MATERIALS),
                   help="strain energy (default: gent, or neo-hookean with --Jm inf); each takes the flags below "
                        "that name it")
    for key, prm in _keys().items():
        users = [e.name for e in (*MATERIALS.values(), *DIELECTRICS.values()) if key in e.keys]
        default = _SCENE.get(key, prm.default)
        _opt(p, prm.flag, f"{prm.text}: {_allowed(key)[0]}; for {', '.join(users)}",
             default=default if default is not None else "required by " + ", ".join(users))
    for name, entry in _terms_energies().items():
        shape = ":".join(q.field.upper() + "1" for q in entry.terms)
        _opt(p, f"--{name}", f"the {entry.label} terms, {'; '.join(q.text for q in entry.terms)} (--material {name})",
             metavar=f"{shape},...", default=f"required by {name}")
    p.add_argument("--dielectric", default=None, choices=list(DIELECTRICS),
                   help="electric energy: " + "; ".join(f"{e.name} = {e.formula}" for e in DIELECTRICS.values())
                   + " (default: paper; the others need --convention consistent)")
    p.add_argument("--convention", default=None, choices=list(CONVENTIONS),
                   help=f"the consistent model or the paper as published (docs/conventions.md) (default: "
                        f"{_SCENE['convention']})")


def _scene_command(p, func, **scene_flags) -> None:
    """The flags every scene subcommand shares (the scene's, --json, --csv, -q) and its function."""
    _scene_flags(p, **scene_flags)
    _common(p)
    _opt(p, "--csv", "also write the result's table as CSV (one row per mode, point or fold; the scene, solver "
         "and egjax version in '# ' lines above the header)", metavar="FILE.csv")
    if "--force" not in p._option_string_actions:
        p.add_argument("--force", action="store_true", help="overwrite an existing --csv")
    p.set_defaults(func=func)


def _picture(p, flag: str, what: str) -> None:
    """A PNG output flag and the --force that lets it overwrite a file."""
    _opt(p, flag, f"{what} into this PNG (its numbers in FILE.png.json)", metavar="FILE.png")
    p.add_argument("--force", action="store_true", help=f"overwrite an existing {flag}")


def _common(p, *, json_help: str = "machine-readable output (one JSON document on stdout)") -> None:
    p.add_argument("--json", action="store_true", help=json_help)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="egjax", description="Growth and electroelastic instabilities of soft spherical shells "
                "(JMPS 2024 model; see README).\n\nEvery subcommand starts from one scene, the default scene "
                f"(egjax.DEFAULT_SCENE):\n  {DEFAULT_SCENE.description};\n  its flags change single parameters, "
                "and every result states its full scene and the egjax version.")
    p.add_argument("--version", action="version", version=f"egjax {__version__}", help="print the egjax version")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser, metavar="SUBCOMMAND")

    b = sub.add_parser("base", help="spherically symmetric base state (Eq. 16-34)",
                       description="The base state on the branch from the unloaded shell, and its fields through "
                       "the thickness.")
    _opt(b, "--gamma", "radial growth factor gamma (> 0)", default=_GROWTH["gamma"])
    _opt(b, "--eta", "hoop growth factor eta (> 0)", default=_GROWTH["eta"])
    _opt(b, "--lambda-i", "prescribe the inner stretch; the output gives the Vbar that holds it at --P "
         "(excludes --V)")
    _opt(b, "--points", "radii through the thickness in the profile (an integer >= 2)", default=_points_default())
    _scene_command(b, cmd_base, Gv=False)

    lp = sub.add_parser("limits", help="limit points (folds) of the base state along V, P or the growth path",
                        description="Trace the branch from the unloaded state by pseudo-arclength continuation and "
                        "locate its folds: the first along V at fixed P is electric pull-in, along P the pressure "
                        "maximum, along the growth path the growth at which the path meets a fold.")
    lp.add_argument("--along", choices=["V", "P", "growth"], default="V", help="the traced parameter (default: V)")
    _opt(lp, "--gamma", "radial growth gamma (> 0; along V or P)", default=_GROWTH["gamma"])
    _opt(lp, "--eta", "hoop growth eta (> 0; along V or P)", default=_GROWTH["eta"])
    _opt(lp, "--max", "the end of the traced range: Vbar (> 0) along V, Pbar (> 0) along P, eta (> 1) along the "
         "growth path (default: none along V and P; along the growth path the growth search's end)",
         metavar="MU_MAX")
    _opt(lp, "--stretch-max", "the trace also ends where the elastic inner hoop stretch lambda_i/eta reaches this "
         "(> 1)", default=10.0, dest="stretch_max")
    _picture(lp, "--plot", "also draw the traced branch (the traced parameter against lambda_i) with its folds")
    _scene_command(lp, cmd_limits)

    cr = sub.add_parser("critical", help="the first critical load of every mode along V, P or the growth path, "
                        "through folds, and which event comes first",
                        description="At a fixed growth (--gamma, --eta) trace the branch from the unloaded shell along "
                        "the voltage or the pressure (inner, or external with a negative --max) through its folds, "
                        "and find where each mode first wrinkles (det Z = 0, Eq. 59); --along growth is the growth "
                        "path of `egjax cgr`. Also the ordered events along the path: wrinkling, folds, Gent "
                        "locking, the end of the range.")
    cr.add_argument("--along", choices=["growth", "V", "P"], required=True, help="the traced load")
    _opt(cr, "--gamma", "radial growth gamma (> 0; along V or P)", default=_GROWTH["gamma"])
    _opt(cr, "--eta", "hoop growth eta (> 0; along V or P)", default=_GROWTH["eta"])
    _opt(cr, "--modes", "modes, e.g. 2-20 or 2,4,8 (each >= 2)", default=_range(DEFAULT_SCENE.modes))
    _opt(cr, "--max", "the end of the traced range: Vbar (> 0) along V, Pbar along P (> 0 inflation, < 0 external "
         "pressure; a negative value as --max=-0.02 or --max -0.02, and --max=-inf), eta (> 1) along growth "
         "(default: none along V and P, the stretch bounds end the trace; along growth the growth search's end)",
         metavar="LOAD_MAX")
    _opt(cr, "--stretch-max", "the trace also ends where the elastic inner hoop stretch lambda_i/eta reaches this "
         "(> 1)", default=10.0, dest="stretch_max")
    _opt(cr, "--stretch-min", "... or falls to this (in (0, 1); the shell compressed by external pressure)",
         default=0.25, dest="stretch_min")
    _picture(cr, "--plot", "also draw the critical load per mode and the path with its folds and roots")
    _scene_command(cr, cmd_critical)

    ev = sub.add_parser("events", help="which comes first along the growth path: wrinkling, a fold (pull-in), "
                        "Gent locking, or nothing - a map over Vbar and Ro or Gv")
    _opt(ev, "--V-grid", "Vbar values: START:STOP:N or a comma list", default=_GRIDS["V"], dest="V_grid")
    _opt(ev, "--Ro-grid", "the second axis, Ro values (excludes --Gv-grid)", default=_GRIDS["Ro"], dest="Ro_grid")
    _opt(ev, "--Gv-grid", "the second axis, Gv values instead of Ro", dest="Gv_grid")
    _opt(ev, "--modes", "modes searched", default=_MAP_MODES)
    _picture(ev, "--out", "also draw the map")
    _scene_command(ev, cmd_events, V=False)

    c = sub.add_parser("cgr", help="critical growth ratio per mode and the extreme CGR (Eq. 59, 63)")
    _opt(c, "--modes", "modes, e.g. 2-20 or 2,4,8 (each >= 2)", default=_range(DEFAULT_SCENE.modes))
    _opt(c, "--rtol", "Riccati tolerance; the root is refined to min(rtol, 1e-9)/10 (egjax.refine_rtol)",
         default=_SOLVER.rtol)
    _opt(c, "--eta-max", "end of the growth path (eta); inf: where eta/gamma is 1 %% of min(Gv, |1 - Gv|) "
         "from its asymptote Gv",
         default=_SOLVER.eta_max, dest="eta_max")
    _picture(c, "--plot", "also draw the ratio per mode, m_cr starred")
    _scene_command(c, cmd_cgr, voltages=True)

    s = sub.add_parser("sensitivity", help="critical ratio of one mode and its derivatives (implicit differentiation)")
    _opt(s, "--m", "mode number (>= 2; the default scene's m_cr)", default=DEFAULT_SCENE.m_cr)
    s.add_argument("--map", action="store_true",
                   help="a sensitivity map instead: extreme CGR over --modes and d/d(beta), d/d(J_m) on a "
                        "(beta, J_m) grid")
    _opt(s, "--beta-grid", "map: START:STOP:N or a list", default=_GRIDS["beta"], dest="beta_grid")
    _opt(s, "--Jm-grid", "map: START:STOP:N or a list", default=_GRIDS["Jm"], dest="Jm_grid")
    _opt(s, "--modes", "map: modes searched for the extreme", default=_MAP_MODES)
    _picture(s, "--out", "map: also draw it")
    _scene_command(s, cmd_sensitivity)

    w = sub.add_parser("sweep", help="grid sweep from a TOML config to an xarray netCDF store (resumable)",
                       description="Run the grid of CONFIG.toml ([scene], [grid] with m, [output] path, optional "
                       "[solver], [material], [dielectric]; [scene] defaults to the default scene); chunks are saved "
                       "as they finish, so rerunning an interrupted sweep resumes.")
    w.add_argument("config", metavar="CONFIG.toml", help="sweep configuration (see docs/sweeps.md)")
    w.add_argument("--force", action="store_true", help="discard an existing store or parts and start over, and "
                   "overwrite an existing --plot or --export")
    w.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar (as -q)")
    _opt(w, "--workers", "run the points as tasks on an embedded dask cluster of this many worker processes")
    _opt(w, "--scheduler", "run the tasks on a running dask cluster (tcp://host:8786)", metavar="ADDRESS")
    _opt(w, "--export", "after a .zarr sweep, write its netCDF file", metavar="FILE.nc")
    _opt(w, "--plot", "also draw the stepped m_cr curve and the extreme CGR against V (or the first grid name)",
         metavar="FILE.png")
    _common(w, json_help="print a JSON summary")
    w.set_defaults(func=cmd_sweep)

    rp = sub.add_parser("report", help="the reproduction report: Section 5.2 in both conventions, the misprints, "
                        "where the consistent model bifurcates (Markdown)")
    _opt(rp, "--out", "write the Markdown here (docs/reproduction.md in the repository)", metavar="FILE.md")
    rp.add_argument("--force", action="store_true", help="overwrite an existing --out")
    _common(rp, json_help="print the computed numbers as JSON")
    rp.set_defaults(func=cmd_report)

    d = sub.add_parser("demo", help="reproduce the paper's Section 5.2 table in both conventions",
                       description=f"The scene of Section 5.2 (egjax.SECTION_52): {SECTION_52.description}.")
    _opt(d, "--modes", "modes searched", default=_range(SECTION_52.modes))
    _opt(d, "--eta-max", "end of the growth path (inf: where eta/gamma is 1 %% of min(Gv, |1 - Gv|) from "
         "its asymptote Gv)", default=_SOLVER.eta_max,
         dest="eta_max")
    _common(d)
    d.set_defaults(func=cmd_demo)

    u = sub.add_parser("warmup", help="compile the solvers of the common kinds of scene into the cache "
                       "(~/.cache/egjax or $EGJAX_CACHE), e.g. once per cluster node before sweeps")
    _opt(u, "--modes", "the mode range to prepare (any range of the same padded size reuses it)",
         default=_range(DEFAULT_SCENE.modes))
    _common(u)
    u.set_defaults(func=cmd_warmup)

    f = sub.add_parser("figures", help="regenerate the paper's figures (base state, perturbation, mode shapes) as PNG",
                       description="Base-state figures (Fig. P&V, Cauchy), Fig. Perturbation-1..4 and critical mode "
                       "shapes in each convention, and a consistent-model set where that model bifurcates.")
    f.add_argument("--out", default="figures", help="output folder (default: figures)")
    f.add_argument("--quick", action="store_true", help="coarse grids, modes 2-9 (see README for the time)")
    f.add_argument("--only", default="all", choices=["all", "base", "perturbation", "consistent"],
                   help="which set of figures (default: all)")
    f.add_argument("--conventions", default="paper,consistent",
                   help="perturbation figures for these conventions (default: paper,consistent)")
    _opt(f, "--dpi", "resolution of the PNG files (an integer from 20 to 600; default: 150)")
    f.add_argument("--force", action="store_true", help="overwrite existing figures in --out")
    f.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bars (as -q)")
    _common(f, json_help="print the written files as JSON")
    f.set_defaults(func=cmd_figures)
    return p


def _say_error(message: str) -> None:
    try:
        sys.stderr.write(f"egjax: error: {message}\n")
        sys.stderr.flush()
    except OSError:  # stderr itself is gone: nothing left to tell
        pass


# what an interrupted command keeps (the running command says, e.g. a sweep's finished chunks)
_INTERRUPTED: list[str] = []


def _on_interrupt(signum, frame) -> None:
    """Ctrl-C in the `egjax` command: one line and exit 130, at once. Raised as KeyboardInterrupt,
    it could land in a callback from XLA's threads (where Python prints it and goes on) or leave
    the interpreter tearing down under a compilation that runs on another thread (a segmentation
    fault). Ending the process here leaves nothing half-written: every file egjax writes is
    written whole, a temporary file renamed into place (a sweep's chunks and stores, cached
    programs, outputs)."""
    files = sys.modules.get("egjax._files")
    if files is not None:  # a file being written: its temporary name removed (the target is untouched)
        files.remove_in_flight()
    store = sys.modules.get("egjax._sweep.store")
    for lock in list(store.HELD) if store is not None else []:  # this process's sweep locks: released
        with contextlib.suppress(OSError):
            os.remove(lock)
    _say_error("interrupted" + (f"; {_INTERRUPTED[-1]}" if _INTERRUPTED else ""))
    os._exit(130)


def entry() -> None:
    """The `egjax` command (console script, `python -m egjax.cli`): `main` with Ctrl-C handled by
    `_on_interrupt`. (Called in process, `main` raises KeyboardInterrupt as Python code expects.)"""
    import signal

    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:  # a background job ignores Ctrl-C: keep that
        signal.signal(signal.SIGINT, _on_interrupt)
    sys.exit(main())


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        args.ref = SCENES[getattr(args, "scene", "default")]  # the scene the flags change
        if getattr(args, "convention", "") is None:
            args.convention = args.ref["convention"]
        args.csv_path = None if getattr(args, "csv", None) is None else \
            _output(args, "--csv", args.csv, suffix=".csv", plot=False)  # refused before computing
        rc = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return rc
    except InputError as e:
        _say_error(str(e))
        return 2
    except BrokenPipeError:
        # the reader of stdout went away (`egjax base | head -c 10`): as Unix tools do, stop quietly
        # with the status of a write to a closed pipe (128 + SIGPIPE), keeping Python's exit flush quiet
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except ValueError as e:  # the library's refusals (a ParameterError, a ConfigError, ...) name what they refuse
        _say_error(" ".join(str(e).split()))
        return 2
    except KeyboardInterrupt:
        _say_error("interrupted")
        return 130


if __name__ == "__main__":  # pragma: no cover
    entry()
