"""Per-lane cost curve: one residual evaluation (a Riccati solve through the thickness) for N
independent base states at once, after compilation, per state.

    python benchmarks/bench_lanes.py [--quick]

For N = 1 ... 1024 base states of the Fig. Perturbation-1a scene (paper convention, Gv = 0.5,
Vbar = 0.8, eta from 1.5 to 3.5), lanes of one mode (m = 8) and of 19 modes (m = 2-20), rtol 1e-8:

- `OuterRiccati` (the reference): `residual` vmapped over the states (each its own Diffrax solve,
  the moduli from `jax.hessian` of the energy in every Runge-Kutta stage);
- `TabulatedRiccati`: the states' Stroh tables (17 Chebyshev nodes in ln r) and one Diffrax solve
  of the symmetric impedance of all states and modes (`residual_batch`), and the table alone.

Prints one JSON line and writes benchmarks/results/lanes.json (best of 3 per cell; the machine,
JAX version and the egjax version with it).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import egjax

HERE = os.path.dirname(os.path.abspath(__file__))
QUICK = "--quick" in sys.argv
LANES = (1, 4, 16, 64) if QUICK else (1, 4, 16, 64, 256, 1024)


def best(f, *args, repeat=3):
    jax.block_until_ready(f(*args))
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t)
    return min(ts)


def main():
    sc = egjax.make_scene(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1, convention="paper")
    etas = np.linspace(1.5, 3.5, 64)
    states = [egjax.base_state(sc, float(egjax.path_gamma(sc, e)), float(e)) for e in etas]
    pool = jax.tree.map(lambda *x: jnp.stack(x), *states)
    ref = egjax.OuterRiccati(rtol=1e-8)
    tab = egjax.TabulatedRiccati(rtol=1e-8)
    rows = []
    for modes in (np.array([8.0]), np.arange(2.0, 21.0)):
        M = modes.size
        for N in LANES:
            idx = np.arange(N) % len(etas)
            st = jax.tree.map(lambda a, idx=idx: a[idx], pool)
            scenes = jax.tree.map(lambda a, N=N: jnp.broadcast_to(jnp.asarray(a), (N,) + jnp.shape(a)), sc)
            m = jnp.broadcast_to(jnp.asarray(modes), (N, M))
            act = jnp.ones((N, M), bool)
            mm = jnp.asarray(modes)
            f_ref = jax.jit(lambda s, t, mm=mm: jax.vmap(lambda a, b: ref.residual(a, b, mm).value)(s, t))
            f_tab = jax.jit(lambda s, t, m=m, act=act: tab.residual_batch(s, t, m, act).value)
            f_table = jax.jit(lambda s, t: jax.vmap(tab.table)(s, t).coef)
            t_ref, t_tab, t_table = best(f_ref, scenes, st), best(f_tab, scenes, st), best(f_table, scenes, st)
            v_ref, v_tab = np.asarray(f_ref(scenes, st)), np.asarray(f_tab(scenes, st))
            rows.append(dict(modes=M, lanes=N, outer_riccati_us=1e6 * t_ref / N, tabulated_us=1e6 * t_tab / N,
                             table_us=1e6 * t_table / N, max_rel_diff=float(np.max(np.abs(v_tab / v_ref - 1)))))
            print(json.dumps(rows[-1]), flush=True)
    out = dict(egjax=egjax.__version__, jax=jax.__version__, machine=platform.machine(), cores=os.cpu_count(),
               scene="paper convention, Ro 1.1, P -0.001, J_m 20, beta 0.1, Gv 0.5, Vbar 0.8, eta 1.5-3.5, rtol 1e-8",
               rows=rows)
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "lanes.json"), "w") as fh:
        json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
