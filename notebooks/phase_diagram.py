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
ds = egjax.sweep(config, progress=not SMALL)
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
# ## Plot (skipped in the small run)

# %%
if not SMALL:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ds.ratio.where(ds.status == 0).plot(x="V", y="m", ax=ax)
    ax.step(ds.V, ds.m_cr, "r-", where="mid", label="m_cr")
    ax.legend()
    fig.savefig("phase_diagram.png", dpi=110)

# %% [markdown]
# ## The consistent model where it bifurcates: thick shells under strong area growth

# %%
sc = egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=20.0, convention="consistent")
sol = egjax.critical_ratios(sc, modes=[6, 8] if SMALL else list(range(2, 13)))
print("consistent model, Ro = 2, Gv = 0.2:", float(sol.extreme.ratio[0]), "at m =", int(sol.extreme.m[0]))
