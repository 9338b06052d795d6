"""Points per second of a sweep: in process against a dask LocalCluster of 2 workers, and the
scheduler's overhead per task, to project the scaling to N nodes.

    python benchmarks/bench_distributed.py [--points 40] [--out benchmarks/results/distributed.json]

Each configuration runs twice on the same store path (the first run fills the program cache and
is reported as `cold`; the second, on a fresh store, as `warm`). The projection: with T the time
of one task on one worker (warm; 2 x the 2-worker time per task), o the scheduler's overhead per
task (measured with 200 no-op tasks)
and W workers in all, a sweep of n tasks takes about n (T + o) / W + T_compile, so the speed-up
over one worker is W T / (T + o) as long as n >> W.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import tempfile
import time


def _config(path, n):
    V = [round(0.1 * i / n, 6) for i in range(n)]  # below the pull-in voltage of this shell
    return dict(scene=dict(Gv=0.2, Ro=2.0, P=0.0, beta=0.5), grid=dict(V=V, m=list(range(2, 13))),
                output=dict(path=str(path)), solver=dict(rtol=1e-8, chunk=4))


def _noop(x):
    return x


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=40)
    ap.add_argument("--out", default=str(pathlib.Path(__file__).parent / "results" / "distributed.json"))
    a = ap.parse_args()
    import distributed

    from egjax import sweep
    from egjax._distributed import local_cluster, plan_tasks
    from egjax._sweep import load_sweep_config

    work = pathlib.Path(tempfile.mkdtemp())
    os.environ.setdefault("EGJAX_CACHE", str(work / "cache"))
    rows = {}
    n_tasks = len(plan_tasks(load_sweep_config(_config(work / "x.zarr", a.points))))
    for label, run in (("in_process", lambda cfg: sweep(cfg, progress=False)),):
        for phase in ("cold", "warm"):
            p = work / f"{label}_{phase}.zarr"
            t0 = time.perf_counter()
            run(_config(p, a.points))
            rows[f"{label}_{phase}_s"] = time.perf_counter() - t0
    cluster = local_cluster(2)
    client = distributed.Client(cluster)
    try:
        for phase in ("cold", "warm"):
            p = work / f"workers2_{phase}.zarr"
            t0 = time.perf_counter()
            sweep(_config(p, a.points), executor=client, progress=False)
            rows[f"workers2_{phase}_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        futs = client.map(_noop, range(200), pure=False)
        client.gather(futs)
        overhead = (time.perf_counter() - t0) / 200
    finally:
        client.close()
        cluster.close()
    per_task = 2 * rows["workers2_warm_s"] / n_tasks  # one task on one single-threaded worker
    out = dict(points=a.points, modes=11, tasks=n_tasks, **rows,
               points_per_s_in_process=a.points / rows["in_process_warm_s"],
               points_per_s_2_workers=a.points / rows["workers2_warm_s"],
               task_s=per_task, scheduler_overhead_per_task_s=overhead,
               projected_speedup_per_worker=per_task / (per_task + overhead),
               projected_hours_1e5_points_64_workers=1e5 / 4 * (per_task + overhead) / 64 / 3600,
               cores=os.cpu_count())
    pathlib.Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(a.out).write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
