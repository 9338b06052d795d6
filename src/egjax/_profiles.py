"""The base state with its fields through the thickness, as one cached compiled program
(`egjax base`): the state on the branch from the unloaded shell at given growth, or the state of a
prescribed inner stretch with the voltage that holds it."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._base_state import base_state_for_stretch, profile
from ._continuation import base_state
from ._programs import run
from ._scene import Scene

__all__ = ["PROFILE_FIELDS", "PROFILE_POINTS", "base_profile"]

PROFILE_POINTS = 11  # radii from the inner to the outer face, by default
PROFILE_FIELDS = ("R", "lambda", "tau_rr", "tau_tt", "D_R")


def _base_job(scene, gamma, eta, R):
    st = base_state(scene, gamma, eta)
    prof = profile(scene, st, R=R)
    return dict(lam_i=st.lam_i, lam_o=st.lam_o, V=scene.V, result=st.result, **prof)


def _stretch_job(scene, lam_i, gamma, eta, R):
    V, st = base_state_for_stretch(scene, lam_i, gamma, eta)
    sc = eqx.tree_at(lambda s: s.V, scene, jnp.where(jnp.isfinite(V), V, 0.0))
    prof = profile(sc, st, R=R)
    return dict(lam_i=st.lam_i, lam_o=st.lam_o, V=V, result=st.result, **prof)


def base_profile(scene: Scene, gamma: float = 1.0, eta: float = 1.0, *, lambda_i: float | None = None,
                 points: int = PROFILE_POINTS, progress=None) -> dict:
    """The base state at growth (gamma, eta) and its fields at `points` reference radii from R_i
    to R_o, as a cached compiled program (`_programs.py`).

    With `lambda_i`, the state of that inner stretch under the scene's pressure and the Vbar that
    holds it (`base_state_for_stretch`; the scene must be electric, its own V is not used);
    otherwise the state on the branch from the unloaded shell (`base_state`).

    **Returns:** a dict of NumPy values: `lam_i`, `lam_o`, `V`, `result` (a status code) and the
    profile `R`, `lambda`, `tau_rr`, `tau_tt`, `D_R` (Eq. 28, 34), among others.
    """
    R = jnp.linspace(1.0, float(scene.Ro), points)
    if lambda_i is None:
        out = run("base", _base_job, scene, jnp.asarray(gamma), jnp.asarray(eta), R, progress=progress)
    else:
        out = run("base_for_stretch", _stretch_job, scene, jnp.asarray(lambda_i), jnp.asarray(gamma), jnp.asarray(eta),
                  R, progress=progress)
    return {k: np.asarray(v) for k, v in out.items()}
