"""Time to answer: egjax commands against a SciPy script, from pressing enter to the answer.

Every job runs in a fresh process, timed by the wall clock around the whole command:

- egjax **cold**: an empty cache directory (`EGJAX_CACHE` set to a new folder): import, tracing,
  XLA compilation and the solve;
- egjax **warm**: the same command again in a new process with the cache the cold run filled;
- egjax **after compilation** (like Numba's steady time): for `cgr` and the map the same command
  three times in one process with the warm cache, the best of the second and third calls
  (`STEADY`; the first call's `stats.run_s` is kept as `first_run_s`); for the sweeps the warm
  run is one process that calls `egjax.sweep` twice with the cache the cold run filled: warm =
  its wall time to the end of the first call, after compilation = the second call;
- **Numba** (`numba_baseline.py`, the same method compiled with `@njit(cache=True)`, one thread):
  **first call** (a fresh process with an empty `NUMBA_CACHE_DIR`: import, JIT compilation, the
  solve), **cached** (a second process loading the compiled functions from that cache) and
  **steady** (the job run again in the same process, after compilation);
- **SciPy**, all modes in one ODE (`scipy_baseline.py`: the same scan, validity rule and brentq
  refinement, DOP853, closed-form moduli), and mode by mode (`--mode-by-mode`; for the map only
  `--mode-voltages` of the 20 voltages are run and the time is scaled to 20, marked "est."); for
  `sweep1000` SciPy runs `--scipy-points` of the 1000 points, scaled, marked "est.".

Jobs (scenes and grids from `jobs.py`, shared with both baseline scripts): `egjax demo` (Section
5.2 table, modes 2-12, both conventions); one `egjax cgr` point (paper convention, Gv = 0.5, Vbar
= 0.8, modes 2-12); the Fig. Perturbation-1a map (20 voltages x modes 2-20 = 380 critical solves,
rtol 1e-8); one `egjax sensitivity` (mode 4, six derivatives; SciPy: central differences); a
40-point `egjax sweep` (Gv x Vbar = 4 x 10, modes 3-8); `sweep1000`, an `egjax sweep` of 1000 points
(Gv x Vbar = 10 x 100, modes 2-20, rtol 1e-8); `egjax base`; and egjax alone (no peer script):
`cgr_default` (`egjax cgr --modes 2-20` on the default scene), `limits` (`egjax limits --along V`,
the default scene's pull-in) and `events` (`egjax events`, its default 5 x 3 map). For cgr, map and the sweeps the
ratios and statuses of egjax, Numba and SciPy are compared (`agreement`).

Writes `results/latency.json` (best of `--repeat` runs per cell, every run listed; `sweep1000`
runs `--repeat-long` times) and `results/latency.png`.

    python benchmarks/bench_latency.py [--repeat 2] [--repeat-long 1] [--only demo,cgr] [--replot]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import jobs

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")


def _cgr_args(job):
    """`egjax cgr` flags of a `jobs.py` point or map (the scene flags' defaults are `jobs.SCENE`)."""
    V = job["V"] if isinstance(job["V"], list) else [job["V"]]
    scene = [f"--{k}={v!r}" for k, v in jobs.SCENE.items()]
    return ["cgr", "--scene", "section52", *scene, "--Gv", repr(job["Gv"]), "--V", ",".join(repr(v) for v in V),
            "--modes", ",".join(str(m) for m in job["modes"]), "--rtol", repr(job["rtol"]),
            "--convention", job["convention"], "--json", "-q"]


JOBS = {
    "demo": (["demo", "--json", "-q"], "demo"),
    "cgr": (_cgr_args(jobs.CGR), "cgr"),
    "map": (_cgr_args(jobs.MAP), "map"),
    "sensitivity": (["sensitivity", "--scene", "section52", "--m", "4", "--Gv", "0.5", "--V", "0.8", "--json", "-q"],
                    "sensitivity"),
    "sweep": (["sweep", "{config}", "--json", "--no-progress", "--force"], "sweep"),
    "sweep1000": (["sweep", "{config}", "--json", "--no-progress", "--force"], "sweep1000"),
    "base": (["base", "--gamma", "1.2", "--eta", "1.1", "--Ro", "1.5", "--P", "0.05", "--V", "0.05", "--beta", "0.1",
              "--json", "-q"], "base"),
    # egjax alone (no peer script): the default scene's point, its pull-in trace, the events map
    "cgr_default": (["cgr", "--modes", "2-20", "--json", "-q"], None),
    "limits": (["limits", "--along", "V", "--json", "-q"], None),
    "events": (["events", "--json", "-q"], None),
}
NUMBA_JOBS = ("cgr", "map", "sweep", "sweep1000")
LONG_JOBS = ("sweep1000",)  # run --repeat-long times
EGJAX_COUNTS = ("riccati_solves", "mode_solves", "diffrax_steps", "scan_points", "refine_steps")  # kept per job
# the sweeps warm and after compilation: two sweeps in one process with the warm cache, both timed
AFTER_COMPILATION = """import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
from egjax import load_sweep_config, sweep
cfg = load_sweep_config(sys.argv[1])
t = []
for _ in range(2):
    t0 = time.perf_counter()
    sweep(cfg, progress=False, force=True)
    t.append(time.perf_counter() - t0)
print(json.dumps({"first_s": t[0], "run_s": t[1]}))
"""


# cgr and map after compilation, like Numba's steady time: the same command three times in one
# process (the warm cache), the best of the second and third calls
STEADY = """import contextlib, io, json, sys, time
from egjax.cli import main
t = []
for _ in range(3):
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        main(sys.argv[1:])
    t.append(time.perf_counter() - t0)
print(json.dumps({"calls_s": t, "steady_s": min(t[1:])}))
"""
STEADY_JOBS = ("cgr", "map")


def _timed(cmd, env=None):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    out = None
    for line in reversed(p.stdout.strip().splitlines()):
        try:
            out = json.loads(line)
            break
        except json.JSONDecodeError:
            continue
    if p.returncode not in (0, 1) or out is None:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr[-2000:]}")
    return wall, out


