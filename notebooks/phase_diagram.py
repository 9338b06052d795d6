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
# # Phase diagrams: a (Vbar, m) map and the extreme CGR, from a sweep
# A sweep (the same engine as `egjax sweep CONFIG.toml`) over voltages and modes, read back as an
# `xarray.Dataset`; the stepped m_cr curve of Fig. Perturbation-1, and the consistent model where
# it bifurcates. Jupytext percent script; `EGJAX_NB_SMALL=1` runs a small version (what CI runs).

# %%
import os
import tempfile

import numpy as np

import egjax

SMALL = os.environ.get("EGJAX_NB_SMALL", "") == "1"
out = tempfile.mkdtemp()
config = {
    "scene": dict(Gv=0.5, P=-0.001, beta=0.1, Jm=20.0, Ro=1.1, convention="paper"),
    "grid": dict(V=[0.6, 0.8] if SMALL else [round(v, 3) for v in np.linspace(0.2, 1.0, 9)],
                 m=[3, 4, 5] if SMALL else list(range(2, 15))),
    "solver": dict(chunk=2 if SMALL else 8, rtol=1e-8),
    "output": dict(path=os.path.join(out, "phase.nc")),
}
ds = egjax.sweep(config, progress=False)  # no progress bars in the notebook's outputs
print(ds)

# %% [markdown]
# ## The stepped extreme curve: m_cr and the extreme CGR per voltage (Eq. 63)

# %%
for V in ds.V.values:
    e = ds.sel(V=V)
    print(f"Vbar = {V:.3f}: extreme CGR {float(e.extreme_ratio):.6f} at m_cr = {int(e.m_cr)} "
          f"(gap to runner-up {float(e.gap):.1e}, status {egjax.status_name(int(e.extreme_status))})")
best = ds.ratio.max("m")
assert np.allclose(best.values, ds.extreme_ratio.values, rtol=1e-12)  # Gv < 1: the max over m

# %% [markdown]
# ## The (Vbar, m) map with the stepped m_cr curve (Fig. Perturbation-1a)

# %%
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 4))
ds.ratio.where(ds.status == 0).plot(x="V", y="m", ax=ax, cbar_kwargs=dict(label="critical eta/gamma"))
ax.step(ds.V, ds.m_cr.where(ds.extreme_status == 0), "r-", where="mid", lw=2, label="m_cr")
ax.set_xlabel("Vbar (paper convention)")
ax.legend()
plt.show()

# %% [markdown]
# ## The consistent model where it bifurcates: thick shells under strong area growth

# %%
sc = egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=20.0, convention="consistent")
modes = [6, 7, 8, 9] if SMALL else list(range(2, 13))
sol = egjax.critical_ratios(sc, modes=modes)
print("consistent model, Ro = 2, Gv = 0.2:", float(sol.extreme.ratio[0]), "at m =", int(sol.extreme.m[0]))
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(modes, np.asarray(sol.critical.ratio[0]), "o-")
ax.plot(int(sol.extreme.m[0]), float(sol.extreme.ratio[0]), "r*", ms=14, label="m_cr")
ax.set_xlabel("mode m")
ax.set_ylabel("critical eta/gamma")
ax.set_title("consistent model, Ro = 2, Gv = 0.2, no field")
ax.legend()
plt.show()
