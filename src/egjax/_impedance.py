"""Surface impedance through the thickness (Eq. 53-54, 58) shared by the methods of `_methods`.

The Riccati equation of Eq. 54 is integrated in t = ln R, where d ln r / dt = J_g / lambda^3 is
regular; the paper's lambda form carries J_g / (lambda (J_g - lambda^3)), singular where
lambda^3 = J_g. With Z the impedance (S = Z U),

    dZ/dt = (J_g / lambda^3) (G21 + G22 Z - Z G11 - Z G12 Z),

and the base-state radial stress tau_rr, which enters G, is integrated alongside,
d tau_rr / dt = (J_g / lambda^3) 2 (tau_tt - tau_rr) (Eq. 26) (`riccati_field`). Here also: the
Stroh matrix at a radius (`stroh_matrix`), the follower-pressure impedance of the inner face
(Eq. 58, `inner_impedance`) and the stiffness scale that sets the pole bound (`stiffness`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._base_state import BaseState, local_state
from ._constitutive import principal_components
from ._scene import Scene
from ._stroh import stroh_at, stroh_blocks, stroh_from_components

__all__ = ["inner_impedance", "riccati_field", "stiffness", "stroh_matrix"]


def stroh_matrix(scene: Scene, state: BaseState, R, tau_rr, kappa):
    """Stroh matrix G at reference radius R (4x4 mechanical or 6x6 electroelastic, stacked over
    the shape of `kappa`), and the local base state."""
    loc = local_state(scene, R, state.lam_i, state.gamma, state.eta, state.c)
    return stroh_at(stroh_from_components(_components(scene, loc), tau_rr), kappa), loc


def _components(scene: Scene, loc):
    """Moduli components of Eq. 57 at a local state (`_constitutive.principal_components`), at the
    displacement the convention chooses (the paper's printed values need D_R = lambda^2 D_r)."""
    a = jnp.stack([loc.a**-2, loc.a, loc.a])
    D = None if scene.electric is None else scene.convention.moduli_displacement(loc.D, loc.lam)
    return principal_components(scene.material, scene.electric, a, D)


def inner_impedance(scene: Scene, kappa) -> Float[Array, "... n n"]:
    """Eq. 58: the incremental follower pressure on the inner face (stacked over kappa)."""
    k = jnp.asarray(kappa, jnp.float64)
    P = scene.P * jnp.ones_like(k)
    Z = jnp.stack([jnp.stack([-2.0 * P, P * k], -1), jnp.stack([P * k, -P], -1)], -2)
    if scene.electric is None:
        return Z
    return jnp.zeros(k.shape + (3, 3)).at[..., :2, :2].set(Z)


def stiffness(scene, state):
    """The largest Stroh coefficient (|C0|, |C1|, |C2| of `_stroh`) at the two faces: the scale
    of the moduli through the shell (the elastic stretch is monotone in R, so the stiffest point
    is a face; near Gent locking the moduli grow like 1/(1 - (I1 - 3)/J_m)^2)."""
    def at(R):
        loc = local_state(scene, R, state.lam_i, state.gamma, state.eta, state.c)
        return jnp.max(jnp.abs(stroh_from_components(_components(scene, loc), jnp.zeros(()))))

    # both faces in one vmapped evaluation: one copy of the moduli in the compiled program, not two
    return jnp.max(jax.vmap(at)(jnp.stack([jnp.ones(()), jnp.asarray(scene.Ro, jnp.float64)])))


def riccati_field(t, y, args):
    """dZ/dt (Eq. 54 in t = ln R) for all modes, and d tau_rr/dt (Eq. 26); modes whose |Z| passed
    `bound` (a pole) or that are not `active` are frozen."""
    scene, state, kappa, bound, active = args
    Z, tau = y
    G, loc = stroh_matrix(scene, state, jnp.exp(t), tau, kappa)
    G11, G12, G21, G22 = stroh_blocks(G)
    dZ = G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z
    frozen = (jnp.max(jnp.abs(Z), axis=(-2, -1)) > bound) | ~active
    dZ = jnp.where(frozen[..., None, None], 0.0, dZ)
    return loc.dlog_r * dZ, loc.dlog_r * 2.0 * loc.hoop
