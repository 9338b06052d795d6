"""The growth-path search for the first critical eta of every mode (Section 5.1, Eq. 59), batched
over many scenes (points) at once.

Path: eta > 1, gamma = (eta - 1)/Gv + 1. The ratio rho = eta/gamma runs monotonically from 1
(eta = 1) towards Gv (eta -> infinity) and inverts as eta = rho (1 - Gv)/(rho - Gv); the scan
grid (`GrowthSearch.grid`) is fixed per scene.

Every point of the batch is in one of four phases at a time (`_PATH`, `_PAIRS`, `_REFINE`, `_DONE`),
each with its own small state (`_Path`: the continuation tracker and the last grid values per mode;
`_Pair`: the search for a root pair inside a dip; `_Refine`: the root finder's state and the
bracket being refined; `_Found`: the results), driven
by *one* loop (`search_points`, a `lax.while_loop` in the style of `optimistix.iterative_solve`:
a step on a state, a termination test). Each iteration does, for every point at once:

1. **one base-state step** (`_continuation.advance`, vmapped over the points): a point in the
   path phase takes a continuation step towards its next grid point (the load ramp at
   gamma = eta = 1, then the growth; tangent predictor, Newton corrector, branch and fold tests);
   a point in the refine phase solves the base state at its root finder's trial point, from the
   bracket's left end with the secant of lambda_i as predictor;
2. **one batched residual** (`AbstractImpedanceMethod.residual_batch`, one Stroh table per point
   for `TabulatedRiccati`): at the loose `scan_rtol` for the open modes of every point that
   reached a grid point, at the tight `rtol` for the mode being refined (skipped by `lax.cond`
   where no point needs it);
3. **the phase updates**: `_scan_update` applies the scan rule (`scan_rule`: a mode is resolved
   at its first sign change between two valid grid points (a bracket) or at its first invalid
   point (a Riccati blow-up, a failed solve, the end of the base-state branch), so a root is never
   reported past a point where the method could not look; `no_bifurcation` at the end of the
   grid); the **root-pair safeguard** (`dip_rule`): a mode whose residual keeps its sign at three
   consecutive grid points while |residual| has a local minimum at the middle one may hide two
   roots between them; the point enters the pair phase, a golden-section search of |residual| over
   the dip, one trial point per iteration (like a refinement step), until the residual changes sign
   (a bracket of the mode's first root, refined as any other) or the interval is narrower than
   `pair_rtol` (no pair: the scan goes on); a point whose scan found brackets enters the refine
   phase, one bracket after another;
   `_refine_update` takes one Chandrupatla step (an Optimistix root finder, `_rootfind.py`). A root
   is accepted only if |residual| dropped below `pole_factor` times its size at the bracket ends: a
   sign change through a pole keeps it large (`root_failed`). A failed solve inside the bracket is
   the method's failure, reported with its own status, never used as a value. A point that used
   its step budget (`max_path` continuation steps, `max_refine` per root) before the end of its
   grid ends `budget_exhausted` with its `eta_end`.

Why batches: every compiled kernel then works on all points, grid points and modes at once
(the per-kernel cost of XLA on a CPU is paid once per batch, not once per point), which is what
makes the tabulated method (`TabulatedRiccati`) fast; the rules are the same per point as for a
point searched alone. The same residual and root finder are available through
`optimistix.root_find` (`_rootfind.bracket_root`), which the tests use as an independent check.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ._base_state import BaseState
from ._continuation import Path, Tracker, advance, start
from ._kinematics import path_eta, path_gamma
from ._methods import AbstractImpedanceMethod
from ._results import CODES
from ._scene import Scene

__all__ = ["GrowthSearch", "accept_root", "path_gamma", "path_eta", "scan_brackets", "scan_rule", "search_modes",
           "search_points"]


class GrowthSearch(eqx.Module):
    """Settings of the growth-path search (the strategy object passed as `search=`).

    **Arguments:**

    - `n_scan`: grid points from eta = 1 to the end of the path, spaced in x = (eta/gamma - Gv)/(1 - Gv)
      (1 at eta = 1, 0 at the asymptote) uniformly in log(x + `grid_c`): almost uniform in eta/gamma
      near the start, geometric near the asymptote, where the critical ratios of many modes crowd
      together (at the paper's Gv = 0.5, Vbar = 0.25 modes 2-20 bifurcate within 0.009 of eta/gamma,
      some twice: a grid uniform in eta/gamma spans eta = 16.6 ... 50.5 with its last interval and
      misses them).
    - `grid_c`: the blend (large: uniform in eta/gamma; 0: uniform in log(eta/gamma - Gv)), in units
      of the end's x = rho_margin m / |1 - Gv| over rho_margin (so the grid's shape relative to
      its end is the same for every Gv, and unchanged for Gv >= 1/2).
    - `rho_margin`: by default the path ends where eta/gamma is within `rho_margin * m` of its
      asymptote Gv, m = min(Gv, |1 - Gv|): the same relative distance from the asymptote for every
      Gv where the asymptote is the smaller scale (Gv <= 1/2: |eta/gamma - Gv| = rho_margin Gv),
      and from the span of eta/gamma, |1 - Gv|, where that is (Gv near 1, Gv > 1). So
      eta_end = (Gv + rho_margin m sign(1 - Gv)) |1 - Gv| / (rho_margin m): 50.5 for Gv = 0.5
      (and for every Gv >= 1/2 the end of `rho_margin |1 - Gv|` of earlier versions), 80.8 for
      Gv = 0.2, 99.99 for Gv = 0.01 (a margin of |1 - Gv| alone ended at eta/gamma = 2 Gv, eta
      2.0, there). No root before the end gives `no_bifurcation`, and the end is reported
      (`Critical.eta_end`).
    - `eta_max`: an earlier end of the path (default none).
    - `rtol`: relative tolerance of the root in eta (bracket width).
    - `pole_factor`: a root must bring |residual| below this fraction of its bracket-end size.
    - `max_refine`: root-finder steps per mode (reaching it is `root_failed`).
    - `max_path`: continuation steps along the path (load ramp and growth) per point at most;
      running out before the end of the grid is `budget_exhausted`.
    - `pair_factor`: the root-pair safeguard (`dip_rule`): a mode whose residual keeps its sign at
      three consecutive grid points while |residual| at the middle one is at most `pair_factor`
      times both neighbours (1, the default: any local minimum) is searched for a pair of roots
      between them (0: off). A pair inside the last grid interval is not seen (no third point).
    - `pair_rtol`, `max_pair`: that search (golden section on |residual|) stops without a pair when
      its interval is narrower than `pair_rtol` relative, or after `max_pair` trial points.
    """

    n_scan: int = eqx.field(static=True, default=48)
    grid_c: float = 0.1
    rho_margin: float = 0.01
    eta_max: float = float("inf")
    rtol: float = 1e-11
    pole_factor: float = 1e-5
    max_refine: int = eqx.field(static=True, default=48)
    max_path: int = eqx.field(static=True, default=400)
    pair_factor: float = 1.0
    pair_rtol: float = 1e-4
    max_pair: int = eqx.field(static=True, default=16)

    def _scale(self, scene: Scene):
        """m / |1 - Gv|, m = min(Gv, |1 - Gv|): the margin's scale in units of the span (1 for Gv >= 1/2)."""
        span = jnp.abs(1.0 - scene.Gv)
        return jnp.minimum(scene.Gv, span) / jnp.where(span > 0, span, 1.0)

    def eta_end(self, scene: Scene):
        """The end of the searched growth path (see `rho_margin`, `eta_max`); infinite for Gv = 1
        (no differential growth: eta/gamma stays 1)."""
        d = jnp.asarray(self.rho_margin, jnp.float64) * self._scale(scene)  # the end's x
        # x = d: eta/gamma = Gv + d (1 - Gv), eta = (Gv + d (1 - Gv)) / d
        asymptote = jnp.where(scene.Gv == 1.0, jnp.inf, (scene.Gv + d * (1.0 - scene.Gv)) / d)
        return jnp.minimum(jnp.asarray(self.eta_max, jnp.float64), asymptote)

    def grid(self, scene: Scene):
        eta_end = self.eta_end(scene)
        rho_end = eta_end / path_gamma(scene, eta_end)
        x_end = (rho_end - scene.Gv) / (1.0 - scene.Gv)
        c = jnp.asarray(self.grid_c, jnp.float64) * self._scale(scene)
        x = (1.0 + c) * ((x_end + c) / (1.0 + c)) ** jnp.linspace(0.0, 1.0, self.n_scan) - c
        rho = scene.Gv + x * (1.0 - scene.Gv)
        return path_eta(scene, rho).at[0].set(1.0).at[-1].set(eta_end)


