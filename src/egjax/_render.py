"""Records as text: the human-readable output of every `egjax` subcommand, written from the same
record (`egjax.records`) that `--json` prints, so that the text states what the JSON states: the
egjax version, what was computed, the full scene, the solver, then the results."""

from __future__ import annotations

from typing import Any

from ._energies import DIELECTRICS, MATERIALS
from ._results import EDGE_NOTE, STATUS
from ._savefig import data_path

__all__ = ["describe_record", "render"]


def _g(x) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


def _listed(xs) -> str:
    return ", ".join(_g(x) for x in xs) if isinstance(xs, (list, tuple)) else _g(xs)


def _energy(rec: dict | None, registry) -> str:
    if rec is None:
        return "no field"
    entry = registry.get(rec["name"])
    vals = {k: v for k, v in rec.items() if k != "name"}
    if entry is not None:  # the class's own names read best in a sentence (Ogden's mu, alpha)
        fields = {p.key: p.field for p in entry.params}
        vals = {fields.get(k, k): v for k, v in vals.items()}
    name = entry.label if entry is not None else rec["name"]
    shown = ", ".join(f"{k} = " + (f"[{_listed(v)}]" if isinstance(v, list) else _g(v)) for k, v in vals.items())
    return f"{name} ({shown})" if shown else name


def describe_record(scene: dict[str, Any], *, without: tuple[str, ...] = ()) -> str:
    """One line from a scene record: `Ro = 2, Pbar = 0, Vbar = 0.1, Gv = 0.2; Gent (Jm = 20); the
    paper's coupling (alpha = 0, beta = 0.5); consistent convention` (keys in `without` left out)."""
    nums = [(label, scene[key]) for key, label in (("Ro", "Ro"), ("P", "Pbar"), ("V", "Vbar"), ("Gv", "Gv"))
            if key in scene and key not in without]
    nums += [(k, v) for k, v in scene.items() if k in ("beta", "Jm") and k not in without]  # a map's axes
    out = ", ".join(f"{label} = {_listed(v)}" for label, v in nums)
    out += f"; {_energy(scene['material'], MATERIALS)}; {_energy(scene['dielectric'], DIELECTRICS)}"
    return out if "convention" in without else f"{out}; {scene['convention']} convention"


def describe_solver(rec: dict[str, Any]) -> str:
    """One line from a solver record."""
    if "rtol" not in rec:
        return rec["method"]
    end = "the eta/gamma asymptote" if rec["eta_max"] == "inf" else f"eta = {_g(rec['eta_max'])}"
    return (f"{rec['method']}, rtol {_g(rec['rtol'])} (root to {_g(rec['root_rtol'])}), growth path to {end}, "
            f"{rec['n_scan']} scan points")


def _head(rec: dict, title: str, *, without: tuple[str, ...] = ()) -> list[str]:
    lines = [f"egjax {rec['egjax_version']}: {title}"]
    if "scene" in rec:
        lines.append(f"  scene:  {describe_record(rec['scene'], without=without)}")
    if "solver" in rec:
        lines.append(f"  solver: {describe_solver(rec['solver'])}")
    return lines


def _fmt(v, w=12, p=8) -> str:
    return f"{'-':>{w}}" if v is None else f"{v:{w}.{p}f}"


def _wrote(rec: dict) -> list[str]:
    png = rec.get("png")
    return [f"  wrote {png} (its numbers in {data_path(png)})"] if png else []


def _base(rec):
    lam = rec["prescribed_lambda_i"]
    title = f"base state at gamma = {_g(rec['gamma'])}, eta = {_g(rec['eta'])}" + (
        f", lambda_i = {_g(lam)} (Vbar solved for)" if lam is not None else "")
    lines = _head(rec, title, without=("Gv",))
    lines.append(f"  status    {rec['status']}")
    lines += [f"  {k:<9} {'nan' if rec[k] is None else f'{rec[k]:.10g}'}" for k in ("lambda_i", "lambda_o", "Pbar",
                                                                                     "Vbar")]
    prof = rec["profile"]
    if prof:
        lines.append(f"  {'R':>8} {'lambda':>12} {'tau_rr':>13} {'tau_tt':>13} {'D_R':>12}")
        lines += [f"  {prof['R'][i]:8.4f} {prof['lambda'][i]:12.8f} {prof['tau_rr'][i]:13.6e} "
                  f"{prof['tau_tt'][i]:13.6e} {prof['D_R'][i]:12.6e}" for i in range(len(prof["R"]))]
    return lines


