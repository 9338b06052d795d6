# %% [markdown]
# # egjax quickstart
# One scene: its base state, the critical growth ratio per mode, the extreme CGR, a mode shape and a
# gradient. Jupytext percent script: open it as a notebook with `jupytext --to notebook`, or run it
# as a plain script (`python notebooks/quickstart.py`, about two minutes on 2 cores;
# `EGJAX_NB_SMALL=1` runs the small version that CI executes).

# %%
import os

import jax.numpy as jnp
import numpy as np

import egjax

# The paper's Section 5.2 setting, in the paper's convention (docs/conventions.md).
scene = egjax.make_scene(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1, convention="paper")

# %% [markdown]
# ## Base state (Eq. 16-34)

# %%
st = egjax.base_state(scene, gamma=1.2, eta=1.1)
prof = egjax.profile(scene, st, n=5)
print(egjax.status_name(st.result), float(st.lam_i), float(st.lam_o))
print(np.asarray(prof["tau_rr"]))

# %% [markdown]
# ## Critical ratios for modes 2-10 (2-5 small) and two voltages (Eq. 59, 63)

# %%
SMALL = os.environ.get("EGJAX_NB_SMALL", "") == "1"
modes = jnp.arange(2, 6) if SMALL else jnp.arange(2, 11)
sol = egjax.critical_ratios(scene, modes=modes, voltages=jnp.array([0.6, 0.8]))
for i, V in enumerate(np.asarray(sol.voltages)):
    print(f"Vbar={V}: extreme CGR {float(sol.extreme.ratio[i]):.8f} at m={int(sol.extreme.m[i])}")

# %% [markdown]
# ## Mode shape at the critical state of m = 4 (Eq. 60-62)

# %%
eta = float(sol.critical.eta[1, 2])  # Vbar = 0.8, m = 4 (modes start at 2)
ms = egjax.mode_shape(scene, eta, 4)
print("K_uv =", float(ms.K_uv))

# %% [markdown]
# ## Sensitivity of the critical ratio (implicit differentiation)

# %%
out = egjax.sensitivity(4, Jm=20.0, beta=0.1, V=0.8, P=-0.001, Ro=1.1, Gv=0.5, convention="paper")
print(float(out["ratio"]), {k: float(v) for k, v in out["grad"].items()})