def scan_rule(v_prev, ok_prev, resolved, value, valid, first):
    """One grid point of the scan, per mode: (bracketed here, invalid here).

    A mode that is still open is bracketed at the first sign change between two *valid*
    consecutive points, and resolved without a bracket at its first invalid point (a blow-up, a
    failed solve, the end of the branch): a sign change is never accepted across or after a
    point where the method could not look. `first` marks the first grid point (no predecessor).
    """
    open_ = ~resolved
    change = (v_prev * value <= 0.0) & ok_prev & valid & ~first
    return open_ & change, open_ & ~valid


def dip_rule(v2, ok2, v1, ok1, value, valid, open_, pair_factor):
    """The root-pair safeguard, per mode: True where three consecutive valid grid values (v2, v1,
    value, oldest first) have one sign and |v1| is a local minimum of |residual| below
    `pair_factor` times both neighbours: the residual approaches zero between grid points
    without a sign change there, where a pair of roots may hide (a sign test cannot see it)."""
    a2, a1, a0 = jnp.abs(v2), jnp.abs(v1), jnp.abs(value)
    same = (v2 * v1 > 0.0) & (v1 * value > 0.0)
    return open_ & ok2 & ok1 & valid & same & (a1 <= pair_factor * a2) & (a1 <= pair_factor * a0)