def egjax_runs(name, args, tmp, repeat):
    """(cold runs, warm runs, last output, sweep store path): lists of dicts with wall seconds and the
    command's own stats. Sweeps: the warm run is `AFTER_COMPILATION`'s process (its wall time to the
    end of its first sweep, which loads the programs the cold run saved), and its second sweep is
    the time after compilation; the long sweep would take a third run otherwise."""
    cold, warm = [], []
    last = None
    config = os.path.join(tmp, f"{name}.toml")
    store = os.path.join(tmp, f"{name}.nc")
    if name in jobs.SWEEPS:
        with open(config, "w") as f:
            f.write(jobs.sweep_toml(jobs.SWEEPS[name], store))
    for r in range(repeat):
        cache = os.path.join(tmp, f"cache-{name}-{r}")
        env = dict(os.environ, EGJAX_CACHE=cache)
        cmd = [sys.executable, "-m", "egjax.cli", *[a.replace("{config}", config) for a in args]]
        for bucket in (cold, warm):
            if bucket is warm and name in jobs.SWEEPS:
                wall, out = _timed([sys.executable, "-c", AFTER_COMPILATION, config], env)
                warm.append({"wall_s": wall - out["run_s"], "inside_s": out["first_s"], "run_s": out["run_s"],
                             "process_wall_s": wall})
                continue
            wall, out = _timed(cmd, env)
            stats = out.get("stats", {}) if isinstance(out, dict) else {}
            bucket.append({"wall_s": wall, "inside_s": out.get("seconds", stats.get("seconds")),
                           "compile_s": stats.get("compile_s"), "run_s": stats.get("run_s")})
            last = out
            if bucket is warm and name in STEADY_JOBS:
                _, st = _timed([sys.executable, "-c", STEADY, *cmd[3:]], env)
                warm[-1].update(first_run_s=warm[-1]["run_s"], run_s=st["steady_s"], calls_s=st["calls_s"])
        shutil.rmtree(cache, ignore_errors=True)
    return cold, warm, last, store if name in jobs.SWEEPS else None