def _limits(rec):
    along = rec["along"]
    growth = f"gamma = {_g(rec.get('gamma'))}, eta = {_g(rec.get('eta'))}"
    what = {"V": f"the voltage at fixed Pbar, {growth}", "P": f"the pressure at fixed Vbar, {growth}",
            "growth": "the growth path at fixed loads"}[along]
    lines = _head(rec, f"limit points along {what}, from the unloaded shell",
                  without=("Gv",) if along != "growth" else ())
    if not rec["points"]:
        lines.append(f"  status {rec['status']}: none within the traced range")
    lines += [f"  {i + 1}. {p['kind']:<5} Vbar = {p['V']:.10g}  Pbar = {p['P']:.10g}  lambda_i = {p['lambda_i']:.8f}  "
              f"lambda_o = {p['lambda_o']:.8f}  gamma = {p['gamma']:.6g}  eta = {p['eta']:.6g}  [{p['status']}]"
              for i, p in enumerate(rec["points"])]
    end = rec["end"]
    name = {"V": "Vbar", "P": "Pbar", "growth": "eta"}[along]
    rng = (f"{name} >= {_g(end['mu_max'])}, lambda_i/eta >= {_g(end['stretch_min'])}" if end["mu_max"] < 0 else
           f"{name} <= {_g(end['mu_max'])}, lambda_i/eta <= {_g(end['stretch_max'])}")
    if end["reason"] == "no_start":
        lines.append(f"  traced nowhere ({rng}): {end['description']}")
    else:
        lines.append(f"  traced to {name} = {_g(end['mu'])}, lambda_i = {_g(end['lambda_i'])} ({rng}): "
                     f"stopped, {end['reason']}: {end['description']}")
    return lines + _wrote(rec)


def _critical(rec):
    along, name = rec["along"], rec["load"]
    growth = f"gamma = {_g(rec.get('gamma'))}, eta = {_g(rec.get('eta'))}"
    what = {"V": f"the voltage at fixed Pbar, {growth}", "P": f"the pressure at fixed Vbar, {growth}",
            "growth": "the growth path at fixed loads"}[along]
    lines = _head(rec, f"critical loads along {what}, from the unloaded shell",
                  without=("Gv",) if along != "growth" else ())
    lines.append(f"  {'m':>3} {'status':<22} {name:>16} {'lambda_i':>12} {'lambda_o':>12} {'folds before':>12}  method")
    for r in rec["modes"]:
        num = lambda x, w, p: f"{x:{w}.{p}f}" if x is not None else f"{'-':>{w}}"
        fb = "-" if r["folds_before"] is None else str(r["folds_before"])
        note = f" ({r['note']})" if r.get("note") else ""
        lines.append(f"  {r['m']:>3} {r['status']:<22} {num(r['load'], 16, 10)} {num(r['lam_i'], 12, 8)} "
                     f"{num(r['lam_o'], 12, 8)} {fb:>12}  {r['method'] or '-'}{note}")
    lines.append("  events along the path, in order:")
    for i, e in enumerate(rec["events"]):
        what = {"wrinkling": f"wrinkling, m = {e.get('m')}", "fold": "fold", "gent_locking": "Gent locking",
                "end": f"end of the trace ({e.get('reason')})"}[e["kind"]]
        lines.append(f"  {i + 1:>3}. {what:<36} {name} = {e['load']:.10g}  lambda_i = {e['lam_i']:.8f}")
    end = rec["end"]
    if end["reason"] == "no_start":
        lines.append(f"  traced nowhere: {end['description']}")
    start = rec.get("stats", {}).get("start") or {}
    if start.get("past"):
        past = ", ".join(map(str, start["past"]))
        lines.append(f"  at the start ({name} = 0 at this growth) modes {past} are already past their critical growth: "
                     "the shell is wrinkled before any load")
    first = rec["first"]
    lines.append("  first: " + (f"wrinkling in mode {first['m']} at {name} = {first['load']:.10g}"
                               if first["kind"] == "wrinkling" else first["kind"] if first["kind"] != "end" else
                               "the end of the traced range, nothing before it"))
    return lines


