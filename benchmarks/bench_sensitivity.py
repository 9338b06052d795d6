"""Cost of one gradient (all six parameters, implicit rule) relative to one forward critical solve,
after compilation.  python benchmarks/bench_sensitivity.py"""

import json
import os
import time

import jax
import jax.numpy as jnp

import egjax
from egjax._sensitivity import _scene_from

fixed = dict(convention="paper")
x = {k: jnp.asarray(v, jnp.float64) for k, v in dict(Gv=0.5, Jm=20.0, alpha=0.0, beta=0.1, V=0.8, P=-0.001,
                                                     Ro=1.1).items()}
fwd = jax.jit(lambda x: egjax.critical_ratio(_scene_from(x, fixed), 4)[0])
# Derivatives with respect to all seven scene parameters (the six of the issue and Gv).
jac = jax.jit(jax.jacfwd(lambda x: egjax.critical_ratio(_scene_from(x, fixed), 4)[0]))
p6 = x


def best(f, a, n=5):
    jax.block_until_ready(f(a))
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        jax.block_until_ready(f(a))
        ts.append(time.perf_counter() - t)
    return min(ts)


tf, tg = best(fwd, x), best(jac, p6)
out = {"device": str(jax.devices()[0]), "forward_s": tf, "gradient_6_s": tg, "ratio": tg / tf}
print(json.dumps(out, indent=2))
with open(os.path.join(os.path.dirname(__file__), "results", "sensitivity.json"), "w") as f:
    json.dump(out, f, indent=2)