def scan_brackets(values, valid):
    """`scan_rule` applied along the rows of (n, M) residual values: for each mode the index k
    of its bracket [k-1, k], whether one was found, and the index where the mode was resolved
    (n if never). Used by the tests on synthetic residuals; the search applies the same rule."""
    n, M = values.shape

    def step(carry, x):
        v_prev, ok_prev, resolved, found, k_br, k_res = carry
        value, ok, k = x
        f, b = scan_rule(v_prev, ok_prev, resolved, value, ok, k == 0)
        k_br = jnp.where(f, k, k_br)
        k_res = jnp.where(f | b, k, k_res)
        upd = ~resolved
        carry = (jnp.where(upd, value, v_prev), jnp.where(upd, ok, ok_prev), resolved | f | b, found | f, k_br, k_res)
        return carry, None

    init = (jnp.full((M,), jnp.nan), jnp.zeros((M,), bool), jnp.zeros((M,), bool), jnp.zeros((M,), bool),
            jnp.full((M,), -1), jnp.full((M,), n))
    (_, _, _, found, k_br, k_res), _ = jax.lax.scan(step, init, (values, valid, jnp.arange(n)))
    return k_br, found, k_res


def accept_root(f_best, scale, pole_factor):
    """A converged bracket holds a root only if |residual| fell below `pole_factor` times its
    size at the bracket ends: through a pole the sign changes too, but |residual| stays large."""
    return jnp.isfinite(f_best) & (jnp.abs(f_best) <= pole_factor * scale)


def _where(c, a, b):
    """`jnp.where` leaf by leaf, the condition broadcast from the leading axes."""
    return jax.tree.map(lambda x, y: jnp.where(c.reshape(c.shape + (1,) * (x.ndim - c.ndim)), x, y), a, b)


_PATH, _REFINE, _DONE, _PAIRS = 0, 1, 2, 3


class _Modes(eqx.Module):
    """Scan phase, per point and mode (P, M): what the scan has found so far."""

    v_prev: Float[Array, "P M"]
    ok_prev: Bool[Array, "P M"]
    v_prev2: Float[Array, "P M"]  # the two grid values before v_prev (the root-pair safeguard)
    ok_prev2: Bool[Array, "P M"]
    v_prev3: Float[Array, "P M"]
    dip: Bool[Array, "P M"]  # a dip (`dip_rule`) waiting for its pair search
    resolved: Bool[Array, "P M"]
    found: Bool[Array, "P M"]
    result: Int[Array, "P M"]
    eta_end: Float[Array, "P M"]  # how far along the path each mode was searched
    # the bracket of each mode, one array (fewer kernels): eta_lo, eta_hi, g_lo, g_hi, lam_lo, lam_hi
    bracket: Float[Array, "6 P M"]


class _Path(eqx.Module):
    """Path phase, per point (P): the continuation along the path and the position on the grid."""

    tr: Tracker
    k: Int[Array, " P"]  # next grid point
    lam_k: Float[Array, " P"]  # lambda_i at the last grid point
    lam_k1: Float[Array, " P"]  # ... and at the two before it
    lam_k2: Float[Array, " P"]
    steps: Int[Array, " P"]  # continuation steps taken


class _Refine(eqx.Module):
    """Refinement phase, per point (P): the root finder of the bracket being refined (mode j)."""

    j: Int[Array, " P"]
    root: "ChandrupatlaState"  # noqa: F821  (`_rootfind`, imported at trace time)
    steps: Int[Array, " P"]
    fail: Int[Array, " P"]


class _Pair(eqx.Module):
    """Pair phase, per point (P): the golden-section search for a root pair of mode j inside a dip,
    on u = sign * residual over the bracketed minimum a < m < b (u(m) < u(a), u(b))."""

    j: Int[Array, " P"]
    x: Float[Array, "3 P"]  # a, m, b
    u: Float[Array, "3 P"]  # u at a, m, b
    lam: Float[Array, "3 P"]  # lambda_i at a, m, b
    sign: Float[Array, " P"]
    steps: Int[Array, " P"]


class _Found(eqx.Module):
    """The critical states found, per point and mode (P, M)."""

    result: Int[Array, "P M"]
    eta: Float[Array, "P M"]
    lam_i: Float[Array, "P M"]
    lam_o: Float[Array, "P M"]
    eta_end: Float[Array, "P M"]  # where a failed refinement stopped: its last trial point