def _events(rec):
    m = rec["modes"]
    lines = _head(rec, f"the first event along the growth path, modes {m[0]}-{m[-1]}")
    xn = next(k for k in ("Ro", "Gv") if k in rec["points"][0]) if rec["points"] else "Ro"
    for p in rec["points"]:
        extra = (f" m_cr = {p['m_cr']}{'*' if p.get('at_edge') else ''}, eta/gamma = {p['ratio']:.6f}"
                 if p["event"] == "wrinkling" else "")
        eta = "-" if p["eta"] is None else f"{p['eta']:.8g}"
        lines.append(f"  Vbar = {p['V']:<8g} {xn} = {p[xn]:<8g} {p['event']:<15} eta = {eta:<12}{extra}")
    if any(p.get("at_edge") for p in rec["points"]):
        lines.append("  *: m_cr is an end of the modes searched: a mode beyond them may wrinkle first (widen --modes)")
    return lines + _wrote(rec)


def _cgr(rec):
    m = rec["modes"]
    lines = _head(rec, f"critical growth ratios along the growth path, modes {m[0]}-{m[-1]}")
    for r in rec["results"]:
        lines += [f"  Vbar = {r['V']:g}",
                  f"  {'m':>3} {'status':<22} {'eta/gamma':>12} {'eta':>12} {'lambda_i':>10} {'lambda_o':>10}"]
        for mm in r["modes"]:
            searched = mm["status"] != STATUS.ok and mm["eta_end"] is not None
            tail = f"   (searched to eta = {mm['eta_end']:.6g})" if searched else ""
            if r["extreme"]["status"] == STATUS.ok and mm["m"] == r["extreme"]["m"]:
                tail += "   <- m_cr"
            lines.append(f"  {mm['m']:>3} {mm['status']:<22} {_fmt(mm['ratio'])} {_fmt(mm['eta'])} "
                         f"{_fmt(mm['lambda_i'], 10, 5)} {_fmt(mm['lambda_o'], 10, 5)}{tail}")
        ex = r["extreme"]
        ext = f"{ex['ratio']:.10f} at m = {ex['m']}" if ex["status"] == STATUS.ok else ex["status"]
        if ex.get("at_edge"):
            ext += f" (m = {ex['m']} is {EDGE_NOTE}; widen --modes)"
        lines.append(f"  extreme CGR: {ext}")
        if r.get("note"):
            lines.append(f"  note: {r['note']}")
    st = rec["stats"]
    how = {"disk": "loaded from the cache", "memory": "already in memory"}.get(st["compiled_from"], "compiled")
    lines.append(f"  {st['seconds']:.2f} s (the solver {how}: {st['compile_s']:.1f} s), {st['riccati_solves']} "
                 f"Riccati solves ({st['mode_solves']} mode evaluations)")
    return lines + _wrote(rec)


def _sensitivity(rec):
    lines = _head(rec, f"critical ratio of mode {rec['m']} and its derivatives (implicit differentiation)")
    lines += [f"  status    {rec['status']}", f"  eta/gamma = {rec['ratio'] if rec['ratio'] is not None else '-'}"]
    if rec["status"] != STATUS.ok:  # no root, so no derivative of one (the JSON holds null)
        return lines + [f"  no derivatives: mode {rec['m']} has no critical state here ({rec['status']})"]
    return lines + [f"  d(ratio)/d{k:<5} = {v}" for k, v in rec["grad"].items()]


def _sensitivity_map(rec):
    m = rec["modes"]
    lines = _head(rec, f"extreme CGR over modes {m[0]}-{m[-1]} and its derivatives on a (beta, J_m) grid "
                  "(in place of the scene's beta and J_m)")
    lines.append(f"  {'beta':>8} {'Jm':>8} {'status':<14} {'m_cr':>4} {'CGR':>12} {'dCGR/dbeta':>12} {'dCGR/dJm':>12}")
    g = lambda v: f"{'-':>12}" if v is None else f"{v:12.6g}"
    lines += [f"  {p['beta']:8.4g} {p['Jm']:8.4g} {p['status']:<14} {p['m_cr']:4d} {g(p['ratio'])} "
              f"{g(p['dratio_dbeta'])} {g(p['dratio_dJm'])}" + ("  (near-tie)" if p["near_tie"] else "")
              for p in rec["map"]]
    if any(p["near_tie"] for p in rec["map"]):
        lines.append("  (near-tie): the runner-up mode is within the tie tolerance (tie_rtol, 1e-3 by default) of "
                     "m_cr's ratio, so a small change "
                     "of beta or J_m can change m_cr, and the extreme's derivative jumps there")
    return lines + _wrote(rec)


