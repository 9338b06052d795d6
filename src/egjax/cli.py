"""Command line: `egjax base | limits | events | cgr | sensitivity | sweep | report | demo | warmup |
figures` (thin shells over the Python API).

Exit codes: 0 success, 2 bad input (one-line message naming the parameter),
1 when the computation did not answer: `base` or `sensitivity` (one point) at a non-ok status,
`sensitivity --map` with a point not ok, `cgr` when an extreme is a method failure (`no_bifurcation`,
`no_equilibrium` and `gent_locking` are answers), `sweep` with tasks that failed after their retries.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from types import SimpleNamespace

import numpy as np


def _ranges():
    """--flag -> (allowed, predicate): the scene parameters from the one table `_checks.RANGES`
    (shared with `Scene` and sweep configs), plus the flags only the command line has."""
    from . import RANGES

    out = {k: RANGES[k] for k in ("Ro", "P", "V", "alpha", "beta", "Jm", "Gv", "c2", "gamma6")}
    out["d-sat"] = RANGES["d_sat"]
    out.update({
        "gamma": ("a number > 0", lambda x: x > 0),
        "eta": ("a number > 0", lambda x: x > 0),
        "lambda-i": ("a number > 0", lambda x: x > 0),
        "rtol": ("a number in (0, 1e-3]", lambda x: 0 < x <= 1e-3),
        "eta-max": ("a number > 1, or inf (to the asymptote of eta/gamma)", lambda x: x > 1),
        "dpi": ("an integer from 20 to 600", lambda x: 20 <= x <= 600 and float(x).is_integer()),
    })
    return out


_NUM = _ranges()


class InputError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        sys.stderr.write(f"egjax: error: {message}\n")
        sys.exit(2)


def _num(name: str, text: str) -> float:
    allowed, ok = _NUM[name]
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise InputError(f"--{name} must be {allowed}; got {text!r}") from None
    if math.isnan(x) or not ok(x) or (math.isinf(x) and name not in ("Jm", "eta-max")):
        raise InputError(f"--{name} must be {allowed}; got {text!r}")
    return x


def _nums(name: str, text: str) -> list[float]:
    return [_num(name, t) for t in str(text).split(",") if t.strip() != ""] or [_num(name, "")]


def _modes(text: str) -> list[int]:
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                a, b = part.split("-")
                out += list(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
    except ValueError:
        raise InputError(f"--modes must be integers >= 2 like 2-20 or 2,4,8; got {text!r}") from None
    if not out or min(out) < 2:
        raise InputError(f"--modes must be integers >= 2 (m = 1 is a rigid translation); got {text!r}")
    return sorted(set(out))


def _setup_jax():
    import jax

    jax.config.update("jax_enable_x64", True)


def _progress(args):
    """A progress callback printing on stderr (stdout stays clean for --json); None with --quiet."""
    if getattr(args, "quiet", False):
        return None
    from .programs import say

    return say


def _scene_flags(p, *, growth: bool):
    p.add_argument("--Ro", default="1.1", help="outer/inner reference radius ratio R_o/R_i (> 1); default 1.1")
    p.add_argument("--P", default="-0.001" if growth else "0", help="inner pressure Pbar = P/mu")
    p.add_argument("--alpha", default="0", help="electric coupling alpha (>= 0), Eq. 30")
    p.add_argument("--beta", default="0.1", help="electric coupling beta (>= 0), Eq. 30")
    p.add_argument("--Jm", default=None, help="Gent stiffening J_m (> 0; default 20); 'inf' selects neo-Hookean")
    p.add_argument("--material", default=None, choices=sorted(MATERIAL_FLAGS),
                   help="strain energy (default: gent, or neo-hookean with --Jm inf); mooney-rivlin and gent-gent "
                        "take --c2, ogden takes --ogden")
    p.add_argument("--c2", default=None, help="I2 share of the shear modulus, 0 <= c2 < 1 (mooney-rivlin, gent-gent)")
    p.add_argument("--ogden", default=None, metavar="MU1:ALPHA1,...",
                   help="Ogden terms mu_p:alpha_p with sum mu_p alpha_p = 2 (--material ogden)")
    p.add_argument("--dielectric", default=None, choices=sorted(DIELECTRIC_FLAGS),
                   help="electric energy (default paper: (alpha K4 + beta K5)/2); k6 adds gamma6 K6/2 (--gamma6), "
                        "saturating is (beta/2) K5 (1 + K5/(2 d_sat^2)) (--d-sat, alpha = 0); "
                        "consistent convention only")
    p.add_argument("--gamma6", default=None, help="K6 coupling gamma6 >= 0 (--dielectric k6)")
    p.add_argument("--d-sat", dest="d_sat", default=None,
                   help="saturation displacement d_sat > 0 (--dielectric saturating)")
    p.add_argument("--convention", default="consistent", choices=sorted(CONVENTION_NAMES),
                   help="consistent model (default) or the paper as published (docs/conventions.md)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


# --material names and the flags each takes (the names are those of `egjax.MATERIALS`)
MATERIAL_FLAGS = {"neo-hookean": (), "gent": ("Jm",), "mooney-rivlin": ("c2",), "gent-gent": ("Jm", "c2"),
                  "ogden": ("ogden",)}
# --dielectric names (those of `egjax.DIELECTRICS`) and the extra flag each takes
DIELECTRIC_FLAGS = {"paper": (), "k6": ("gamma6",), "saturating": ("d_sat",)}
CONVENTION_NAMES = ("consistent", "paper")  # `egjax.CONVENTIONS` (checked equal by tests/test_energies.py)


def _material(args):
    """The material of --material/--Jm/--c2/--ogden; refuses flags the material does not take."""
    from . import Gent, GentGent, MooneyRivlin, NeoHookean, Ogden

    name = getattr(args, "material", None)
    Jm = None if args.Jm is None else _num("Jm", args.Jm)
    c2 = None if getattr(args, "c2", None) is None else _num("c2", args.c2)
    og = getattr(args, "ogden", None)
    if name is None:
        name = "neo-hookean" if Jm is not None and math.isinf(Jm) else "gent"
        if Jm is not None and math.isinf(Jm):
            Jm = None
    takes = MATERIAL_FLAGS[name]
    for flag, given in (("Jm", Jm is not None), ("c2", c2 is not None), ("ogden", og is not None)):
        if given and flag not in takes:
            raise InputError(f"--{flag} does not apply to --material {name} (it takes "
                             f"{', '.join('--' + t for t in takes) or 'no parameters'})")
    if name == "gent-gent" and Jm is not None and math.isinf(Jm):
        raise InputError("--Jm must be finite for --material gent-gent")
    if name in ("mooney-rivlin", "gent-gent") and c2 is None:
        raise InputError(f"--material {name} needs --c2 (a number in [0, 1))")
    if name == "neo-hookean":
        return NeoHookean()
    if name == "gent":
        return Gent(20.0 if Jm is None else Jm)
    if name == "mooney-rivlin":
        return MooneyRivlin(c2)
    if name == "gent-gent":
        return GentGent(20.0 if Jm is None else Jm, c2)
    if og is None:
        raise InputError("--material ogden needs --ogden MU1:ALPHA1[,MU2:ALPHA2...] with sum mu alpha = 2")
    try:
        terms = [tuple(float(x) for x in t.split(":")) for t in og.split(",")]
        if any(len(t) != 2 or not all(math.isfinite(x) for x in t) for t in terms):
            raise ValueError
    except ValueError:
        raise InputError(f"--ogden must be MU1:ALPHA1[,MU2:ALPHA2...] (finite numbers); got {og!r}") from None
    try:
        return Ogden([t[0] for t in terms], [t[1] for t in terms])
    except ValueError as e:
        raise InputError(f"--ogden: {e}") from None


def _dielectric(args, V):
    """The dielectric of --dielectric/--gamma6/--d-sat (None: the paper's coupling from --alpha,
    --beta, or no field at V = 0); refuses flags the dielectric does not take."""
    from . import ElectricK6, SaturatingDielectric

    name = getattr(args, "dielectric", None) or "paper"
    given = {"gamma6": getattr(args, "gamma6", None), "d_sat": getattr(args, "d_sat", None)}
    for flag, v in given.items():
        if v is not None and flag not in DIELECTRIC_FLAGS[name]:
            takes = ", ".join("--" + t.replace("_", "-") for t in DIELECTRIC_FLAGS[name]) or "no parameters"
            raise InputError(f"--{flag.replace('_', '-')} does not apply to --dielectric {name} (it takes {takes})")
    if name == "paper":
        return None
    for flag in DIELECTRIC_FLAGS[name]:
        if given[flag] is None:
            raise InputError(f"--dielectric {name} needs --{flag.replace('_', '-')}")
    if args.convention == "paper":
        raise InputError(f"--dielectric {name}: the paper convention is defined for the paper's coupling only; "
                         "use --convention consistent")
    if float(V) == 0.0:
        return False  # no field: the scene carries no electric unknowns
    alpha, beta = _num("alpha", args.alpha), _num("beta", args.beta)
    try:
        if name == "k6":
            return ElectricK6(alpha, beta, _num("gamma6", given["gamma6"]))
        if alpha != 0.0:
            raise InputError("--alpha does not apply to --dielectric saturating (its energy has no K4 term)")
        return SaturatingDielectric(beta, _num("d-sat", given["d_sat"]))
    except ValueError as e:
        raise InputError(f"--dielectric {name}: {e}") from None


def _material_name(material) -> str:
    from . import Gent, GentGent, MooneyRivlin, NeoHookean, Ogden

    if isinstance(material, NeoHookean):
        return "neo-Hookean"
    if isinstance(material, Gent):
        return f"Gent(Jm={float(material.Jm)})"
    if isinstance(material, MooneyRivlin):
        return f"Mooney-Rivlin(c2={float(material.c2)})"
    if isinstance(material, GentGent):
        return f"Gent-Gent(Jm={float(material.Jm)}, c2={float(material.c2)})"
    if isinstance(material, Ogden):
        terms = zip(material.mu, material.alpha, strict=True)
        return "Ogden(" + ", ".join(f"{float(m)}:{float(a)}" for m, a in terms) + ")"
    return type(material).__name__


def _make(args, V, Gv=0.5):
    from . import make_scene

    return make_scene(
        Ro=_num("Ro", args.Ro), P=_num("P", args.P), V=V, Gv=Gv, material=_material(args),
        alpha=_num("alpha", args.alpha), beta=_num("beta", args.beta),
        convention=args.convention, electric=_dielectric(args, V),
    )


def _f(x):
    x = float(x)
    return None if not math.isfinite(x) else x


# ----------------------------------------------------------------------------------------- base
def _base_job(scene, gamma, eta, R):
    from . import base_state, profile

    st = base_state(scene, gamma, eta)
    prof = profile(scene, st, R=R)
    return dict(lam_i=st.lam_i, lam_o=st.lam_o, V=scene.V, result=st.result, **prof)


def _stretch_job(scene, lam_i, gamma, eta, R):
    from . import base_state_for_stretch, profile

    V, st = base_state_for_stretch(scene, lam_i, gamma, eta)
    sc = eqx_tree_at_V(scene, V)
    prof = profile(sc, st, R=R)
    return dict(lam_i=st.lam_i, lam_o=st.lam_o, V=V, result=st.result, **prof)


def eqx_tree_at_V(scene, V):
    import equinox as eqx
    import jax.numpy as jnp

    return eqx.tree_at(lambda s: s.V, scene, jnp.where(jnp.isfinite(V), V, 0.0))


def cmd_base(args) -> int:
    gamma, eta = _num("gamma", args.gamma), _num("eta", args.eta)
    V = _num("V", args.V)
    if args.points < 2:
        raise InputError(f"--points must be an integer >= 2; got {args.points}")
    _setup_jax()
    import jax.numpy as jnp

    from . import status_name
    from .programs import run

    R = jnp.linspace(1.0, _num("Ro", args.Ro), args.points)
    t0 = time.perf_counter()
    if args.lambda_i is not None:
        scene = _make(args, 1.0)  # V = 1 keeps the coupling; the voltage is solved for
        out = run("base_for_stretch", _stretch_job, scene, jnp.asarray(_num("lambda-i", args.lambda_i)),
                  jnp.asarray(gamma), jnp.asarray(eta), R, progress=_progress(args))
    else:
        scene = _make(args, V)
        out = run("base", _base_job, scene, jnp.asarray(gamma), jnp.asarray(eta), R, progress=_progress(args))
    status = status_name(out["result"])
    ok = status == "ok"
    res = {
        "lambda_i": _f(out["lam_i"]), "lambda_o": _f(out["lam_o"]), "Pbar": _num("P", args.P), "Vbar": _f(out["V"]),
        "gamma": gamma, "eta": eta, "status": status, "convention": args.convention,
        "material": _material_name(scene.material),
        "profile": None if not ok else {k: [float(v) for v in np.asarray(out[k])]
                                        for k in ("R", "lambda", "tau_rr", "tau_tt", "D_R")},
        "seconds": time.perf_counter() - t0,
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(f"base state  ({res['material']}, {args.convention} convention, gamma={gamma:g}, eta={eta:g}, "
              f"Ro={_num('Ro', args.Ro):g})")
        print(f"  status    {status}")
        for k in ("lambda_i", "lambda_o", "Pbar", "Vbar"):
            v = res[k]
            print(f"  {k:<9} {'nan' if v is None else f'{v:.10g}'}")
        if ok:
            print(f"  {'R':>8} {'lambda':>12} {'tau_rr':>13} {'tau_tt':>13} {'D_R':>12}")
            P_ = res["profile"]
            for i in range(len(P_["R"])):
                print(f"  {P_['R'][i]:8.4f} {P_['lambda'][i]:12.8f} {P_['tau_rr'][i]:13.6e} {P_['tau_tt'][i]:13.6e} "
                      f"{P_['D_R'][i]:12.6e}")
    return 0 if ok else 1


# --------------------------------------------------------------------------------------- limits
def cmd_limits(args) -> int:
    gamma, eta = _num("gamma", args.gamma), _num("eta", args.eta)
    along = args.along
    Gv = _num("Gv", args.Gv)
    _setup_jax()
    from . import limit_points

    V_given = _num("V", args.V)  # validated even where it is ignored: the swept quantity's own flag
    V = 1.0 if along == "V" else V_given
    scene = _make(args, V, Gv)
    t0 = time.perf_counter()
    pts = limit_points(scene, along, gamma, eta, progress=_progress(args))
    res = {"along": along, "points": pts, "convention": args.convention, "seconds": time.perf_counter() - t0}
    if args.json:
        print(json.dumps(res))
    else:
        what = {"V": "voltage (fixed P)", "P": "pressure (fixed V)",
                "growth": f"growth along Gv = {Gv:g} (fixed loads)"}
        print(f"limit points along the {what[along]}, {args.convention} convention, from the unloaded state:")
        if not pts:
            print("  none within the traced range")
        for i, p in enumerate(pts):
            print(f"  {i + 1}. {p['kind']:<5} Vbar = {p['V']:.10g}  Pbar = {p['P']:.10g}  "
                  f"lambda_i = {p['lambda_i']:.8f}  "
                  f"lambda_o = {p['lambda_o']:.8f}  gamma = {p['gamma']:.6g}  eta = {p['eta']:.6g}  [{p['status']}]")
    return 0


# --------------------------------------------------------------------------------------- events
def cmd_events(args) -> int:
    Vs = _grid("V", args.V_grid)
    if (args.Ro_grid is None) == (args.Gv_grid is None):
        raise InputError("give exactly one of --Ro-grid and --Gv-grid (the second axis of the map)")
    xs = _grid("Ro", args.Ro_grid) if args.Ro_grid is not None else _grid("Gv", args.Gv_grid)
    modes = _modes(args.modes)
    _setup_jax()
    import numpy as np

    from . import EVENTS, first_events

    scene = _make(args, 1.0, _num("Gv", args.Gv))
    t0 = time.perf_counter()
    kw = {"Ro": xs} if args.Ro_grid is not None else {"Gv": xs}
    ev = first_events(scene, np.asarray(modes), V=Vs, progress=_progress(args), **kw)
    pts = []
    for i, V in enumerate(ev["V"]):
        for j, x in enumerate(ev["x"]):
            pts.append({"V": float(V), ev["x_name"]: float(x), "event": EVENTS[int(ev["event"][i, j])],
                        "eta": _f(ev["eta"][i, j]), "m_cr": int(ev["m_cr"][i, j]) if ev["m_cr"][i, j] >= 0 else None,
                        "ratio": _f(ev["ratio"][i, j])})
    png = None
    if args.out:
        from . import plot

        png = plot.events_figure(ev, args.out, f"first event along the growth path, {args.convention} convention, "
                                 f"modes {modes[0]}-{modes[-1]}, Pbar={_num('P', args.P):g}, "
                                 f"beta={_num('beta', args.beta):g}")
    if args.json:
        print(json.dumps({"points": pts, "png": png, "seconds": time.perf_counter() - t0,
                          "convention": args.convention}))
    else:
        for p in pts:
            extra = f" m_cr = {p['m_cr']}, eta/gamma = {p['ratio']:.6f}" if p["event"] == "wrinkling" else ""
            xn = ev["x_name"]
            print(f"Vbar = {p['V']:<8g} {xn} = {p[xn]:<8g} {p['event']:<15} eta = {p['eta']}{extra}")
        if png:
            print(f"wrote {png}")
    return 0


# ------------------------------------------------------------------------------------------ cgr
def run_cgr(scene, modes, voltages, *, rtol, eta_max, progress=None):
    """The batched critical-ratio solve of `egjax cgr` / `egjax demo`; returns (solution, stats).

    The Riccati equation at `rtol`, the root refined to min(rtol, 1e-9)/10, through the public
    `critical_ratios` (one cached program per scene structure: `_programs.py`)."""
    import jax

    from . import GrowthSearch, critical_ratios
    from ._api import default_method
    from .programs import stats as program_stats

    t0 = time.perf_counter()
    search = GrowthSearch(eta_max=eta_max, rtol=min(rtol, 1e-9) / 10)
    sol = critical_ratios(scene, modes, list(voltages), method=default_method([scene], rtol=rtol), search=search,
                          progress=progress)
    info = {k: v for k, v in program_stats().items() if k.startswith("critical")}
    build = {"compile_s": sum(v.get("compile_s", 0.0) for v in info.values()),
             "trace_s": sum(v.get("trace_s", 0.0) for v in info.values()),
             "source": ",".join(sorted({v.get("source", "") for v in info.values()}))}
    stats = dict(sol.stats)
    stats.update({"compile_s": build.get("compile_s", 0.0) + build.get("trace_s", 0.0),
                  "trace_s": build.get("trace_s", 0.0), "program": build.get("source", ""),
                  "seconds": time.perf_counter() - t0, "device": str(jax.devices()[0])})
    stats["run_s"] = stats["seconds"] - stats["compile_s"]
    return sol, stats


def _cgr_json(sol, modes, sol_Gv):
    from . import status_name

    res = []
    # NumPy copies first: indexing a JAX array element by element is one dispatched operation per
    # element (thousands for a map), a NumPy index is a memory read
    c, e = (SimpleNamespace(**{f.name: np.asarray(getattr(x, f.name)) for f in dataclasses.fields(x)
                               if hasattr(getattr(x, f.name), "shape")}) for x in (sol.critical, sol.extreme))
    for i, V in enumerate(np.asarray(sol.voltages)):
        ms = []
        for j, m in enumerate(modes):
            end = _f(c.eta_end[i, j])
            ms.append({"m": int(m), "status": status_name(c.result[i, j]), "eta": _f(c.eta[i, j]),
                       "gamma": _f(c.gamma[i, j]), "ratio": _f(c.ratio[i, j]),
                       "lambda_i": _f(c.lam_i[i, j]), "lambda_o": _f(c.lam_o[i, j]),
                       # where the search of a non-ok mode ended: the end of the path (no_bifurcation),
                       # the fold or locking point (no_equilibrium, gent_locking), or the failed point
                       "eta_end": end, "ratio_end": None if end is None else end / ((end - 1) / sol_Gv + 1)})
        res.append({"V": float(V), "modes": ms, "extreme": {"ratio": _f(e.ratio[i]), "m": int(e.m[i]) if
                    int(e.result[i]) == 0 else None, "status": status_name(e.result[i])}})
    return res


def _plot_path(text: str | None) -> str | None:
    """--plot FILE.png: refused before computing unless its directory exists and is writable."""
    if text is None:
        return None
    if not text.lower().endswith(".png"):
        raise InputError(f"--plot must name a .png file; got {text!r}")
    d = os.path.dirname(os.path.abspath(text))
    if not os.path.isdir(d) or not os.access(d, os.W_OK):
        raise InputError(f"--plot: directory {d!r} does not exist or is not writable")
    return text


def cmd_cgr(args) -> int:
    plot_path = _plot_path(args.plot)
    Gv = _num("Gv", args.Gv)
    Vs = _nums("V", args.V)
    modes = _modes(args.modes)
    rtol = _num("rtol", args.rtol)
    eta_max = _num("eta-max", args.eta_max)
    _setup_jax()
    scene = _make(args, Vs[0] if len(Vs) == 1 else 0.5, Gv)
    if len(Vs) > 1 or any(v != 0 for v in Vs):
        if scene.electric is None:
            scene = _make(args, 1.0, Gv)
    sol, stats = run_cgr(scene, modes, Vs, rtol=rtol, eta_max=eta_max, progress=_progress(args))
    results = _cgr_json(sol, modes, Gv)
    if args.json:
        print(json.dumps({"results": results, "stats": stats, "convention": args.convention, "Gv": Gv}))
    else:
        for r in results:
            print(f"Vbar = {r['V']:g}   (Gv={Gv:g}, {args.convention} convention)")
            print(f"  {'m':>3} {'status':<16} {'eta/gamma':>12} {'eta':>12} {'lambda_i':>10} {'lambda_o':>10}")
            for mm in r["modes"]:
                f = lambda v, w=12, p=8: f"{'-':>{w}}" if v is None else f"{v:{w}.{p}f}"  # noqa: E731
                tail = ("" if mm["status"] == "ok" or mm["eta_end"] is None
                        else f"   (searched to eta = {mm['eta_end']:.6g})")
                if r["extreme"]["status"] == "ok" and mm["m"] == r["extreme"]["m"]:
                    tail += "   <- m_cr"
                print(f"  {mm['m']:>3} {mm['status']:<16} {f(mm['ratio'])} {f(mm['eta'])} {f(mm['lambda_i'], 10, 5)} "
                      f"{f(mm['lambda_o'], 10, 5)}{tail}")
            ex = r["extreme"]
            ext = f"{ex['ratio']:.10f} at m = {ex['m']}" if ex["status"] == "ok" else ex["status"]
            print(f"  extreme CGR: {ext}")
        print(f"{stats['seconds']:.2f} s ({stats['program']} program: compile {stats['compile_s']:.1f} s), "
              f"{stats['riccati_solves']} Riccati solves ({stats['mode_solves']} mode evaluations)")
    if plot_path is not None:
        from . import plot

        plot.cgr_figure(results, plot_path, f"Gv = {Gv:g}, {args.convention} convention, Ro = {float(scene.Ro):g}")
        sys.stderr.write(f"egjax: wrote {plot_path}\n")
    # Physics outcomes (no_bifurcation, no_equilibrium, gent_locking) are results; a method failure
    # (a pole, a failed refinement, ...) means the computation did not answer: exit 1.
    from . import METHOD_FAILURES

    failed = sorted({r["extreme"]["status"] for r in results} & set(METHOD_FAILURES))
    if failed:
        sys.stderr.write(f"egjax: computation failed for some voltages: {', '.join(failed)}\n")
        return 1
    return 0


# ---------------------------------------------------------------------------------- sensitivity
def _grid(name: str, text: str) -> list[float]:
    """`a:b:n` (n points from a to b) or a comma list."""
    if ":" in text:
        parts = text.split(":")
        try:
            a, b, n = _num(name, parts[0]), _num(name, parts[1]), int(parts[2])
        except (ValueError, IndexError, InputError):
            raise InputError(f"--{name}-grid must be START:STOP:N (N >= 1) or a comma list; got {text!r}") from None
        if len(parts) != 3 or n < 1:
            raise InputError(f"--{name}-grid must be START:STOP:N (N >= 1) or a comma list; got {text!r}")
        return [float(v) for v in np.linspace(a, b, n)]
    try:
        return _nums(name, text)
    except InputError as e:
        raise InputError(f"--{name}-grid values: {e}") from None


def cmd_sensitivity_map(args, Gv, V, kw) -> int:
    betas = _grid("beta", args.beta_grid)
    Jms = _grid("Jm", args.Jm_grid)
    if any(math.isinf(j) for j in Jms) or kw["Jm"] is None:
        raise InputError("--Jm-grid must hold finite J_m > 0 (the map differentiates a Gent material)")
    modes = _modes(args.modes)
    _setup_jax()
    import jax.numpy as jnp

    from . import make_scene, sensitivity_map, status_name

    scene = make_scene(electric=True, **kw)
    t0 = time.perf_counter()
    smap = sensitivity_map(scene, jnp.asarray(modes), betas, Jms, progress=_progress(args))
    seconds = time.perf_counter() - t0
    pts = []
    for i, b in enumerate(betas):
        for j, J in enumerate(Jms):
            pts.append({"beta": b, "Jm": J, "ratio": _f(smap.ratio[i, j]), "m_cr": int(smap.m[i, j]),
                        "status": status_name(smap.result[i, j]), "near_tie": bool(smap.near_tie[i, j]),
                        "dratio_dbeta": _f(smap.dratio_dbeta[i, j]), "dratio_dJm": _f(smap.dratio_dJm[i, j])})
    png = None
    if args.out:
        from . import plot

        png = plot.sensitivity_map_figure(
            smap, args.out, f"{args.convention} convention, Gv={Gv:g}, Vbar={V:g}, Pbar={kw['P']:g}, "
            f"alpha={kw['alpha']:g}, Ro={kw['Ro']:g}, modes {modes[0]}-{modes[-1]}")
    if args.json:
        print(json.dumps({"map": pts, "png": png, "seconds": seconds, "convention": args.convention}))
    else:
        print(f"{'beta':>8} {'Jm':>8} {'status':<14} {'m_cr':>4} {'CGR':>12} {'dCGR/dbeta':>12} {'dCGR/dJm':>12}")
        for p in pts:
            g = lambda v: f"{'-':>12}" if v is None else f"{v:12.6g}"  # noqa: E731
            tie = "  (near-tie)" if p["near_tie"] else ""
            print(f"{p['beta']:8.4g} {p['Jm']:8.4g} {p['status']:<14} {p['m_cr']:4d} {g(p['ratio'])} "
                  f"{g(p['dratio_dbeta'])} {g(p['dratio_dJm'])}{tie}")
        if png:
            print(f"wrote {png}")
    return 0 if all(p["status"] == "ok" for p in pts) else 1


def cmd_sensitivity(args) -> int:
    Gv = _num("Gv", args.Gv)
    V = _num("V", args.V)
    material, dielectric = _material(args), _dielectric(args, V)
    plain = type(material).__name__ in ("Gent", "NeoHookean") and dielectric is None
    if args.map and not plain:
        raise InputError("--map: the (beta, J_m) map is for the Gent/neo-Hookean model with the paper's coupling; "
                         "drop --material/--dielectric, or use egjax sensitivity without --map")
    Jm = 20.0 if args.Jm is None else _num("Jm", args.Jm)
    if args.material == "neo-hookean":
        Jm = math.inf
    kw = dict(Jm=None if math.isinf(Jm) else Jm, alpha=_num("alpha", args.alpha), beta=_num("beta", args.beta),
              V=V, P=_num("P", args.P), Ro=_num("Ro", args.Ro), Gv=Gv, convention=args.convention)
    if not plain:
        kw.update(material=material, electric=dielectric)
    if args.map:
        return cmd_sensitivity_map(args, Gv, V, kw)
    m = _modes(str(args.m))
    if len(m) != 1:
        raise InputError(f"--m must be one integer >= 2; got {args.m!r}")
    _setup_jax()
    from . import sensitivity, status_name

    t0 = time.perf_counter()
    out = sensitivity(m[0], progress=_progress(args), **kw)
    status = status_name(out["result"])
    grad = {k: _f(v) for k, v in out["grad"].items()}
    res = {"ratio": _f(out["ratio"]), "status": status, "m": m[0], "grad": grad, "convention": args.convention,
           "seconds": time.perf_counter() - t0}
    if args.json:
        print(json.dumps(res))
    else:
        print(f"mode {m[0]}, Gv={Gv:g}, {args.convention} convention: status {status}")
        print(f"  eta/gamma = {res['ratio']}")
        for k, v in grad.items():
            print(f"  d(ratio)/d{k:<5} = {v}")
    return 0 if status == "ok" else 1


# ---------------------------------------------------------------------------------------- sweep
def cmd_sweep(args) -> int:
    from . import ConfigError, load_sweep_config

    plot_path = _plot_path(args.plot)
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
    if args.export is not None:
        if not args.export.endswith(".nc"):
            raise InputError(f"--export must name a .nc file; got {args.export!r}")
        d = os.path.dirname(os.path.abspath(args.export))
        if not os.path.isdir(d) or not os.access(d, os.W_OK):
            raise InputError(f"--export: directory {d!r} does not exist or is not writable")
    try:
        cfg = load_sweep_config(args.config)
    except FileNotFoundError:
        raise InputError(f"CONFIG: no such file {args.config!r}") from None
    except ConfigError as e:
        raise InputError(f"{args.config}: {e}") from None
    _setup_jax()
    import jax

    from . import SweepIncomplete, export_netcdf, sweep

    existed = os.path.exists(cfg.path) and not args.force and not cfg.path.endswith(".zarr")
    t0 = time.perf_counter()
    try:
        ds = sweep(cfg, progress=not args.no_progress and not args.json, force=args.force, workers=workers,
                   scheduler=args.scheduler)
    except ConfigError as e:
        raise InputError(str(e)) from None
    except SweepIncomplete as e:
        sys.stderr.write(f"egjax: {e}\n")
        return 1
    if cfg.path.endswith(".zarr"):
        existed = ds.attrs.get("tasks_run") == 0
    if args.export is not None:
        if not cfg.path.endswith(".zarr"):
            raise InputError("--export writes the netCDF file of a .zarr store; this sweep already writes netCDF")
        export_netcdf(cfg.path, args.export)
    st = ds["extreme_status"].values.ravel()
    summary = {"path": cfg.path, "dims": {d: int(ds.sizes[d]) for d in ds["ratio"].dims},
               "points_ok": int((ds["status"].values == 0).sum()), "points": int(ds["status"].size),
               "extreme_ok": int((st == 0).sum()), "seconds": time.perf_counter() - t0,
               "devices": len(jax.devices()), "already_complete": existed,
               "tasks_run": ds.attrs.get("tasks_run"), "export": args.export}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{'already complete' if existed else 'wrote'} {cfg.path}: dims {summary['dims']}, "
              f"{summary['points_ok']}/{summary['points']} (point, mode) "
              f"pairs ok, extreme CGR ok at {summary['extreme_ok']}/{st.size} points, {summary['seconds']:.1f} s "
              f"on {summary['devices']} device(s)")
    if plot_path is not None:
        from . import plot

        plot.sweep_figure(ds, plot_path)
        sys.stderr.write(f"egjax: wrote {plot_path}\n")
    return 0


# ----------------------------------------------------------------------------------------- demo


def cmd_demo(args) -> int:
    t_start = time.perf_counter()
    _setup_jax()
    from concurrent.futures import ThreadPoolExecutor

    from . import GrowthSearch, make_scene, solve_points, status_name
    from .report import PAPER_TABLE  # Section 5.2 (Vbar = 0.9 for Gv = 0.9: the printed 1.0 is a misprint)

    modes = _modes(args.modes)
    say = (lambda *a, **k: None) if args.json else print
    progress = _progress(args)
    say("Section 5.2 of the paper: Ro = 1.1, Pbar = -0.001, J_m = 20, beta = 0.1, alpha = 0, "
        f"modes {modes[0]}-{modes[-1]}")
    say(f"{'Gv':>5} {'Vbar':>5} {'printed':>9} {'m':>3} | {'paper convention':>16} {'m':>3} | "
        "consistent model" + (f" (eta <= {args.eta_max:g})" if math.isfinite(args.eta_max) else ""))
    search = GrowthSearch(eta_max=args.eta_max, rtol=1e-11)

    def column(conv):  # the six rows of one convention: one batch, one program
        scenes = [make_scene(Ro=1.1, P=-0.001, V=V, Gv=Gv, Jm=20.0, beta=0.1, alpha=0.0, convention=conv)
                  for Gv, V, _, _ in PAPER_TABLE]
        return solve_points(scenes, modes, search=search, progress=progress)

    # The two conventions are two programs, built and run side by side on the two threads.
    with ThreadPoolExecutor(2) as pool:
        paper, consistent = pool.map(column, ("paper", "consistent"))
    table = []
    worst = 0.0
    for i, (Gv, V, cgr, mcr) in enumerate(PAPER_TABLE):
        (rp, mp, sp), (rc, mc, scs) = [(float(c["extreme_ratio"][i]), int(c["extreme_m"][i]),
                                        status_name(c["extreme_result"][i])) for c in (paper, consistent)]
        worst = max(worst, abs(rp - cgr) / cgr)
        cons = f"{rc:.10f} (m = {mc})" if scs == "ok" else scs
        say(f"{Gv:5.1f} {V:5.1f} {cgr:9.5f} {mcr:3d} | {rp:16.10f} {mp:3d} | {cons}")
        table.append({"Gv": Gv, "V": V, "printed": cgr, "printed_m": mcr,
                      "paper": {"ratio": _f(rp), "m": mp, "status": sp},
                      "consistent": {"ratio": _f(rc), "m": mc if scs == "ok" else None, "status": scs}})
    total = time.perf_counter() - t_start
    say(f"max relative deviation from the printed values: {worst:.2e} (printed to 5 digits); {total:.1f} s")
    if args.json:
        print(json.dumps({"table": table, "max_relative_deviation": worst, "seconds": total}))
    return 0


# --------------------------------------------------------------------------------------- report
def cmd_report(args) -> int:
    """The reproduction report (docs/reproduction.md): every number recomputed on this machine."""
    out = None
    if args.out is not None:
        d = os.path.dirname(os.path.abspath(args.out))
        if not os.path.isdir(d) or not os.access(d, os.W_OK):
            raise InputError(f"--out: directory {d!r} does not exist or is not writable")
        out = args.out
    _setup_jax()
    from . import report as _report_mod

    t0 = time.perf_counter()
    data = _report_mod.compute(progress=_progress(args))
    text = _report_mod.render(data)
    if out is not None:
        with open(out, "w") as f:
            f.write(text)
    if args.json:
        print(json.dumps({"report": data, "seconds": time.perf_counter() - t0}))
    elif out is None:
        print(text)
    else:
        print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


# --------------------------------------------------------------------------------------- warmup
def cmd_warmup(args) -> int:
    """Compile (or load) the programs of the common scene structures into the cache."""
    t0 = time.perf_counter()
    _setup_jax()
    from . import GrowthSearch, make_scene, solve_point
    from .programs import cache_dir, stats

    if cache_dir() is None:
        raise InputError("EGJAX_CACHE is empty: there is no cache to warm")
    progress = _progress(args)
    modes = _modes(args.modes)
    search = GrowthSearch(rtol=1e-11)
    kinds = []
    for conv in ("paper", "consistent"):
        for Jm in (20.0, None):
            for V in (0.1, 0.0):
                if conv == "paper" and V == 0.0:
                    continue  # without a field the two conventions are one model
                sc = make_scene(Ro=1.1, P=-0.001, V=V, Gv=0.5, Jm=Jm, beta=0.1, convention=conv)
                solve_point(sc, modes, search=search, progress=progress)
                kinds.append(f"{conv}/{'neo-Hookean' if Jm is None else 'Gent'}/{'electric' if V else 'mechanical'}")
    info = {k: v for k, v in stats().items() if k.startswith("critical")}
    out = {"cache": str(cache_dir()), "structures": kinds, "programs": len(info),
           "seconds": time.perf_counter() - t0}
    if args.json:
        print(json.dumps(out))
    else:
        from .programs import mode_bucket

        bucket = mode_bucket(len(modes))
        print(f"warmed {len(kinds)} scene structures ({', '.join(kinds)}) for any {bucket} modes or fewer "
              f"(here {modes[0]}-{modes[-1]}) in {out['seconds']:.1f} s; cache {out['cache']}")
    return 0


# -------------------------------------------------------------------------------------- figures
def cmd_figures(args) -> int:
    _setup_jax()
    from . import plot

    convs = [c.strip() for c in args.conventions.split(",") if c.strip()]
    bad = [c for c in convs if c not in ("paper", "consistent")]
    if bad or not convs:
        raise InputError(f"--conventions must be a comma list of paper, consistent; got {args.conventions!r}")
    what = {"all", "base", "perturbation", "consistent"}
    if args.only not in what:  # pragma: no cover - argparse choices guard this
        raise InputError(f"--only must be one of {sorted(what)}")
    if args.dpi is not None:
        plot.DPI = int(_num("dpi", args.dpi))
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    files = []
    if args.only in ("all", "base"):
        files += plot.base_state_figures(args.out, quick=args.quick)
    if args.only in ("all", "perturbation"):
        files += plot.perturbation_figures(args.out, quick=args.quick, conventions=convs,
                                           progress=not args.no_progress, consistent_set=False)
    if args.only in ("all", "consistent"):
        files.append(plot.consistent_figure(os.path.join(args.out, "fig_consistent_set.png"), quick=args.quick,
                                            progress=not args.no_progress))
    if args.json:
        print(json.dumps({"files": files, "seconds": time.perf_counter() - t0}))
    else:
        for f in files:
            print(f)
        print(f"{len(files)} figures in {time.perf_counter() - t0:.0f} s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="egjax", description="Growth and electroelastic instabilities of soft spherical shells "
                "(JMPS 2024 model; see README).")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)

    b = sub.add_parser("base", help="spherically symmetric base state (Eq. 16-34)")
    b.add_argument("--gamma", default="1.0", help="radial growth factor gamma (> 0)")
    b.add_argument("--eta", default="1.0", help="hoop growth factor eta (> 0)")
    b.add_argument("--V", default="0", help="voltage Vbar (>= 0), Eq. 31")
    b.add_argument("--lambda-i", dest="lambda_i", default=None,
                   help="prescribe the inner stretch; the output gives the Vbar that holds at --P")
    b.add_argument("--points", type=int, default=11, help="profile points through the thickness")
    _scene_flags(b, growth=False)
    b.set_defaults(func=cmd_base)

    lp = sub.add_parser("limits", help="limit points (folds) of the base state along V, P or the growth path",
                        description="Trace the branch from the unloaded state by pseudo-arclength continuation and "
                        "locate its folds: the first along V at fixed P is electric pull-in, along P the pressure "
                        "maximum, along the growth path the growth at which the path meets a fold.")
    lp.add_argument("--along", choices=["V", "P", "growth"], default="V", help="the control parameter")
    lp.add_argument("--gamma", default="1.0", help="radial growth gamma (> 0; along V or P)")
    lp.add_argument("--eta", default="1.0", help="hoop growth eta (> 0; along V or P)")
    lp.add_argument("--V", default="0", help="voltage Vbar (>= 0; ignored along V)")
    lp.add_argument("--Gv", default="0.5", help="growth-rate ratio of the growth path (along growth)")
    _scene_flags(lp, growth=False)
    lp.set_defaults(func=cmd_limits)

    ev = sub.add_parser("events", help="which comes first along the growth path: wrinkling, a fold (pull-in), "
                        "Gent locking, or nothing - a map over Vbar and Ro or Gv")
    ev.add_argument("--V-grid", dest="V_grid", default="0:0.4:5", help="Vbar values: START:STOP:N or a list")
    ev.add_argument("--Ro-grid", dest="Ro_grid", default=None, help="Ro values (the second axis), or use --Gv-grid")
    ev.add_argument("--Gv-grid", dest="Gv_grid", default=None, help="Gv values (the second axis)")
    ev.add_argument("--Gv", default="0.2", help="growth-rate ratio when the second axis is Ro")
    ev.add_argument("--modes", default="2-12", help="modes searched")
    ev.add_argument("--out", default=None, help="write a PNG of the map here")
    _scene_flags(ev, growth=False)
    ev.set_defaults(func=cmd_events)

    c = sub.add_parser("cgr", help="critical growth ratio per mode and the extreme CGR (Eq. 59, 63)")
    c.add_argument("--Gv", default="0.5", help="growth-rate ratio of the path gamma = (eta-1)/Gv + 1 (> 0)")
    c.add_argument("--V", default="0.8", help="voltage(s) Vbar, comma separated (computed in one batched call)")
    c.add_argument("--modes", default="2-20", help="modes, e.g. 2-20 or 2,4,8 (each >= 2)")
    c.add_argument("--rtol", default="1e-10", help="Riccati tolerance (the root is refined to min(rtol, 1e-9)/10)")
    c.add_argument("--eta-max", dest="eta_max", default="inf",
                   help="end of the growth path (eta); default: where eta/gamma is within 1 %% of Gv")
    c.add_argument("--plot", default=None, metavar="FILE.png", help="also draw the ratio per mode, m_cr starred")
    _scene_flags(c, growth=True)
    c.set_defaults(func=cmd_cgr)

    s = sub.add_parser("sensitivity", help="critical ratio of one mode and its derivatives (implicit differentiation)")
    s.add_argument("--m", default="4", help="mode number (>= 2)")
    s.add_argument("--Gv", default="0.5", help="growth-rate ratio (> 0)")
    s.add_argument("--V", default="0.8", help="voltage Vbar (>= 0)")
    s.add_argument("--map", action="store_true",
                   help="sensitivity map instead: extreme CGR over --modes and d/d(beta), d/d(J_m) on a "
                        "(beta, J_m) grid")
    s.add_argument("--beta-grid", dest="beta_grid", default="0.05:0.3:6", help="map: START:STOP:N or a list")
    s.add_argument("--Jm-grid", dest="Jm_grid", default="5:50:6", help="map: START:STOP:N or a list")
    s.add_argument("--modes", default="2-12", help="map: modes searched for the extreme")
    s.add_argument("--out", default=None, help="map: write a PNG here")
    _scene_flags(s, growth=True)
    s.set_defaults(func=cmd_sensitivity)

    w = sub.add_parser("sweep", help="grid sweep from a TOML config to an xarray netCDF store (resumable)",
                       description="Run the grid of CONFIG.toml ([scene], [grid] with m, [output] path, optional "
                       "[solver]); chunks are saved as they finish, so rerunning an interrupted sweep resumes.")
    w.add_argument("config", metavar="CONFIG.toml", help="sweep configuration (see README, 'Sweeps')")
    w.add_argument("--force", action="store_true", help="discard an existing store or parts and start over")
    w.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar")
    w.add_argument("--json", action="store_true", help="print a JSON summary")
    w.add_argument("--workers", default=None, help="run the points as tasks on an embedded dask cluster of this "
                   "many worker processes")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the tasks on a running dask "
                   "cluster (tcp://host:8786)")
    w.add_argument("--export", default=None, metavar="FILE.nc", help="after a .zarr sweep, write its netCDF file")
    w.add_argument("--plot", default=None, metavar="FILE.png",
                   help="also draw the stepped m_cr curve and the extreme CGR against V (or the first grid name)")
    w.set_defaults(func=cmd_sweep)

    rp = sub.add_parser("report", help="the reproduction report: Section 5.2 in both conventions, the misprints, "
                        "where the consistent model bifurcates (Markdown)")
    rp.add_argument("--out", default=None, help="write the Markdown here (docs/reproduction.md in the repository)")
    rp.add_argument("--json", action="store_true", help="print the computed numbers as JSON")
    rp.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    rp.set_defaults(func=cmd_report)

    d = sub.add_parser("demo", help="reproduce the paper's Section 5.2 table in both conventions")
    d.add_argument("--modes", default="2-12", help="modes searched")
    d.add_argument("--eta-max", dest="eta_max", type=float, default=float("inf"),
                   help="end of the growth path (default: where eta/gamma is within 1 %% of Gv)")
    d.add_argument("--json", action="store_true", help="machine-readable output")
    d.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    d.set_defaults(func=cmd_demo)

    u = sub.add_parser("warmup", help="compile the programs of the common scene structures into the cache "
                       "(~/.cache/egjax or $EGJAX_CACHE), e.g. once per cluster node before sweeps")
    u.add_argument("--modes", default="2-20", help="mode range whose bucket is compiled (default 2-20)")
    u.add_argument("--json", action="store_true", help="machine-readable output")
    u.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    u.set_defaults(func=cmd_warmup)

    f = sub.add_parser("figures", help="regenerate the paper's figures (base state, perturbation, mode shapes) as PNG",
                       description="Base-state figures (Fig. P&V, Cauchy), Fig. Perturbation-1..4 and critical mode "
                       "shapes in each convention, and a consistent-model set where that model bifurcates.")
    f.add_argument("--out", default="figures", help="output directory")
    f.add_argument("--quick", action="store_true", help="coarse grids, modes 2-9 (see README for the time)")
    f.add_argument("--only", default="all", choices=["all", "base", "perturbation", "consistent"],
                   help="which set of figures")
    f.add_argument("--conventions", default="paper,consistent", help="perturbation figures for these conventions")
    f.add_argument("--dpi", default=None, help="resolution of the PNG files (default 100-110)")
    f.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bars")
    f.add_argument("--json", action="store_true", help="print the written files as JSON")
    f.set_defaults(func=cmd_figures)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (InputError, ValueError) as e:
        sys.stderr.write(f"egjax: error: {e}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
