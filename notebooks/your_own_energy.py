# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Your own energy, end to end
# An energy in a few lines, and egjax derives everything else by automatic differentiation: the
# base state, the moduli, the critical growth ratio, and its gradient in the energy's own
# parameter. Here a Yeoh-type material W = (I1 - 3)/2 + c2 (I1 - 3)^2 on a thick shell under
# strong area growth (Ro = 2, Gv = 0.2, no field), compared with neo-Hookean and Mooney-Rivlin.
# `EGJAX_NB_SMALL=1` runs a small version (what the tests execute).

# %%
import os

import equinox as eqx
import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt
import numpy as np

import egjax

SMALL = os.environ.get("EGJAX_NB_SMALL", "") == "1"
modes = [6, 8] if SMALL else list(range(4, 25))

# %% [markdown]
# ## The energy: a plain function of the invariants

# %%
yeoh = egjax.energy_from_function(lambda I1, I2, c2: 0.5 * (I1 - 3.0) + c2 * (I1 - 3.0) ** 2, c2=0.05)
common = dict(Ro=2.0, P=0.0, V=0.0, Gv=0.2)
scenes = {"neo-Hookean": egjax.Scene(**common, material=egjax.NeoHookean()),
          "Yeoh c2 = 0.05": egjax.Scene(**common, material=yeoh),
          "Mooney-Rivlin c2 = 0.2": egjax.Scene(**common, material=egjax.MooneyRivlin(0.2))}

# %% [markdown]
# ## Its base state: the pressure-stretch curve of the grown shell (Eq. 27)

# %%
lam = jnp.linspace(1.0, 2.5, 31 if SMALL else 121)
fig, ax = plt.subplots(figsize=(5, 3.2))
for name, sc in scenes.items():
    P = jax.vmap(egjax.pressure_voltage, in_axes=(None, 0, None, None))(sc, lam, 1.2, 1.1)
    print(f"{name:>24}: Pbar = {float(egjax.pressure_voltage(sc, 1.5, 1.2, 1.1)):.10f} at lambda_i = 1.5")
    ax.plot(lam, P, label=name)
ax.set_xlabel("lambda_i")
ax.set_ylabel("Pbar (gamma = 1.2, eta = 1.1)")
ax.legend()
plt.show()

# %% [markdown]
# ## Its critical growth: ratio per mode and the extreme CGR (Eq. 59, 63)

# %%
fig, ax = plt.subplots(figsize=(5, 3.2))
for name, sc in scenes.items():
    sol = egjax.critical_ratios(sc, modes)
    print(f"{name:>24}: extreme CGR {float(sol.extreme.ratio[0]):.8f} at m = {int(sol.extreme.m[0])}")
    ax.plot(modes, np.asarray(sol.critical.ratio[0]), "o-", label=name)
ax.set_xlabel("mode m")
ax.set_ylabel("critical eta/gamma")
ax.legend()
plt.show()

# %% [markdown]
# ## Its gradient: d(critical ratio)/d c2 by the implicit function theorem

# %%
m = 8


def ratio_of_c2(c2):
    material = eqx.tree_at(lambda mat: mat.params["c2"], yeoh, c2)
    return egjax.critical_ratio(egjax.Scene(**common, material=material), m)[0]


c2 = jnp.asarray(0.05)
g = jax.jacfwd(ratio_of_c2)(c2)
h = 1e-4
fd = (ratio_of_c2(c2 + h) - ratio_of_c2(c2 - h)) / (2 * h)
print(f"d ratio / d c2 at m = {m}: {float(g):.8f} (central difference {float(fd):.8f})")
assert abs(float(g) - float(fd)) <= 1e-6 * max(1.0, abs(float(fd)))  # the implicit derivative is the derivative