class _State(eqx.Module):
    phase: Int[Array, " P"]
    path: _Path
    modes: _Modes
    refine: _Refine
    pair: _Pair
    found: _Found
    stats: dict


def _next(found, after):
    """The first mode index > after with a bracket, per point (-1 if none)."""
    idx = jnp.arange(found.shape[1])
    cand = found & (idx[None, :] > after[:, None])
    return jnp.where(jnp.any(cand, axis=1), jnp.argmax(cand, axis=1), -1).astype(jnp.int32)


def _pick(bracket, j):
    """The brackets of modes j[p] of the points p: (eta_lo, eta_hi, g_lo, g_hi, lam_lo, lam_hi), each (P,)."""
    return tuple(jnp.take_along_axis(bracket, jnp.maximum(j, 0)[None, :, None], axis=2)[..., 0])


def _scan_update(s: _State, scenes, path_obj, tr_out, st, reached, res, etas, search):
    """The path phase after one continuation step of every point on the path: the scan rule at the
    points that reached their next grid point, and the end of the path (branch end, step budget,
    end of the grid)."""
    P, n = etas.shape
    on_path = s.phase == _PATH
    md, pa = s.modes, s.path
    at_grid = on_path & reached
    tr = _where(on_path, tr_out, pa.tr)
    steps = pa.steps + on_path
    valid = res.ok & jnp.isfinite(res.value)
    k = pa.k
    found_k, bad_k = scan_rule(md.v_prev, md.ok_prev, md.resolved, res.value, valid, (k == 0)[:, None])
    at = at_grid[:, None]
    new_found = at & found_k
    bad = at & bad_k
    # the root-pair safeguard: a dip of |residual| over the last three grid points without a sign change
    dip_new = at & ~found_k & ~bad_k & (k >= 2)[:, None] & dip_rule(
        md.v_prev2, md.ok_prev2, md.v_prev, md.ok_prev, res.value, valid, ~md.resolved, search.pair_factor)
    eta_here = etas[jnp.arange(P), jnp.minimum(k, n - 1)][:, None]
    eta_prev = etas[jnp.arange(P), jnp.maximum(k - 1, 0)][:, None]
    bad_code = jnp.where(res.result != 0, res.result, CODES.riccati_blowup)
    upd = at & ~md.resolved
    result = jnp.where(bad, bad_code, md.result)
    eta_end = jnp.where(bad, eta_here, md.eta_end)
    resolved = md.resolved | new_found | bad
    # where a point's path stopped: its branch ended (a fold, Gent locking), or it ran out of steps
    eta_stop = jax.vmap(lambda sc, t: path_obj.at(sc, t.s)[2])(scenes, tr)[:, None]
    ended = (on_path & (tr.result != 0))[:, None] & ~resolved
    out_of_steps = (on_path & (tr.result == 0) & ~at_grid & (steps >= search.max_path))[:, None] & ~resolved
    result = jnp.where(ended, tr.result[:, None], jnp.where(out_of_steps, CODES.budget_exhausted, result))
    eta_end = jnp.where(ended | out_of_steps, eta_stop, eta_end)
    resolved = resolved | ended | out_of_steps
    k = k + at_grid
    # no bifurcation up to the end of the grid (a mode with a dip there: after its pair search)
    grid_end = (on_path & (k >= n))[:, None] & ~resolved & ~dip_new
    result = jnp.where(grid_end, CODES.no_bifurcation, result)
    eta_end = jnp.where(grid_end, etas[:, -1:], eta_end)
    resolved = resolved | grid_end
    shape = md.v_prev.shape
    new = jnp.stack([jnp.broadcast_to(v, shape) for v in
                     (eta_prev, eta_here, md.v_prev, res.value, pa.lam_k[:, None], st.lam_i[:, None])])
    modes = _Modes(
        v_prev=jnp.where(upd, res.value, md.v_prev), ok_prev=jnp.where(upd, valid, md.ok_prev),
        v_prev2=jnp.where(upd, md.v_prev, md.v_prev2), ok_prev2=jnp.where(upd, md.ok_prev, md.ok_prev2),
        v_prev3=jnp.where(upd, md.v_prev2, md.v_prev3), dip=md.dip | dip_new, resolved=resolved,
        found=md.found | new_found, result=result.astype(jnp.int32), eta_end=eta_end,
        bracket=jnp.where(new_found[None], new, md.bracket))
    path = _Path(tr=tr, k=k, lam_k=jnp.where(at_grid, st.lam_i, pa.lam_k),
                 lam_k1=jnp.where(at_grid, pa.lam_k, pa.lam_k1), lam_k2=jnp.where(at_grid, pa.lam_k1, pa.lam_k2),
                 steps=steps)
    path_done = on_path & jnp.all(resolved, axis=1)
    return path, modes, path_done


