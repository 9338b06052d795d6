"""The Stroh matrix through the thickness as a Chebyshev table in ln r (one per base state).

Every entry of G (Eq. A1-A2) is a constant or one of a dozen *reduced* quantities of the local
state (`_stroh.REDUCED`: 7 without field, 12 with), times kappa^0, kappa or kappa^2. Those
quantities depend on the radius only (not on the mode), through the moduli of `_constitutive`
(`jax.hessian` of the energy) and tau_rr. `stroh_table` evaluates them once per base state at the
n Chebyshev-Lobatto points of

    x in [-1, 1],  ln r = ln r_i + (x + 1) (ln r_o - ln r_i) / 2,

and stores their Chebyshev coefficients, so that a Riccati solve through the thickness
(`_methods.tabulated_riccati`) evaluates the moduli n times per base state instead of once per
Runge-Kutta stage, for all modes at once.

Why ln r (not ln R, as the reference methods integrate): the stretch lambda(R) has a branch point
where r^3 = r_i^3 + J_g (R^3 - 1) vanishes; for a shell compressed at the inner face
(r_i^3 << J_g) it lies just below R = 1 in the R (or ln R) plane, so that a polynomial in ln R
converges slowly. In ln r the same point sits at Im(ln r) = pi/3, far from the real interval,
and the Stroh system reads dY/d ln r = G Y without the factor J_g/lambda^3.

tau_rr at the nodes is the Clenshaw-Curtis integral of d tau_rr / d ln r = 2 (tau_tt - tau_rr)
(Eq. 26) from the traction-free outer face; the same quadrature gives the inner pressure that the
state carries on this grid (`StrohTable.pressure`), a check of the grid against the base state's
own quadrature. `StrohTable.tail` is the size of the last two Chebyshev coefficients, largest over
the reduced quantities and the hoop stress, in units of the largest Stroh coefficient at the faces
(the stiffness scale of the pole bound, `_impedance.stiffness`): an estimate of the interpolation
error of G relative to its size. Against the true error (a 129-node table of the same state) it is
within a factor 0.27-7.5 on the thick shell (Ro = 2: 7e-6, 1e-11, 9e-16 for 17, 33, 65 nodes) and
1.8-2.6 near Gent locking (`tests/test_tabulated.py`). The hoop stress's own column never sets the
tail on those shells (the moduli, second derivatives of the energy, vary faster than the stress, a
first derivative); it is kept because tau_rr at the nodes is integrated from it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from . import _chebyshev as cheb
from ._base_state import BaseState, local_state
from ._impedance import _components
from ._scene import Scene
from ._stroh import N_MECHANICAL, REDUCED, reduced, stroh_from_components

__all__ = ["StrohTable", "stroh_table", "table_values"]


class StrohTable(eqx.Module):
    """Chebyshev coefficients of the reduced Stroh quantities of one base state (`stroh_table`)."""

    coef: Float[Array, "n F"]  # coefficients (degree first) of the quantities of `REDUCED` (first F)
    half: Float[Array, ""]  # (ln r_o - ln r_i) / 2: d ln r / dx
    tail: Float[Array, ""]  # relative size of the last two coefficients, worst quantity
    stiffness: Float[Array, ""]  # max |C0|, |C1|, |C2| at the faces (`_impedance.stiffness`)
    pressure: Float[Array, ""]  # int 2 (tau_tt - tau_rr) d ln r on the grid: -tau_rr(r_i)


def stroh_table(scene: Scene, state: BaseState, n: int) -> StrohTable:
    """The table of `state` on n Chebyshev-Lobatto points (n static)."""
    x = jnp.asarray(cheb.nodes(n))
    Jg = state.gamma * state.eta**2
    lr_i = jnp.log(state.lam_i)
    lr_o = jnp.log(state.lam_o * scene.Ro)
    half = 0.5 * (lr_o - lr_i)
    r = jnp.exp(lr_i + (x + 1.0) * half)
    R = jnp.cbrt(1.0 + (r**3 - state.lam_i**3) / Jg)
    R = R.at[0].set(scene.Ro).at[-1].set(1.0)  # the faces exactly
    loc = jax.vmap(lambda Rk: local_state(scene, Rk, state.lam_i, state.gamma, state.eta, state.c))(R)
    hoop2 = 2.0 * loc.hoop
    tau = -half * (jnp.asarray(cheb.integration_matrix(n)) @ hoop2)
    comps = jax.vmap(lambda lc: _components(scene, lc))(loc)
    names = REDUCED[:N_MECHANICAL] if scene.electric is None else REDUCED
    vals = jax.vmap(lambda c, t: jnp.stack([reduced(c, t)[k] for k in names]))(comps, tau)  # (n, F)
    C = jnp.asarray(cheb.coefficient_matrix(n))
    coef = C @ vals

    def face_stiffness(i):
        c = jax.tree.map(lambda v: v[i], comps)
        return jnp.max(jnp.abs(stroh_from_components(c, jnp.zeros(()))))

    stiff = jnp.maximum(face_stiffness(0), face_stiffness(n - 1))
    # The interpolation error in units of the largest Stroh coefficient (the scale of the pole
    # bound): an error in a quantity that is small everywhere does not matter.
    last = jnp.abs(jnp.concatenate([coef, (C @ hoop2)[:, None]], axis=1))
    tail = jnp.max(last[-1] + last[-2]) / jnp.maximum(1.0, stiff)
    return StrohTable(coef=coef, half=half, tail=tail, stiffness=stiff, pressure=-tau[-1])


def table_values(table: StrohTable, x) -> dict:
    """The reduced quantities at x (broadcasting with the table's trailing axes) as a dict."""
    v = cheb.evaluate(table.coef, x)
    return {k: v[..., i] for i, k in enumerate(REDUCED[: v.shape[-1]])}
