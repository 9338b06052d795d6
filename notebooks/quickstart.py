# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # egjax quickstart
# One scene: its base state through the thickness, the base-state branch along the voltage with
# its pull-in fold, the critical growth ratio per mode and the extreme CGR, a mode shape and a
# gradient. Open `quickstart.ipynb` in Jupyter (`pip install -e ".[notebooks]"`, `jupyter lab`), or
# run this paired script with `python notebooks/quickstart.py`; `EGJAX_NB_SMALL=1` runs the small
# version that the tests execute.

# %%
import os

import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import egjax

SMALL = os.environ.get("EGJAX_NB_SMALL", "") == "1"
# The paper's Section 5.2 setting, in the paper's convention (see the Conventions page).
scene = egjax.make_scene(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1, convention="paper")

# %% [markdown]
# ## Base state (Eq. 16-34)
# `base_state` follows the branch from the unloaded shell to (gamma, eta); `profile` gives the
# fields through the thickness. The radial stress meets the inner pressure and the traction-free
# outer face (Eq. 27-28).

# %%
st = egjax.base_state(scene, gamma=1.2, eta=1.1)
prof = egjax.profile(scene, st, n=41)
print(egjax.status_name(st.result), "lambda_i =", float(st.lam_i), "lambda_o =", float(st.lam_o))
fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
ax[0].plot(prof["R"], prof["tau_rr"], label="tau_rr")
ax[0].plot(prof["R"], prof["tau_tt"], label="tau_tt")
ax[0].set_xlabel("R (reference radius, R_i = 1)")
ax[0].set_ylabel("Cauchy stress / mu")
ax[0].legend()
ax[1].plot(prof["R"], prof["lambda"])
ax[1].set_xlabel("R")
ax[1].set_ylabel("hoop stretch lambda = r/R")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## The base-state branch along the voltage, and its pull-in fold
# `branch` traces the branch by pseudo-arclength in (lambda_i, Vbar), through folds;
# `limit_points` locates them. Beyond the first fold there is no equilibrium on the branch from
# the unloaded shell under voltage control (`no_equilibrium`). The scene is built at V = 0 with its
# dielectric (`beta=0.5`): the branch starts from the unloaded shell and the voltage is its
# parameter. (A scene without electric parameters at V = 0 is mechanical and has no such branch.)

# %%
sc_v = egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.5, Jm=None, beta=0.5)  # neo-Hookean, consistent
br = egjax.branch(sc_v, along="V")
folds = egjax.limit_points(sc_v, along="V")
n = int(br["n"])
pull_in = folds[0]
print(f"pull-in fold: Vbar = {pull_in['V']:.10f} at lambda_i = {pull_in['lambda_i']:.10f} ({pull_in['status']})")
assert abs(br["mu"][:n].max() - pull_in["V"]) < 1e-3  # the traced branch turns at the located fold
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(br["lam_i"][:n], br["mu"][:n], "-", label="branch from the unloaded shell")
for f in folds:
    ax.plot(f["lambda_i"], f["V"], "ro", label=f"fold: Vbar = {f['V']:.5f}")
ax.set_xlabel("inner stretch lambda_i")
ax.set_ylabel("Vbar")
ax.set_title("neo-Hookean Ro = 2, beta = 0.5, Pbar = 0, ungrown")
ax.legend()
plt.show()

# %% [markdown]
# ## Critical ratios per mode and the extreme CGR (Eq. 59, 63)

# %%
modes = jnp.arange(2, 7) if SMALL else jnp.arange(2, 13)
sol = egjax.critical_ratios(scene, modes=modes, voltages=jnp.array([0.6, 0.8]))
fig, ax = plt.subplots(figsize=(5, 3.2))
for i, V in enumerate(np.asarray(sol.voltages)):
    r, m_cr = float(sol.extreme.ratio[i]), int(sol.extreme.m[i])
    print(f"Vbar={V}: extreme CGR {r:.8f} at m={m_cr}")
    line, = ax.plot(np.asarray(modes), np.asarray(sol.critical.ratio[i]), "o-", label=f"Vbar = {V}")
    ax.plot(m_cr, r, "*", ms=14, color=line.get_color())
ax.set_xlabel("mode m")
ax.set_ylabel("critical eta/gamma")
ax.set_title("star: m_cr (max over m, Gv < 1)")
ax.legend()
plt.show()

# %% [markdown]
# ## Mode shape at the critical state of m = 4 (Eq. 60-62)

# %%
eta = float(sol.critical.eta[1, 2])  # Vbar = 0.8, m = 4 (modes start at 2)
ms = egjax.mode_shape(scene, eta, 4)
print("K_uv =", float(ms.K_uv))
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(ms.R, ms.U, label="U (radial)")
ax.plot(ms.R, ms.V, label="V (hoop)")
ax.set_xlabel("R")
ax.set_ylabel("incremental displacement")
ax.set_title("mode m = 4 through the thickness (max |U| = 1)")
ax.legend()
plt.show()

# %% [markdown]
# ## Sensitivity of the critical ratio (implicit differentiation)

# %%
out = egjax.sensitivity(4, Jm=20.0, beta=0.1, V=0.8, P=-0.001, Ro=1.1, Gv=0.5, convention="paper")
print(float(out["ratio"]), {k: float(v) for k, v in out["grad"].items()})