def _refine_update(s: _State, xt, st, res, search, root, g_lo, g_hi):
    """The refinement phase after one trial point of every refining point (Chandrupatla step);
    g_lo, g_hi: the residual at the ends of each point's bracket."""
    rf, md = s.refine, s.modes
    refining = s.phase == _REFINE
    value, ok, code = res.value[:, 0], res.ok[:, 0], res.result[:, 0]
    base_ok = st.result == 0
    usable = base_ok & ok & jnp.isfinite(value)
    f = jnp.where(usable, value, jnp.nan)
    stepped = jax.vmap(root.update)(rf.root, xt, f, (st.lam_i, st.lam_o))
    # a failed solve inside the bracket is the method's failure, reported as such, never a value
    fail = jnp.where(refining & ~usable & (rf.fail == 0),
                     jnp.where(base_ok & (code != 0), code, CODES.root_failed), rf.fail)
    steps = rf.steps + refining
    finished = refining & (stepped.done | (steps >= search.max_refine))
    scale = jnp.maximum(jnp.abs(g_lo), jnp.abs(g_hi))
    converged = stepped.done & accept_root(stepped.f_best, scale, search.pole_factor) & (fail == 0)
    code_j = jnp.where(converged, CODES.ok, jnp.where(fail != 0, fail, CODES.root_failed))
    at_j = finished[:, None] & (jnp.arange(md.found.shape[1])[None, :] == rf.j[:, None])
    fd = s.found
    found = _Found(result=jnp.where(at_j, code_j[:, None], fd.result),
                   eta=jnp.where(at_j, stepped.x_best[:, None], fd.eta),
                   lam_i=jnp.where(at_j, stepped.aux_best[0][:, None], fd.lam_i),
                   lam_o=jnp.where(at_j, stepped.aux_best[1][:, None], fd.lam_o),
                   eta_end=jnp.where(at_j & ~converged[:, None], xt[:, None], fd.eta_end))
    refine = _Refine(j=rf.j, root=_where(refining, stepped, rf.root), steps=steps, fail=fail)
    return refine, found, finished


def _start_refine(refine: _Refine, md: _Modes, start_at, j_new, root):
    """Where `start_at`: the root finder of bracket j_new from its secant estimate."""
    from ._rootfind import secant

    lo, hi, g_lo, g_hi, _, _ = _pick(md.bracket, j_new)
    aux0 = (jnp.zeros_like(lo), jnp.zeros_like(lo))
    fresh = jax.vmap(root.start)(secant(lo, hi, g_lo, g_hi), lo, hi, g_lo, g_hi, aux0)
    zero = jnp.zeros_like(refine.steps)
    return _Refine(j=jnp.where(start_at, j_new, refine.j), root=_where(start_at, fresh, refine.root),
                   steps=jnp.where(start_at, zero, refine.steps), fail=jnp.where(start_at, zero, refine.fail))


_GOLD = 0.3819660112501051  # 2 - the golden ratio


def _pair_trial(pr: _Pair):
    """The next trial point of the golden section: into the larger part of [a, b] beside m."""
    a, m, b = pr.x
    return jnp.where(b - m > m - a, m + _GOLD * (b - m), m - _GOLD * (m - a))


def _start_pair(pair: _Pair, md: _Modes, pa: _Path, etas, start_at, j_new):
    """Where `start_at`: the pair search of mode j_new over the last three grid points (the dip)."""
    P, n = etas.shape
    idx = jnp.arange(P)
    x = jnp.stack([etas[idx, jnp.clip(pa.k - d, 0, n - 1)] for d in (3, 2, 1)])
    jj = jnp.maximum(j_new, 0)[:, None]
    v = jnp.stack([jnp.take_along_axis(w, jj, axis=1)[:, 0] for w in (md.v_prev3, md.v_prev2, md.v_prev)])
    sign = jnp.sign(v[1])
    lam = jnp.stack([pa.lam_k2, pa.lam_k1, pa.lam_k])
    w = lambda a, b: jnp.where(start_at, a, b)  # noqa: E731  (the (3, P) leaves broadcast on their last axis)
    return _Pair(j=w(j_new, pair.j), x=w(x, pair.x), u=w(sign * v, pair.u), lam=w(lam, pair.lam),
                 sign=w(sign, pair.sign), steps=w(0, pair.steps))


