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
# # Load paths: external-pressure buckling, pull-in against wrinkling, a shell held by a voltage
# `egjax.critical_loads` traces the branch of a shell at fixed growth along the voltage or the
# pressure (through folds) and finds where each mode first wrinkles. Three classic questions:
# the buckling pressure of a shell under external pressure against its thickness, a grown
# dielectric shell's pull-in against its wrinkling, and the critical voltage of a grown shell (the
# inverse of the CGR curves). Jupytext percent script; `EGJAX_NB_SMALL=1` runs a small version.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

import egjax

SMALL = os.environ.get("EGJAX_NB_SMALL", "") == "1"

# %% [markdown]
# ## 1. External pressure: the first critical pressure and its mode against the thickness
# A neo-Hookean shell without field, ungrown, under external pressure (Pbar < 0, a negative
# `load_max`). For a thin shell the classical value is 4 mu (h/R)^2 (h the thickness, R the
# mid-surface radius); the exact thick-shell problem departs from it in proportion to h/R, and the
# mode number falls as the shell thickens.

# %%
radii = [1.02, 1.05, 1.1] if SMALL else [1.01, 1.02, 1.05, 1.1, 1.2, 1.5, 2.0]
rows = []
for Ro in radii:
    h, R = Ro - 1.0, (1.0 + Ro) / 2.0
    classical = 4.0 * (h / R) ** 2
    path = egjax.critical_loads(egjax.make_scene(Ro=Ro, V=0.0, Jm=None), "P", range(2, 41), load_max=-4.0 * classical)
    first = path.first  # the first event along the path: the lowest critical pressure
    rows.append((h / R, first["m"], -first["load"], -first["load"] / classical))
    print(f"Ro = {Ro:g}: h/R = {h / R:.4f}, first wrinkling m = {first['m']} at Pbar = {first['load']:.8f} "
          f"= {-first['load'] / classical:.6f} x 4 (h/R)^2")
hR, m_cr, P_cr, ratio = map(np.array, zip(*rows, strict=True))

fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
a.plot(hR, ratio, "o-", label="egjax, thick shell")
a.axhline(1.0, color="k", ls=":", label="classical 4 mu (h/R)^2")
a.set_xlabel("h/R")
a.set_ylabel("critical |Pbar| / 4 (h/R)^2")
a.set_ylim(bottom=0.95)
a.legend()
b.plot(hR, m_cr, "s-")
b.set_xlabel("h/R")
b.set_ylabel("critical mode m")
fig.suptitle(f"egjax {egjax.__version__}: neo-Hookean shell, no field, eta = gamma = 1, external pressure")
fig.tight_layout()
plt.show()

# %% [markdown]
# ## 2. A thick dielectric balloon: pull-in against wrinkling along the voltage
# The default scene's shell (Ro = 2, Gent J_m = 20, beta = 0.5), ungrown and unpressurised,
# charged from V = 0. The traced branch passes the pull-in fold and snaps back before Gent
# locking; mode 2 wrinkles just before pull-in, the others on the unstable branch after it or
# beyond the snap-back, and `events` puts them in order.

# %%
scene0 = egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=0.0)
path = egjax.critical_loads(scene0, "V", range(2, 13))
for e in path.events:
    what = f"wrinkling m = {e['m']}" if e["kind"] == "wrinkling" else e["kind"]
    print(f"  {what:<16} Vbar = {e['load']:.8f} lambda_i = {e['lam_i']:.6f}")
print(f"first event: {path.first['kind']}" + (f" m = {path.first['m']}" if "m" in path.first else "")
      + f" at Vbar = {path.first['load']:.8f}")
br = egjax.branch(scene0, "V")
n = int(br["n"])

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(br["lam_i"][:n], br["mu"][:n], "k-", lw=1, label="base branch")
ax.plot([f["lam_i"] for f in path.folds], [f["load"] for f in path.folds], "kv", ms=8, label="folds")
ok = [r for r in path.results if r["status"] == "ok"]
sc = ax.scatter([r["lam_i"] for r in ok], [r["load"] for r in ok], c=[r["m"] for r in ok], cmap="viridis", zorder=3)
fig.colorbar(sc, label="mode m")
ax.set_xlim(1.0, 4.0)
ax.set_xlabel("lambda_i")
ax.set_ylabel("Vbar")
ax.set_title(f"egjax {egjax.__version__}: Ro = 2, Gent J_m = 20, beta = 0.5, ungrown; folds and wrinkling",
             fontsize=8)
ax.legend()
plt.show()

# %% [markdown]
# ## 3. A grown shell: the critical voltage against eta
# Grown along its path (Gv = 0.2) to eta below its critical growth at V = 0 (1.563, m = 8), the
# shell starts stable; charging it at that fixed growth makes it wrinkle at the first critical
# voltage: the inverse of the CGR curve eta_cr(V). For this shell the voltage brings wrinkling
# on (at larger eta, less voltage). Check: the growth search at that voltage finds the same growth.

# %%
etas = [1.45, 1.55] if SMALL else [1.3, 1.35, 1.4, 1.45, 1.5, 1.55]
Vcr = []
for eta in etas:
    path = egjax.critical_loads(scene0, "V", range(2, 21), gamma=float(egjax.path_gamma(scene0, eta)), eta=eta)
    assert path.stats["start"]["past"] == []  # stable at V = 0
    first = next(e for e in path.events if e["kind"] == "wrinkling")
    Vcr.append((first["load"], first["m"]))
    print(f"eta = {eta:g}: first critical Vbar = {first['load']:.8f} (m = {first['m']})")
V0, m0 = Vcr[-1]
cgr = egjax.critical_ratios(egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=V0), [m0])
print(f"check: the growth search at Vbar = {V0:.8f} finds m = {m0} at eta = {float(cgr.critical.eta[0, 0]):.8f}")

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(etas, [v for v, _ in Vcr], "o-")
for x, (v, m) in zip(etas, Vcr, strict=True):
    ax.annotate(f"m={m}", (x, v), textcoords="offset points", xytext=(4, 4), fontsize=8)
ax.set_xlabel("eta (growth path Gv = 0.2)")
ax.set_ylabel("first critical Vbar")
ax.set_title(f"egjax {egjax.__version__}: Ro = 2, Gent J_m = 20, beta = 0.5, consistent convention", fontsize=9)
plt.show()