def scipy_runs(job, repeat, mode_by_mode=False, voltages=None, points=None):
    """SciPy runs; with `voltages` (map) or `points` (sweeps) a subset, its time scaled to the whole."""
    cmd = [sys.executable, os.path.join(HERE, "scipy_baseline.py"), job]
    if mode_by_mode:
        cmd.append("--mode-by-mode")
    if voltages:
        cmd += ["--voltages", str(voltages)]
    if points:
        cmd += ["--points", str(points)]
    runs = []
    for _ in range(repeat):
        wall, out = _timed(cmd)
        scale = 20 / len(out["rows"]) if voltages else out["points_of"] / len(out["points"]) if points else 1.0
        runs.append({"wall_s": wall * scale, "measured_s": wall, "scaled": bool(voltages or points), "out": out})
    return runs


def numba_runs(job, tmp, repeat):
    """Per repeat: a fresh process with an empty NUMBA_CACHE_DIR (first call: JIT compilation), then a
    second process with that cache (cached); each also runs the job once more in process (steady).
    Wall seconds to the first answer: the process's wall time less what ran after its first answer."""
    runs, last = [], None
    for r in range(repeat):
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, f"numba-cache-{job}-{r}"))
        cmd = [sys.executable, os.path.join(HERE, "numba_baseline.py"), job, "--repeat", "1"]
        for kind in ("first_call", "cached"):
            wall, out = _timed(cmd, env)
            runs.append({"kind": kind, "wall_s": wall - out["after_first_s"], "process_wall_s": wall,
                         "first_call_s": out["first_call_s"], "steady_s": out["steady_s"], "stats": out["stats"]})
            last = out
        shutil.rmtree(env["NUMBA_CACHE_DIR"], ignore_errors=True)
    return runs, last


# ---------------------------------------------------------------------------------------- agreement
def _points_egjax(out, store):
    """{point index: [(status, ratio) per mode]} of an egjax `cgr` JSON or sweep store."""
    if store is None:
        return {i: [(m["status"], m["ratio"]) for m in row["modes"]] for i, row in enumerate(out["results"])}
    import xarray as xr

    from egjax import status_name

    with xr.open_dataset(store) as ds:
        ratio = ds["ratio"].transpose("Gv", "V", "m").values
        status = ds["status"].transpose("Gv", "V", "m").values
    nG, nV, _ = ratio.shape
    return {iG * nV + iV: [(status_name(s), float(x)) for s, x in zip(status[iG, iV], ratio[iG, iV], strict=True)]
            for iG in range(nG) for iV in range(nV)}


def _points_script(out):
    """The same of a `scipy_baseline.py` / `numba_baseline.py` output."""
    if "rows" in out:
        return {row["i"]: list(zip(row["statuses"], row["ratios"], strict=True)) for row in out["rows"]}
    if "points" in out:
        return {p["i"]: list(zip(p["statuses"], p["ratios"], strict=True)) for p in out["points"]}
    return {0: list(zip(out["statuses"], out["ratios"], strict=True))}


def agreement(a, b):
    """Over the points both hold: max relative difference of the ratios where both are ok, the number
    of (point, mode) pairs compared, and the status pairs that differ ({"a/b": count})."""
    import math

    worst, n, differ = 0.0, 0, {}
    for i in sorted(set(a) & set(b)):
        for (sa, ra), (sb, rb) in zip(a[i], b[i], strict=True):
            n += 1
            if sa != sb:
                differ[f"{sa}/{sb}"] = differ.get(f"{sa}/{sb}", 0) + 1
            elif sa == "ok" and ra is not None and rb is not None and not (math.isnan(ra) or math.isnan(rb)):
                worst = max(worst, abs(ra - rb) / abs(rb))
    return {"max_rel_diff": worst, "pairs": n, "same_statuses": not differ, "status_differences": differ}


def best(runs, key="wall_s"):
    vals = [r[key] for r in runs if r.get(key) is not None]
    return min(vals) if vals else None


def machine():
    import jax
    import numba

    import egjax

    return {"machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
                       f"{platform.python_version()}", "jax": jax.__version__, "device": str(jax.devices()[0]),
            "numba": numba.__version__, "egjax": egjax.__version__}


