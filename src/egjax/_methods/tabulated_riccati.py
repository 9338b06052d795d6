"""`TabulatedRiccati`: the outer-start Riccati equation on a Chebyshev table, batched.

The same formulation as `OuterRiccati` (Z(r_o) = 0, Eq. 61-62, integrated to the inner face;
residual det(Z(r_i) - Z_i), Eq. 58), evaluated so that each compiled kernel does a job's worth
of work:

- **the moduli leave the inner loop**: the Stroh quantities of every base state are tabulated once
  on a Chebyshev grid in ln r (`_stroh_table`), and each Runge-Kutta stage evaluates the table
  (a short polynomial) instead of `jax.hessian` of the energy;
- **symmetric impedance**: with the sign of r D_r flipped, G12 and G21 are symmetric and
  G22 = -G11^T - I (`_stroh.stroh_lists`), so Z is symmetric: 6 unknowns per mode instead of 9
  (3 instead of 4 without field), and the structural zeros of G are skipped
  (`_stroh.riccati_symmetric`). det(Z - Z_i) changes sign under the flip; it is restored;
- **lanes**: many base states (a batch) and all their modes are one Diffrax solve of an array
  (entries, M, B), so that every kernel of a step works on all of them (`solve_tables`).

In ln r the Riccati equation reads dZ/d ln r = G21 + G22 Z - Z G11 - Z G12 Z; with
x in [-1, 1] (x = 1 the outer face), d ln r = half dx.

The table is a method parameter: `nodes` Chebyshev-Lobatto points, and `table_tol` the largest
relative size of its last two coefficients (`StrohTable.tail`) for which a residual is reported;
beyond it the residual is `coarse_table` (a method failure: the search then stops that mode, and
`critical_ratios` recomputes such points with the reference method).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import _chebyshev as cheb
from .._results import CODES
from .._stroh import N_MECHANICAL, REDUCED, riccati_symmetric, stroh_lists
from .._stroh_table import StrohTable, stroh_table
from ._abstract import AbstractImpedanceMethod, Residual
from ._integrator import succeeded

__all__ = ["TabulatedRiccati", "solve_tables"]


def _pairs(n):
    return [(i, j) for i in range(n) for j in range(i, n)]


def _full(entries, n):
    """A symmetric nested-list matrix from its upper triangle (row by row)."""
    it = iter(entries)
    Z = [[None] * n for _ in range(n)]
    for i, j in _pairs(n):
        Z[i][j] = Z[j][i] = next(it)
    return Z


def _field(x, y, args):
    coef, half, kappa, bound, active = args  # coef (nodes, F, B); half (B,); y (entries, M, B); others (M, B)
    f = cheb.evaluate(coef, x)  # (F, B)
    r = {k: f[i] for i, k in enumerate(REDUCED[: f.shape[0]])}
    n = 3 if f.shape[0] > 7 else 2
    G = stroh_lists(r, kappa, flip=True)
    dZ = riccati_symmetric(G, _full([y[t] for t in range(y.shape[0])], n))
    dZ = jnp.stack([jnp.broadcast_to(d, y.shape[1:]) for d in dZ])
    frozen = (jnp.max(jnp.abs(y), axis=0) > bound) | ~active
    return half * jnp.where(frozen, 0.0, dZ)


def norm_weights(n):
    """Weights of the upper-triangle entries of Z in `_norm`: an off-diagonal entry stands for two
    entries of the symmetric matrix, so the weighted sum is the squared Frobenius norm of the full Z."""
    return tuple(1.0 if i == j else 2.0 for i, j in _pairs(n))


def _norm(weights, active, err):
    """Largest over the states (last axis) of the RMS of the error (entries, M, B) over each
    state's active modes, off-diagonal entries of Z counted twice (the RMS over full matrices)."""
    w = jnp.asarray(weights).reshape((-1,) + (1,) * (err.ndim - 1))
    per_state = jnp.sum(jnp.where(active, w * err**2, 0.0), axis=(0, 1))
    return jnp.sqrt(jnp.max(per_state / (sum(weights) * jnp.sum(active, axis=0) + 1.0)))


def _det_minus(Z, P, kappa, n):
    """det(Z - Z_i) for the symmetric Z (upper triangle) and Eq. 58's Z_i."""
    z = _full(Z, n)
    zi = [[-2.0 * P, P * kappa], [P * kappa, -P]]
    a = [[z[i][j] - (zi[i][j] if i < 2 and j < 2 else 0.0) for j in range(n)] for i in range(n)]
    if n == 2:
        return a[0][0] * a[1][1] - a[0][1] * a[1][0]
    return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))