def _sweep(rec):
    return [f"egjax {rec['egjax_version']}: sweep {rec['config']} (configuration hash {rec['config_hash']}; the "
            "store's attributes hold the configuration and the solver)",
            f"  {'already complete' if rec['already_complete'] else 'wrote'} {rec['path']}: dims {rec['dims']}, "
            f"{rec['points_ok']}/{rec['points']} (point, mode) pairs ok, extreme CGR ok at {rec['extreme_ok']}/"
            f"{rec['extreme_points']} points, {rec['seconds']:.1f} s on {rec.get('ran_on') or rec['devices']}"] + (
        [f"  exported {rec['export']} (netCDF)"] if rec.get("export") else []) + (
        [f"  resumed: {rec['reused']['parts']} of {rec['reused']['of']} parts reused from {rec['reused']['where']} "
         "(their checksums verified)"] if rec.get("reused") else []) + (
        [f"  {rec['extreme_at_edge']} point(s) with m_cr at an end of the modes searched (m_cr_at_edge = 1): "
         "a mode beyond them may give the extreme; widen grid.m"] if rec.get("extreme_at_edge") else []) + _wrote(rec)


def _demo(rec):
    m = rec["modes"]
    lines = _head(rec, f"the paper's Section 5.2 table in both conventions, modes {m[0]}-{m[-1]}",
                  without=("V", "Gv", "convention"))
    lines[1] += "; each row its (Gv, Vbar); both conventions"
    lines.append(f"  {'Gv':>5} {'Vbar':>5} {'printed':>9} {'m':>3} | {'paper convention':>16} {'m':>3} | "
                 "consistent model")
    edge = False
    for row in rec["table"]:
        p, c = row["paper"], row["consistent"]
        cons = f"{c['ratio']:.10f} (m = {c['m']}{'*' if c.get('at_edge') else ''})" if c["status"] == STATUS.ok \
            else c["status"]
        rp = "nan" if p["ratio"] is None else f"{p['ratio']:16.10f}"
        lines.append(f"  {row['Gv']:5.1f} {row['V']:5.1f} {row['printed']:9.5f} {row['printed_m']:3d} | {rp:>16} "
                     f"{p['m']:3d}{'*' if p.get('at_edge') else ' '}| {cons}")
        edge = edge or p.get("at_edge") or c.get("at_edge")
    if edge:
        lines.append(f"  *: m is {EDGE_NOTE} (widen --modes)")
    lines.append(f"  max relative deviation from the printed values: {rec['max_relative_deviation']:.2e} (printed to 5 "
                 f"digits); {rec['seconds']:.1f} s")
    return lines


def _report(rec):
    if rec["out"] is None:
        return [rec["markdown"]]
    return [f"egjax {rec['egjax_version']}: wrote the reproduction report {rec['out']} in {rec['seconds']:.1f} s"]


def _warmup(rec):
    m = rec["modes"]
    return [f"egjax {rec['egjax_version']}: prepared the critical-ratio solvers of {len(rec['kinds'])} kinds of scene "
            f"({', '.join(rec['kinds'])}) for up to {rec['padded_modes']} modes (here {m[0]}-{m[-1]}) in "
            f"{rec['seconds']:.1f} s; cache {rec['cache']}"]


def _figures(rec):
    return ([f"egjax {rec['egjax_version']}: the paper's figures ({rec['only']}), each PNG with its numbers in "
             ".png.json"] + [f"  {f}" for f in rec["files"]]
            + [f"  {len(rec['files'])} figures in {rec['seconds']:.0f} s"])


_KINDS = dict(base=_base, limits=_limits, critical=_critical, events=_events, cgr=_cgr, sensitivity=_sensitivity,
              sensitivity_map=_sensitivity_map, sweep=_sweep, demo=_demo, report=_report, warmup=_warmup,
              figures=_figures)


# the kinds whose text says its time itself (with what it spent it on)
_TIMED = ("cgr", "sweep", "demo", "report", "warmup", "figures")


def render(rec: dict[str, Any]) -> str:
    """The text of a record (`egjax.records`), by its `kind`, and the seconds it took from the
    command's start of the computation (compilation included) where its own text does not say."""
    lines = _KINDS[rec["kind"]](rec)
    if rec.get("seconds") is not None and rec["kind"] not in _TIMED:
        lines.append(f"  {rec['seconds']:.2f} s in all (loading or compiling its programs included)")
    return "\n".join(lines)