# (key in the job's record, legend label, colour): the bars of one job, top to bottom
SERIES = [
    ("egjax_warm_s", "egjax warm (second process)", "tab:green"),
    ("egjax_run_s", "egjax after compilation", "tab:olive"),
    ("numba_first_call_s", "Numba first call (fresh process, JIT)", "tab:purple"),
    ("numba_cached_s", "Numba cached (second process)", "tab:pink"),
    ("numba_steady_s", "Numba steady (in process, after compilation)", "tab:brown"),
    ("scipy_s", "SciPy, all modes in one ODE", "tab:red"),
    ("scipy_mode_by_mode_s", "SciPy, mode by mode", "tab:orange"),
]


def plot(res, path):
    """Horizontal bars per job, top to bottom: egjax cold (compile and the rest), then every series of
    SERIES the job has; each bar labelled with its seconds; hatched bars are estimates from a subset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    rows = []  # (job, [(key, value, colour, estimated)])
    for j, d in res["jobs"].items():
        bars = [(key, d[key], colour, bool(d.get(key[:-2] + "_scaled"))) for key, _, colour in SERIES
                if d.get(key) is not None]
        rows.append((j, d, bars))
    n = sum(1 + len(b) for _, _, b in rows)
    fig, ax = plt.subplots(figsize=(11, 0.17 * n + 0.45 * len(rows) + 1.6))
    y, ticks, values = 0.0, [], []
    for j, d, bars in rows:
        top = y
        c, comp = d["egjax_cold_s"], d.get("egjax_cold_compile_s") or 0.0
        ax.barh(-y, comp, 0.8, color="tab:cyan")
        ax.barh(-y, c - comp, 0.8, left=comp, color="tab:blue")
        ax.text(c * 1.04, -y, f"{c:.3g} s", va="center", fontsize=6)
        values.append(c)
        for _, v, colour, est in bars:
            y += 1.0
            ax.barh(-y, v, 0.8, color=colour, hatch="//" if est else None, edgecolor="black" if est else None,
                    linewidth=0)
            ax.text(v * 1.04, -y, f"{v:.3g} s" + (" (est.)" if est else ""), va="center", fontsize=6)
            values.append(v)
        ticks.append((-(top + y) / 2, j))
        y += 1.8
    ax.set_yticks([t for t, _ in ticks])
    ax.set_yticklabels([name for _, name in ticks])
    ax.set_ylim(-y + 1.0, 1.0)
    ax.set_xscale("log")
    ax.set_xlim(min(values) / 2, max(values) * 4)
    ax.set_xlabel("seconds (log scale): from pressing enter to the answer in a fresh process\n"
                  "('after compilation' and 'steady': the job alone, in process)")
    m = res["machine"]
    ax.set_title(f"Time to answer: egjax {m.get('egjax', '?')}, {m['machine']}, jax {m['jax']} on {m['device']}, "
                 f"numba {m.get('numba')}", fontsize=9)
    handles = [Patch(color="tab:cyan", label="egjax cold: trace + compile"),
               Patch(color="tab:blue", label="egjax cold: solve + import")]
    handles += [Patch(color=colour, label=label) for _, label, colour in SERIES]
    handles.append(Patch(facecolor="white", edgecolor="black", hatch="//", label="hatched: estimated from a subset"))
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--repeat-long", type=int, default=1, help="repeats of the long jobs (sweep1000)")
    ap.add_argument("--only", default=",".join(JOBS))
    ap.add_argument("--mode-voltages", type=int, default=2, help="voltages of the mode-by-mode SciPy map")
    ap.add_argument("--scipy-points", type=int, default=20, help="points of SciPy's sweep1000 (0: skip SciPy)")
    ap.add_argument("--replot", action="store_true")
    args = ap.parse_args()
    os.makedirs(RESULTS, exist_ok=True)
    jpath = os.path.join(RESULTS, "latency.json")
    if args.replot:
        with open(jpath) as f:
            plot(json.load(f), os.path.join(RESULTS, "latency.png"))
        return
    res = {"machine": machine(), "repeat": args.repeat, "repeat_long": args.repeat_long, "jobs": {}}
    if os.path.exists(jpath):
        with open(jpath) as f:
            old = json.load(f)
        res["jobs"] = {k: v for k, v in old.get("jobs", {}).items() if k in JOBS}
    tmp = tempfile.mkdtemp(prefix="egjax-latency-")
    try:
        for name in args.only.split(","):
            eg_args, sp_job = JOBS[name]
            repeat = args.repeat_long if name in LONG_JOBS else args.repeat
            print(f"== {name}", flush=True)
            cold, warm, last, store = egjax_runs(name, eg_args, tmp, repeat)
            eg_points = _points_egjax(last, store) if name in NUMBA_JOBS else None
            if name == "sweep1000":
                sp = scipy_runs(sp_job, repeat, points=args.scipy_points) if args.scipy_points else []
            else:
                sp = scipy_runs(sp_job, repeat) if sp_job else []
            mbm = None
            if sp_job and name in ("demo", "cgr", "map", "sweep"):
                mbm = scipy_runs(sp_job, 1, mode_by_mode=True, voltages=args.mode_voltages if name == "map" else None)
            nb, nb_last = numba_runs(name, tmp, repeat) if name in NUMBA_JOBS else ([], None)
            d = {
                "egjax_cold_s": best(cold), "egjax_warm_s": best(warm),
                "egjax_cold_compile_s": best(cold, "compile_s"), "egjax_run_s": best(warm, "run_s"),
                "numba_first_call_s": best([r for r in nb if r["kind"] == "first_call"]),
                "numba_first_call_in_process_s": best([r for r in nb if r["kind"] == "first_call"], "first_call_s"),
                "numba_cached_s": best([r for r in nb if r["kind"] == "cached"]),
                "numba_steady_s": best(nb, "steady_s"),
                "numba_stats": nb[0]["stats"] if nb else None,
                "egjax_stats": {k: v for k, v in last["stats"].items() if k in EGJAX_COUNTS}
                if isinstance(last, dict) and "stats" in last else None,
                "scipy_s": best(sp), "scipy_scaled": bool(sp and sp[0]["scaled"]),
                "scipy_points": len(sp[0]["out"]["points"]) if sp and sp[0]["scaled"] else None,
                "scipy_mode_by_mode_s": best(mbm) if mbm else None,
                "scipy_mode_by_mode_scaled": bool(mbm and mbm[0]["scaled"]),
                "runs": {"egjax_cold": cold, "egjax_warm": warm, "numba": nb, "scipy": sp, "scipy_mode_by_mode": mbm},
            }
            if name in NUMBA_JOBS:
                nb_points = _points_script(nb_last)
                d["agreement"] = {"numba_vs_egjax": agreement(nb_points, eg_points)}
                if sp:
                    sp_points = _points_script(sp[0]["out"])
                    d["agreement"]["egjax_vs_scipy"] = agreement(eg_points, sp_points)
                    d["agreement"]["numba_vs_scipy"] = agreement(nb_points, sp_points)
            for group in (sp, mbm or []):
                for run in group:
                    run.pop("out", None)
            # speed-ups of egjax (> 1: egjax faster): against SciPy, and against Numba like for like
            pairs = [("cold_vs_scipy", "scipy_s", "egjax_cold_s"), ("warm_vs_scipy", "scipy_s", "egjax_warm_s"),
                     ("after_compilation_vs_scipy", "scipy_s", "egjax_run_s"),
                     ("cold_vs_numba_first_call", "numba_first_call_s", "egjax_cold_s"),
                     ("warm_vs_numba_cached", "numba_cached_s", "egjax_warm_s"),
                     ("after_compilation_vs_numba_steady", "numba_steady_s", "egjax_run_s")]
            for key, peer, mine in pairs:
                if d[peer] and d[mine]:
                    d[key] = d[peer] / d[mine]
            res["jobs"][name] = d
            print(json.dumps({k: v for k, v in d.items() if k != "runs"}), flush=True)
            with open(jpath, "w") as f:
                json.dump(res, f, indent=1)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    plot(res, os.path.join(RESULTS, "latency.png"))


if __name__ == "__main__":
    main()
