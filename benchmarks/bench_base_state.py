"""Time of one base-state solve (continuation from the unloaded shell) and of a vmapped batch of
1000, after compilation, reported with the hardware.  python benchmarks/bench_base_state.py"""

import json
import os
import platform
import time

import equinox as eqx
import jax
import jax.numpy as jnp

import egjax

scene = egjax.make_scene(Ro=1.5, Jm=20.0, V=0.1, P=0.02, alpha=0.1, beta=0.4)
one = jax.jit(lambda s, g, e: egjax.base_state(s, g, e).lam_i)
batch = jax.jit(jax.vmap(lambda V, g, e: egjax.base_state(eqx.tree_at(lambda s: s.V, scene, V), g, e).lam_i))
Vs = jnp.linspace(0.0, 0.15, 1000)
gs = jnp.linspace(1.0, 1.3, 1000)
es = jnp.linspace(1.0, 1.2, 1000)


def best(f, *a, n=5):
    jax.block_until_ready(f(*a))
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        jax.block_until_ready(f(*a))
        ts.append(time.perf_counter() - t)
    return min(ts)


t1 = best(one, scene, 1.2, 1.1)
tb = best(batch, Vs, gs, es)
out = {"machine": f"{platform.machine()}, {os.cpu_count()} cores, {jax.devices()[0]}", "single_s": t1,
       "batch_1000_s": tb, "batch_per_state_s": tb / 1000, "single_over_batch_per_state": t1 / (tb / 1000)}
print(json.dumps(out, indent=2))
os.makedirs(os.path.join(os.path.dirname(__file__), "results"), exist_ok=True)
with open(os.path.join(os.path.dirname(__file__), "results", "base_state.json"), "w") as f:
    json.dump(out, f, indent=2)
