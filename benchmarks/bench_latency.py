"""Time to answer: egjax commands against a SciPy script, from pressing enter to the answer.

Every job runs in a fresh process, timed by the wall clock around the whole command:

- egjax **cold**: an empty cache directory (`EGJAX_CACHE` set to a new folder): import, tracing,
  XLA compilation and the solve;
- egjax **warm**: the same command again in a new process with the cache the cold run filled;
- **SciPy**, all modes in one ODE (`scipy_baseline.py`: the same scan, validity rule and brentq
  refinement, DOP853, closed-form moduli), and mode by mode (`--mode-by-mode`; for the map only
  `--mode-voltages` of the 20 voltages are run and the time is scaled to 20, marked "est.").

Jobs: `egjax demo` (Section 5.2 table, modes 2-12, both conventions); one `egjax cgr` point
(paper convention, Gv = 0.5, Vbar = 0.8, modes 2-12); the Fig. Perturbation-1a map (20 voltages x
modes 2-20 = 380 critical solves, rtol 1e-8); one `egjax sensitivity` (mode 4, six derivatives;
SciPy: central differences); a 40-point `egjax sweep` (Gv x Vbar = 4 x 10, modes 3-8); `egjax base`.

Writes `results/latency.json` (best of `--repeat` runs per cell, every run listed) and
`results/latency.png`.

    python benchmarks/bench_latency.py [--repeat 2] [--only demo,cgr] [--replot]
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

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
MAP_V = ",".join(f"{0.05 + 0.05 * i:.2f}" for i in range(20))
SWEEP = """[scene]
P = -0.001
beta = 0.1
Jm = 20.0
Ro = 1.1
convention = "paper"
[grid]
Gv = [0.5, 0.6, 0.7, 0.8]
V = [0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0]
m = [3, 4, 5, 6, 7, 8]
[output]
path = "{path}"
[solver]
rtol = 1e-10
"""

JOBS = {
    "demo": (["demo", "--json", "-q"], "demo"),
    # the paper's Section 5.2 scene (`--scene section52`: Ro 1.1, Pbar -0.001, J_m 20, beta 0.1, paper convention)
    "cgr": (["cgr", "--scene", "section52", "--Gv", "0.5", "--V", "0.8", "--modes", "2-12", "--json", "-q"], "cgr"),
    "map": (["cgr", "--scene", "section52", "--Gv", "0.5", "--V", MAP_V, "--modes", "2-20", "--rtol", "1e-8",
             "--json", "-q"], "map"),
    "sensitivity": (["sensitivity", "--scene", "section52", "--m", "4", "--Gv", "0.5", "--V", "0.8", "--json", "-q"],
                    "sensitivity"),
    "sweep": (["sweep", "{config}", "--json", "--no-progress", "--force"], "sweep"),
    "base": (["base", "--gamma", "1.2", "--eta", "1.1", "--Ro", "1.5", "--P", "0.05", "--V", "0.05", "--beta", "0.1",
              "--json", "-q"], "base"),
}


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
    """(cold runs, warm runs): lists of dicts with wall seconds and the command's own stats."""
    cold, warm = [], []
    last = None
    for r in range(repeat):
        cache = os.path.join(tmp, f"cache-{name}-{r}")
        env = dict(os.environ, EGJAX_CACHE=cache)
        config = os.path.join(tmp, "sweep.toml")
        cmd = [sys.executable, "-m", "egjax.cli", *[a.replace("{config}", config) for a in args]]
        for bucket in (cold, warm):
            wall, out = _timed(cmd, env)
            stats = out.get("stats", {}) if isinstance(out, dict) else {}
            bucket.append({"wall_s": wall, "inside_s": out.get("seconds", stats.get("seconds")),
                           "compile_s": stats.get("compile_s"), "run_s": stats.get("run_s")})
            last = out
        shutil.rmtree(cache, ignore_errors=True)
    return cold, warm, last


def scipy_runs(job, repeat, mode_by_mode=False, voltages=None):
    cmd = [sys.executable, os.path.join(HERE, "scipy_baseline.py"), job]
    if mode_by_mode:
        cmd.append("--mode-by-mode")
    if voltages:
        cmd += ["--voltages", str(voltages)]
    runs = []
    for _ in range(repeat):
        wall, out = _timed(cmd)
        scale = 20 / len(out["rows"]) if voltages else 1.0
        runs.append({"wall_s": wall * scale, "measured_s": wall, "scaled": voltages is not None, "out": out})
    return runs


def map_agreement(eg, sp):
    """Max relative difference of the 380 ratios, and whether the statuses agree (egjax vs SciPy)."""
    import math

    worst, same = 0.0, True
    for row in sp["rows"]:
        mine = eg["results"][row["i"]]["modes"]
        for r_sp, s_sp, mm in zip(row["ratios"], row["statuses"], mine, strict=True):
            same &= s_sp == mm["status"]
            if s_sp == "ok" and mm["ratio"] is not None and r_sp is not None and not math.isnan(r_sp):
                worst = max(worst, abs(mm["ratio"] - r_sp) / abs(r_sp))
    return worst, same