def _pair_update(s: _State, xt, st, res, search, etas):
    """The pair phase after one trial point: a sign change is a bracket of the mode's first root
    (between the trial point and the nearest point on its left, all of whose values kept the
    sign); otherwise the golden section narrows the minimum. Without a pair the mode stays open
    (or, at the end of the grid, `no_bifurcation`)."""
    pr, md = s.pair, s.modes
    pairing = s.phase == _PAIRS
    a, m, b = pr.x
    ua, um, ub = pr.u
    la, lm, lb = pr.lam
    f, ok = res.value[:, 0], res.ok[:, 0]
    usable = (st.result == 0) & ok & jnp.isfinite(f)
    u = pr.sign * f
    hit = pairing & usable & (u <= 0.0)
    right = xt > m
    lower = u < um  # the new point is the new minimum
    x_new = jnp.stack([jnp.where(lower, jnp.where(right, m, a), jnp.where(right, a, xt)),
                       jnp.where(lower, xt, m),
                       jnp.where(lower, jnp.where(right, b, m), jnp.where(right, xt, b))])
    pick = lambda va, vm, vb, vt: jnp.stack([  # noqa: E731
        jnp.where(lower, jnp.where(right, vm, va), jnp.where(right, va, vt)), jnp.where(lower, vt, vm),
        jnp.where(lower, jnp.where(right, vb, vm), jnp.where(right, vt, vb))])
    u_new, lam_new = pick(ua, um, ub, u), pick(la, lm, lb, st.lam_i)
    steps = pr.steps + pairing
    narrow = x_new[2] - x_new[0] <= search.pair_rtol * x_new[2]
    finished = pairing & (hit | ~usable | narrow | (steps >= search.max_pair))
    # the bracket of a pair: the trial point and the nearest point left of it (m if it is left, else a)
    lo, u_lo, lam_lo = jnp.where(right, m, a), jnp.where(right, um, ua), jnp.where(right, lm, la)
    new = jnp.stack([lo, xt, pr.sign * u_lo, f, lam_lo, st.lam_i])
    at_j = (jnp.arange(md.found.shape[1])[None, :] == pr.j[:, None]) & finished[:, None]
    found_j = at_j & hit[:, None]
    at_end = (s.path.k >= etas.shape[1])[:, None] & at_j & ~found_j  # no pair, and the grid has ended
    modes = eqx.tree_at(
        lambda q: (q.dip, q.found, q.resolved, q.bracket, q.result, q.eta_end), md,
        (md.dip & ~at_j, md.found | found_j, md.resolved | found_j | at_end,
         jnp.where(found_j[None], new[:, :, None], md.bracket),
         jnp.where(at_end, CODES.no_bifurcation, md.result).astype(jnp.int32),
         jnp.where(at_end, etas[:, -1:], md.eta_end)))
    keep = pairing & ~finished
    pair = _Pair(j=pr.j, x=jnp.where(keep, x_new, pr.x), u=jnp.where(keep, u_new, pr.u),
                 lam=jnp.where(keep, lam_new, pr.lam), sign=pr.sign, steps=steps)
    return pair, modes, finished, hit