def solve_tables(method, P, tables, m, active, scan):
    """Residuals of B base states (their tables stacked on a leading axis, inner pressures `P`
    (B,)) for modes `m` and `active` (B, M): per-mode fields (B, M), `num_steps` of the solve.

    All states and modes are one Diffrax solve of the symmetric Riccati equation from the outer
    face (x = 1) to the inner face (x = -1), the state an array (entries, M, B) with the states on
    the last axis, so that every kernel of a step works on all of them. The step size is shared;
    the error norm is the largest over the states of the RMS over each state's active modes, so
    every state is integrated at least as accurately as alone (the results of a state in two
    batches agree to the solver's tolerance, not bitwise). Vmapping one solve per state instead
    keeps each state's own steps but is about five times slower here (Diffrax's step control
    vectorised lane by lane, benchmarks/README.md)."""
    F = tables.coef.shape[-1]
    n = 3 if F > 7 else 2
    coef = jnp.moveaxis(tables.coef, 0, -1)  # (nodes, F, B)
    m = jnp.asarray(m, jnp.float64).T  # (M, B)
    active = active.T
    kappa = jnp.sqrt(m * (m + 1.0))
    bound = method.blowup * (1.0 + jnp.abs(P)) * (1.0 + kappa**2) * jnp.maximum(1.0, tables.stiffness)
    weights = norm_weights(n)
    y0 = jnp.zeros((len(weights),) + kappa.shape)
    sol = method.integrator.solve(_field, 1.0, -1.0, y0, (coef, tables.half, kappa, bound, active),
                                  method.integrator.tolerance(scan), norm=eqx.Partial(_norm, weights, active))
    Z = sol.ys[-1]
    det = _det_minus([Z[t] for t in range(Z.shape[0])], P, kappa, n)
    det = -det if n == 3 else det  # the flip of r D_r changed the sign of det(Z - Z_i)
    solved = succeeded(sol)
    bounded = jnp.max(jnp.abs(Z), axis=0) <= bound
    resolved = tables.tail <= method.table_tol
    ok = solved & bounded & resolved & jnp.isfinite(det)
    result = jnp.where(ok, CODES.ok,
                       jnp.where(~resolved, CODES.coarse_table,
                                 jnp.where(bounded, CODES.ode_failed, CODES.riccati_blowup)))
    return Residual(det.T, ok.T, sol.stats["num_steps"], result.astype(jnp.int32).T)


class TabulatedRiccati(AbstractImpedanceMethod):
    """`OuterRiccati` on a Chebyshev table of the Stroh coefficients in ln r, with a symmetric
    impedance and many base states per solve (module docstring).

    **Arguments** (besides the `Integrator` ones of every method):

    - `nodes`: Chebyshev-Lobatto points of the table (default 17).
    - `table_tol`: the largest relative size of the table's last two coefficients for which a
      residual is reported (default 1e-12); beyond it the result is `coarse_table`.
    """

    nodes: int = eqx.field(static=True, default=17)
    table_tol: float = 1e-12
    default_solver = "Dopri8"

    @property
    def quadrature(self):
        """Base states on the table's own grid (`_quadrature.Lobatto`): the search's pressure
        integrals and the tables then evaluate the energy at the same radii."""
        from .._quadrature import Lobatto

        return Lobatto(self.nodes)

    def table(self, scene, state):
        return stroh_table(scene, state, self.nodes)

    def prepare_batch(self, scenes, states, used):
        """The Stroh tables of the states (their coefficients, half-widths in ln r, stiffness and
        tail). Unused lanes may hold any state (an empty slot of a search): their table is replaced
        by a harmless one, so that no NaN enters the shared step-size control."""
        t = jax.vmap(self.table)(scenes, states)
        return dict(coef=jnp.where(used[:, None, None], t.coef, 0.0), half=jnp.where(used, t.half, 1.0),
                    stiffness=jnp.where(used, t.stiffness, 1.0), tail=jnp.where(used, t.tail, 0.0))

    def prepared_like(self, scenes, B):
        F = N_MECHANICAL if scenes.electric is None else len(REDUCED)
        return dict(coef=np.zeros((B, self.nodes, F)), half=np.ones(B), stiffness=np.ones(B), tail=np.zeros(B))

    def residual_prepared(self, scenes, states, prepared, m, active, *, scan=False):
        del states
        tables = StrohTable(pressure=jnp.zeros_like(prepared["half"]), **prepared)
        return solve_tables(self, scenes.P, tables, jnp.asarray(m, jnp.float64), active, scan)

    def residual(self, scene, state, m, *, scan=False, active=None):
        m = jnp.asarray(m, jnp.float64)
        act = jnp.ones(m.shape, bool) if active is None else jnp.asarray(active)
        tables = jax.tree.map(lambda v: v[None], self.table(scene, state))
        res = solve_tables(self, jnp.asarray(scene.P)[None], tables, m[None], act[None], scan)
        return Residual(res.value[0], res.ok[0], res.num_steps, res.result[0])
