"""Where a job's compilation goes, program by program: the kernels of the growth-path search.

For each job's scene structure (`jobs.py`: the demo's Section 5.2 table, one `egjax cgr` point,
the Fig. Perturbation-1a map, the default scene of `egjax cgr`) this builds every executable the
search needs, in a fresh process without any cache (`EGJAX_CACHE=""`), and measures per kernel:
its primitives (the equations of its jaxpr, nested ones counted), the seconds of its
shape-polymorphic export (tracing and lowering to StableHLO, once per structure) and, for each
lane shape the job uses (point lanes P, bracket lanes B = P x M; a single point uses the bracket
lanes only), of lowering the exported call and of XLA's compilation: as `_programs` builds them,
one after another on one thread (the search builds them side by side: `_kernels.Kernels.build`).

    python benchmarks/bench_programs.py [--only demo,cgr]     # -> results/programs.json

The numbers before the kernels (one fused search program per job) are in benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")

CHILD = r'''
import json, os, sys, time
os.environ["EGJAX_CACHE"] = ""
import jax, jax.numpy as jnp, numpy as np
import egjax
from egjax import _api, _kernels, _programs
from egjax._continuation import Path
from egjax._settings import SolverSettings

job = json.loads(sys.argv[1])
scenes = [egjax.make_scene(**p) for p in job["points"]]
modes = np.asarray(job["modes"])
method = SolverSettings(rtol=job.get("rtol", 1e-10)).impedance_method(scenes)
mp, act = _api._pad_modes(modes)
P = _api._point_bucket(min(len(scenes), _api.MAX_BATCH))
M = int(mp.shape[0])
share = job.get("share", False)
sc = jax.tree.map(lambda *x: jnp.stack(x), *([_api.canonical_scene(scenes[0], share)] * P))
host = jax.tree.map(np.asarray, sc)
path = Path(gamma_t=np.ones(()), eta_t=np.ones(()), on_path=True, quadrature=method.quadrature)
k = _kernels.Kernels(method, sc, host, path, 1e-11, M, min(len(scenes), _api.MAX_BATCH) * len(modes))
B = k.B


def count(jaxpr):
    n = 0
    for e in jaxpr.eqns:
        n += 1
        for p in e.params.values():
            for q in (p if isinstance(p, (tuple, list)) else [p]):
                if isinstance(q, jax.extend.core.ClosedJaxpr):
                    n += count(q.jaxpr)
                elif isinstance(q, jax.extend.core.Jaxpr):
                    n += count(q)
    return n


def args_for(name, L, M_):
    st, tr = _kernels._blank_lanes(L)
    scenes_l = k._lanes(np.zeros(L, np.int64)) if L != P or k.single else sc
    prep = method.prepared_like(scenes_l, L) if k.tabulated else {}
    ones = np.ones(L, bool)
    if name == "base_step":
        return _kernels._step_job, (scenes_l, path, tr, np.ones(L), ones)
    if name == "stroh_tables":
        return _kernels._tables_job, (method, scenes_l, st, ones)
    return _kernels._residual_job, (method, np.asarray(1e-11), scenes_l, st, prep, np.ones((L, M_)),
                                    np.ones((L, M_), bool), np.asarray(True), tuple(_kernels._blank_root(L)),
                                    np.ones(L), ones)


shapes = {"base_step": [B] + ([] if k.single else [P]), "stroh_tables": [B] + ([] if k.single else [P]),
          "residual": [(B, 1)] + ([] if k.single else [(P, M)])}
if not k.tabulated:
    shapes.pop("stroh_tables")
POLY = {"base_step": _kernels._STEP_POLY, "stroh_tables": _kernels._TABLES_POLY, "residual": _kernels._RESIDUAL_POLY}
rows = []
for name, lanes in shapes.items():
    L0, M0 = (lanes[0], 1) if isinstance(lanes[0], int) else lanes[0]
    fn, a = args_for(name, L0, M0)
    leaves, tree = jax.tree.flatten(a)
    leaves = [_programs._canonical(x) for x in leaves]
    flat = lambda *l, tree=tree, fn=fn: fn(*jax.tree.unflatten(tree, l))
    # as `_programs` builds it: one shape-polymorphic export (trace and lowering), then per shape
    # the exported call's lowering and XLA's compilation
    specs = _programs._symbolic(POLY[name], a, [[_programs._canonical(x) for x in jax.tree.leaves(v)] for v in a])
    t0 = time.perf_counter()
    exported = jax.export.export(jax.jit(flat))(*specs)
    t1 = time.perf_counter()
    jp = jax.make_jaxpr(flat)(*leaves)
    row = dict(program=name, primitives=count(jp.jaxpr), export_s=t1 - t0, executables=[])
    for lane in lanes:
        L_, M_ = (lane, 1) if isinstance(lane, int) else lane
        fn, a = args_for(name, L_, M_)
        leaves_c = [_programs._canonical(y) for y in jax.tree.leaves(a)]
        concrete = [jax.ShapeDtypeStruct(np.shape(x), x.dtype) for x in leaves_c]
        t1 = time.perf_counter()
        low = jax.jit(exported.call).lower(*concrete)
        t2 = time.perf_counter()
        low.compile(compiler_options=_programs.cpu_options(name, [(np.shape(x), x.dtype) for x in leaves_c]))
        t3 = time.perf_counter()
        row["executables"].append(dict(lanes=L_, modes=M_, lower_s=t2 - t1, xla_s=t3 - t2,
                                       stablehlo_kchars=len(low.as_text()) // 1000))
    rows.append(row)
print(json.dumps(dict(job=job["name"], P=P, M=M, B=B, single=k.single, method=type(method).__name__,
                      nodes=getattr(method, "nodes", None), programs=rows)))
'''


def jobs_list():
    sys.path.insert(0, HERE)
    import jobs

    scene = dict(jobs.SCENE, convention="paper")
    out = [
        dict(name="demo", points=[dict(scene, Gv=Gv, V=V) for Gv, V in jobs.PAPER], modes=list(range(2, 13)),
             share=True),
        dict(name="cgr", points=[dict(scene, Gv=jobs.CGR["Gv"], V=jobs.CGR["V"])], modes=jobs.CGR["modes"]),
        dict(name="map", points=[dict(scene, Gv=jobs.MAP["Gv"], V=V) for V in jobs.MAP["V"]], modes=jobs.MAP["modes"],
             rtol=jobs.MAP["rtol"]),
        dict(name="default cgr", points=[dict(Ro=2.0, P=0.0, V=0.1, Gv=0.2, Jm=20.0, beta=0.5)],
             modes=list(range(2, 21))),
    ]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="")
    args = ap.parse_args(argv)
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    results = []
    for job in jobs_list():
        if only and job["name"] not in only:
            continue
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(job)], capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError(p.stderr[-3000:])
        res = json.loads(p.stdout.strip().splitlines()[-1])
        res["process_s"] = time.perf_counter() - t0
        results.append(res)
        print(f"{res['job']}: P = {res['P']}, M = {res['M']}, B = {res['B']}, {res['method']} ({res['nodes']} nodes)")
        for r in res["programs"]:
            ex = ", ".join(f"{e['lanes']}x{e['modes']}: lower {e['lower_s']:.2f} s, XLA {e['xla_s']:.2f} s"
                           for e in r["executables"])
            print(f"  {r['program']:13s} {r['primitives']:6d} primitives, export (trace + lowering) "
                  f"{r['export_s']:.2f} s; {ex}")
    os.makedirs(RESULTS, exist_ok=True)
    if not only:
        with open(os.path.join(RESULTS, "programs.json"), "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