def search_points(scenes: Scene, m, active, method: AbstractImpedanceMethod, search: GrowthSearch):
    """First critical state of every mode in `m` (1-D float array, shared) for every point of
    `scenes` (a Scene whose array leaves have a leading point axis P) on its growth path.

    `active` (bool, like `m`, or per point (P, M)) marks the modes to search (padding modes and
    padding points are left alone). Returns a dict of (P, M) arrays (eta, lambda_i, lambda_o,
    result, eta_end) and statistics of the whole batch."""
    from ._rootfind import Chandrupatla  # Optimistix, imported when a program is traced

    P = jax.tree.leaves(scenes)[0].shape[0]
    M = m.shape[0]
    no_growth = scenes.Gv == 1.0
    sc = eqx.tree_at(lambda q: q.Gv, scenes, jnp.where(no_growth, 0.5, scenes.Gv))  # status set below
    etas = jax.vmap(search.grid)(sc)
    n = etas.shape[1]
    path_obj = Path(gamma_t=jnp.ones(()), eta_t=jnp.ones(()), on_path=True, quadrature=method.quadrature)
    root = Chandrupatla(rtol=search.rtol, atol=0.0)
    f64 = lambda v: jnp.full((P, M), v, jnp.float64)  # noqa: E731
    resolved0 = ~jnp.broadcast_to(active, (P, M)) | no_growth[:, None]
    bracket0 = jnp.stack([f64(v) for v in (1.0, 2.0, -1.0, 1.0, 1.0, 1.0)])
    no = jnp.zeros((P, M), bool)
    modes = _Modes(v_prev=f64(jnp.nan), ok_prev=no, v_prev2=f64(jnp.nan), ok_prev2=no, v_prev3=f64(jnp.nan), dip=no,
                   resolved=resolved0,
                   found=jnp.zeros((P, M), bool), result=jnp.zeros((P, M), jnp.int32), eta_end=f64(jnp.nan),
                   bracket=bracket0)
    zeros_i = jnp.zeros((P,), jnp.int32)
    one = jnp.ones((P,))
    path = _Path(tr=jax.vmap(lambda q: start(q, path_obj))(sc), k=zeros_i, lam_k=one, lam_k1=one, lam_k2=one,
                 steps=zeros_i)
    three = jnp.stack([one, 1.5 * one, 2.0 * one])
    pair = _Pair(j=jnp.full((P,), -1, jnp.int32), x=three, u=three, lam=three, sign=one, steps=zeros_i)
    refine = _Refine(j=jnp.full((P,), -1, jnp.int32),
                     root=jax.vmap(root.start)(1.5 * one, one, 2.0 * one, -one, one, (0.0 * one, 0.0 * one)),
                     steps=zeros_i, fail=zeros_i)
    found = _Found(result=jnp.zeros((P, M), jnp.int32), eta=f64(jnp.nan), lam_i=f64(jnp.nan), lam_o=f64(jnp.nan),
                   eta_end=f64(jnp.nan))
    zero = jnp.zeros((), jnp.int32)
    stats = dict(riccati_solves=zero, mode_solves=zero, diffrax_steps=zero, refine_steps=zero, iterations=zero,
                 pair_searches=zero, pair_steps=zero, pairs_found=zero)
    phase = jnp.where(jnp.all(resolved0, axis=1), _DONE, _PATH).astype(jnp.int32)
    s0 = _State(phase=phase, path=path, modes=modes, refine=refine, pair=pair, found=found, stats=stats)
    m_all = jnp.broadcast_to(m, (P, M))

    def body(s: _State) -> _State:
        on_path, refining, pairing = s.phase == _PATH, s.phase == _REFINE, s.phase == _PAIRS
        md, pa, rf, pr = s.modes, s.path, s.refine, s.pair
        # The task of every point this iteration: a continuation step towards its next grid point
        # (path phase), or a trial point of its root finder (refinement phase): both are one
        # continuation step (one base-state solve per point), so that the compiled program holds
        # one copy of it. For a trial point the tracker stands at the bracket's left end with the
        # secant of lambda_i across the bracket as tangent: its predictor is the linear interpolation.
        xt = jax.vmap(Chandrupatla.next_point)(rf.root)
        lo, hi, g_lo, g_hi, lam_lo, lam_hi = _pick(md.bracket, rf.j)
        # a trial point of a pair search: the same, from the left end of its interval
        xp = _pair_trial(pr)
        pa_lo, pa_hi = pr.x[0], pr.x[2]
        xt = jnp.where(pairing, xp, xt)
        lo = jnp.where(pairing, pa_lo, lo)
        slope = jnp.where(pairing, (pr.lam[2] - pr.lam[0]) / (pa_hi - pa_lo), (lam_hi - lam_lo) / (hi - lo))
        trial = eqx.tree_at(lambda t: (t.s, t.lam, t.dlam, t.ds, t.result), pa.tr,
                            (lo, jnp.where(pairing, pr.lam[0], lam_lo), slope, xt - lo, zeros_i))
        probing = refining | pairing
        tr_in = _where(probing, trial, pa.tr)
        goal = jnp.where(probing, xt, etas[jnp.arange(P), jnp.minimum(pa.k, n - 1)])
        tr_out, st, reached = jax.vmap(lambda q, t, g, a: advance(q, path_obj, t, g, ds_max=jnp.inf, active=a))(
            sc, tr_in, goal, on_path | probing)
        # one preparation of the states for the residual (TabulatedRiccati: their Stroh tables)
        base_ok = st.result == 0
        scan_mask = (on_path & reached)[:, None] & ~md.resolved
        ref_mask = (probing & base_ok)[:, None]
        used = jnp.any(scan_mask, axis=1) | ref_mask[:, 0]
        st_used = _where(used, st, jax.vmap(_blank_state)(sc))
        prep = method.prepare_batch(sc, st_used, used)
        res_scan = jax.lax.cond(jnp.any(scan_mask), lambda: method.residual_prepared(prep, m_all, scan_mask, scan=True),
                                lambda: method.skipped_batch(P, M))
        m_j = m[jnp.maximum(jnp.where(pairing, pr.j, rf.j), 0)][:, None]
        res_ref = jax.lax.cond(jnp.any(ref_mask), lambda: method.residual_prepared(prep, m_j, ref_mask, scan=False),
                               lambda: method.skipped_batch(P, 1))
        # --- the path phase
        path, modes, path_done = _scan_update(s, sc, path_obj, tr_out, st, reached, res_scan, etas, search)
        # --- the refinement phase
        refine, found, finished = _refine_update(s, xt, st, res_ref, search, root, g_lo, g_hi)
        # --- the pair phase (it reads the modes as the scan left them: a point is in one phase)
        # (its changes are confined to the points that finished a pair search)
        pair, modes, pair_done, hit = _pair_update(eqx.tree_at(lambda q: q.modes, s, modes), xt, st, res_ref,
                                                   search, etas)
        # --- next phase: a dip waiting for its pair search, then the scan goes on; then the brackets
        all_res = jnp.all(modes.resolved, axis=1)
        j_dip = _next(modes.dip, jnp.full((P,), -1))
        to_pair = (on_path | pair_done) & (j_dip >= 0)
        pair = _start_pair(pair, modes, path, etas, to_pair, j_dip)
        to_path = pair_done & (j_dip < 0) & ~all_res
        start_at = (path_done & ~to_pair) | finished | (pair_done & (j_dip < 0) & all_res)
        j_new = jnp.where(finished, _next(modes.found, refine.j), _next(modes.found, jnp.full((P,), -1)))
        refine = _start_refine(refine, modes, start_at & (j_new >= 0), j_new, root)
        phase = jnp.where(start_at, jnp.where(j_new >= 0, _REFINE, _DONE), s.phase)
        phase = jnp.where(to_pair, _PAIRS, jnp.where(to_path, _PATH, phase)).astype(jnp.int32)
        n_scan, n_ref = jnp.sum(scan_mask).astype(jnp.int32), jnp.sum(ref_mask).astype(jnp.int32)
        st_ = s.stats
        stats = dict(
            riccati_solves=st_["riccati_solves"] + jnp.sum(jnp.any(scan_mask, axis=1)) + n_ref,
            mode_solves=st_["mode_solves"] + n_scan + n_ref,
            diffrax_steps=st_["diffrax_steps"] + jnp.where(n_scan > 0, res_scan.num_steps, 0)
            + jnp.where(n_ref > 0, res_ref.num_steps, 0),
            refine_steps=st_["refine_steps"] + jnp.sum(refining).astype(jnp.int32),
            iterations=st_["iterations"] + 1, pair_searches=st_["pair_searches"] + jnp.sum(to_pair),
            pair_steps=st_["pair_steps"] + jnp.sum(pairing), pairs_found=st_["pairs_found"] + jnp.sum(hit))
        stats = {k: v.astype(jnp.int32) for k, v in stats.items()}
        return _State(phase=phase, path=path, modes=modes, refine=refine, pair=pair, found=found, stats=stats)

    # Every point's path is bounded by `max_path` steps and each refinement by `max_refine`, so this
    # limit only guards against a loop that would not end.
    limit = search.max_path + M * (search.max_refine + search.max_pair) + 2
    out = jax.lax.while_loop(lambda s: jnp.any(s.phase != _DONE) & (s.stats["iterations"] < limit), body, s0)
    md, fd = out.modes, out.found
    code = jnp.where(md.found, fd.result, md.result)
    eta_end = jnp.where(md.found, fd.eta_end, md.eta_end)
    # A point the loop left unfinished: a mode it had not resolved or refined has no answer (never
    # `ok` with a NaN) and says where its search stood (its bracket's end, or the path's last point).
    open_ = (out.phase != _DONE)[:, None] & jnp.broadcast_to(active, (P, M)) & ((md.found & (fd.result == CODES.ok) &
                                                                                 ~jnp.isfinite(fd.eta)) | ~md.resolved)
    stood = jnp.where(md.found, md.bracket[1], jax.vmap(lambda q, t: path_obj.at(q, t.s)[2])(sc, out.path.tr)[:, None])
    code = jnp.where(open_, CODES.budget_exhausted, code)
    eta_end = jnp.where(open_, stood, eta_end)
    code = jnp.where(no_growth[:, None], CODES.no_differential_growth, code)
    good = code == CODES.ok
    nan = lambda v: jnp.where(good, v, jnp.nan)  # noqa: E731
    stats = dict(out.stats, scan_points=jnp.sum(out.path.k).astype(jnp.int32),
                 path_steps=jnp.sum(out.path.steps).astype(jnp.int32))
    return dict(eta=nan(fd.eta), lam_i=nan(fd.lam_i), lam_o=nan(fd.lam_o), result=code.astype(jnp.int32),
                eta_end=jnp.where(good | no_growth[:, None], jnp.nan, eta_end), stats=stats)


def _blank_state(scene: Scene) -> BaseState:
    """The unloaded, ungrown shell: a valid state to stand in for unused lanes of a batch."""
    one, zero = jnp.ones(()), jnp.zeros(())
    return BaseState(lam_i=one, lam_o=one, gamma=one, eta=one, c=zero, locking=zero,
                     result=jnp.zeros((), jnp.int32))


def search_modes(scene: Scene, m, active, method: AbstractImpedanceMethod, search: GrowthSearch):
    """`search_points` for one scene: per-mode arrays (M,) and statistics."""
    out = search_points(jax.tree.map(lambda a: a[None], scene), m, active, method, search)
    return {k: (v if k == "stats" else v[0]) for k, v in out.items()}