def best(runs, key="wall_s"):
    vals = [r[key] for r in runs if r.get(key) is not None]
    return min(vals) if vals else None


def machine():
    import jax

    return {"machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
                       f"{platform.python_version()}", "jax": jax.__version__, "device": str(jax.devices()[0])}


def plot(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    jobs = list(res["jobs"])
    fig, ax = plt.subplots(figsize=(10, 0.9 * len(jobs) + 1.6))
    h = 0.2
    for i, j in enumerate(jobs):
        d = res["jobs"][j]
        y = len(jobs) - 1 - i
        c, w = d["egjax_cold_s"], d["egjax_warm_s"]
        comp = d.get("egjax_cold_compile_s") or 0.0
        ax.barh(y + 1.5 * h, c - comp, h, left=comp, color="tab:blue",
                label="egjax cold: solve + import" if i == 0 else None)
        ax.barh(y + 1.5 * h, comp, h, color="tab:cyan", label="egjax cold: trace + compile" if i == 0 else None)
        ax.barh(y + 0.5 * h, w, h, color="tab:green", label="egjax warm (second process)" if i == 0 else None)
        if d.get("egjax_run_s") is not None:
            ax.barh(y - 0.5 * h, d["egjax_run_s"], h, color="tab:olive",
                    label="egjax after compilation" if i == 0 else None)
        if d.get("scipy_s") is not None:
            ax.barh(y - 1.5 * h, d["scipy_s"], h, color="tab:red",
                    label="SciPy, all modes in one ODE" if i == 0 else None)
        if d.get("scipy_mode_by_mode_s") is not None:
            ax.barh(y - 2.5 * h, d["scipy_mode_by_mode_s"], h, color="tab:orange",
                    label="SciPy, mode by mode" + (" (est.)" if d.get("scipy_mode_by_mode_scaled") else "")
                    if i == 0 else None, hatch="//" if d.get("scipy_mode_by_mode_scaled") else None)
    ax.set_yticks(np.arange(len(jobs))[::-1])
    ax.set_yticklabels(jobs)
    ax.set_xscale("log")
    ax.set_xlabel("seconds from pressing enter to the answer (fresh process)")
    m = res["machine"]
    ax.set_title(f"Time to answer: {m['machine']}, jax {m['jax']} on {m['device']}", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--only", default=",".join(JOBS))
    ap.add_argument("--mode-voltages", type=int, default=2, help="voltages of the mode-by-mode SciPy map")
    ap.add_argument("--replot", action="store_true")
    args = ap.parse_args()
    os.makedirs(RESULTS, exist_ok=True)
    jpath = os.path.join(RESULTS, "latency.json")
    if args.replot:
        with open(jpath) as f:
            plot(json.load(f), os.path.join(RESULTS, "latency.png"))
        return
    res = {"machine": machine(), "repeat": args.repeat, "jobs": {}}
    if os.path.exists(jpath):
        with open(jpath) as f:
            old = json.load(f)
        res["jobs"] = {k: v for k, v in old.get("jobs", {}).items() if k in JOBS}
    tmp = tempfile.mkdtemp(prefix="egjax-latency-")
    with open(os.path.join(tmp, "sweep.toml"), "w") as f:
        f.write(SWEEP.format(path=os.path.join(tmp, "sweep.nc")))
    try:
        for name in args.only.split(","):
            eg_args, sp_job = JOBS[name]
            print(f"== {name}", flush=True)
            cold, warm, last = egjax_runs(name, eg_args, tmp, args.repeat)
            sp = scipy_runs(sp_job, args.repeat)
            mbm = None
            if name in ("demo", "cgr", "map", "sweep"):
                mbm = scipy_runs(sp_job, 1, mode_by_mode=True, voltages=args.mode_voltages if name == "map" else None)
            d = {
                "egjax_cold_s": best(cold), "egjax_warm_s": best(warm),
                "egjax_cold_compile_s": best(cold, "compile_s"), "egjax_run_s": best(warm, "run_s"),
                "scipy_s": best(sp), "scipy_mode_by_mode_s": best(mbm) if mbm else None,
                "scipy_mode_by_mode_scaled": bool(mbm and mbm[0]["scaled"]),
                "runs": {"egjax_cold": cold, "egjax_warm": warm, "scipy": sp, "scipy_mode_by_mode": mbm},
            }
            if name == "map":
                d["max_rel_disagreement"], d["same_statuses"] = map_agreement(last, sp[0]["out"])
            for group in (sp, mbm or []):
                for run in group:
                    run.pop("out", None)
            d["cold_vs_scipy"] = d["scipy_s"] / d["egjax_cold_s"]
            d["warm_vs_scipy"] = d["scipy_s"] / d["egjax_warm_s"]
            if d["egjax_run_s"]:
                d["after_compilation_vs_scipy"] = d["scipy_s"] / d["egjax_run_s"]
            res["jobs"][name] = d
            print(json.dumps({k: v for k, v in d.items() if k != "runs"}), flush=True)
            with open(jpath, "w") as f:
                json.dump(res, f, indent=1)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    plot(res, os.path.join(RESULTS, "latency.png"))


if __name__ == "__main__":
    main()
