"""Fig. Perturbation-1 a map in the paper's convention: 20 voltages x modes 2-20 = 380 critical solves.

egjax (after compilation; compile time reported separately) against the NumPy/SciPy baseline of
`scipy_baseline.py` (same method, same grid, same tolerance), both in this run on this machine.
The baseline is slow, so by default it runs on a subset of the voltages and its time per critical
solve is scaled to 380 (`--full` runs all of them). Prints and writes results/cgr_map.json.

    python benchmarks/bench_cgr_map.py [--full] [--rtol 1e-8]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

import egjax
from egjax import _api

from scipy_baseline import Baseline  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--full", action="store_true")
ap.add_argument("--rtol", type=float, default=1e-8)
ap.add_argument("--subset", type=int, default=3, help="baseline voltages (evenly spaced) unless --full")
args = ap.parse_args()

Gv, Ro, P, Jm, beta = 0.5, 1.1, -0.001, 20.0, 0.1
Vs = jnp.linspace(0.05, 1.0, 20)
modes = jnp.arange(2, 21)
eta_max = 20.0
scene = egjax.make_scene(Ro=Ro, P=P, V=0.5, Gv=Gv, Jm=Jm, beta=beta, convention="paper")
method = egjax.OuterRiccati(rtol=args.rtol)
batch = 1 if jax.default_backend() == "cpu" else None
call = (scene, modes, Vs, method, 48, eta_max, 4, args.rtol / 10, batch)

t0 = time.perf_counter()
compiled = _api._solve.lower(*call).compile()
t1 = time.perf_counter()
sol = jax.block_until_ready(compiled(*call))
t2 = time.perf_counter()
runs = []
for _ in range(3):
    s = time.perf_counter()
    jax.block_until_ready(compiled(*call))
    runs.append(time.perf_counter() - s)
t_egjax = min(runs)
ratio = np.asarray(sol.critical.ratio)

etas = np.array(egjax.path_eta(scene, 1.0 + (eta_max / float(egjax.path_gamma(scene, eta_max)) - 1.0)
                                 * np.linspace(0, 1, 48)))
etas[0] = 1.0
base = Baseline(Ro, P, Gv, Jm, beta, rtol=args.rtol)
idx = list(range(20)) if args.full else [int(round(i)) for i in np.linspace(3, 19, args.subset)]
t3 = time.perf_counter()
ref = {}
for i in idx:
    for j, m in enumerate(np.asarray(modes)):
        ref[(i, j)] = base.critical(float(Vs[i]), int(m), etas)
t_base = time.perf_counter() - t3
n_base = len(ref)
diff = [abs(ref[k] - ratio[k]) / abs(ref[k]) for k in ref if np.isfinite(ref[k]) and np.isfinite(ratio[k])]
agree_nan = all(np.isfinite(ref[k]) == np.isfinite(ratio[k]) for k in ref)
per_solve_base = t_base / n_base
result = {
    "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, jax {jax.__version__} "
               f"on {jax.devices()[0]}",
    "rtol": args.rtol,
    "egjax_compile_s": t1 - t0,
    "egjax_first_run_s": t2 - t1,
    "egjax_run_s_380": t_egjax,
    "baseline_solves": n_base,
    "baseline_s": t_base,
    "baseline_s_per_solve": per_solve_base,
    "baseline_s_380_estimated": per_solve_base * 380,
    "speedup": per_solve_base * 380 / t_egjax,
    "max_rel_disagreement": max(diff) if diff else None,
    "same_statuses": agree_nan,
    "egjax_status_counts": {egjax.status_name(k): int(v) for k, v in zip(*np.unique(np.asarray(sol.critical.result),
                                                                               return_counts=True))},
}
print(json.dumps(result, indent=2))
os.makedirs(os.path.join(os.path.dirname(__file__), "results"), exist_ok=True)
with open(os.path.join(os.path.dirname(__file__), "results", "cgr_map.json"), "w") as f:
    json.dump(result, f, indent=2)
