"""The growth-path search for the first critical eta of every mode (Section 5.1, Eq. 59).

Path: eta > 1, gamma = (eta - 1)/Gv + 1. The ratio rho = eta/gamma runs monotonically from 1
(eta = 1) towards Gv (eta -> infinity) and inverts as eta = rho (1 - Gv)/(rho - Gv); the scan
grid is uniform in rho from 1 to rho(eta_max).

The search is one loop with **one** base-state solve and **one** bifurcation-residual evaluation
(one Riccati ODE solve) per iteration; each iteration is one of

1. *ramp*: the loads (P, V) ramped from zero at gamma = eta = 1 by continuation steps (`advance`;
   `max_path` bounds the ramp and path steps together); base state only;
2. *scan* (grid point k): the base state by continuation from the previous grid point (`advance`:
   a tangent predictor and the Newton corrector of `_continuation`), then the
   residual of every mode not yet resolved, all modes in one ODE at the loose `scan_rtol` (only
   signs are used). A mode is resolved at its first sign change between two valid points (a
   bracket) or at its first invalid point (a Riccati blow-up, a failed ODE, or the end of the
   base-state branch), so a root is never reported past a point where the method could not
   look; unresolved modes at the end of the grid have `no_bifurcation`;
3. *refine* (mode by mode): Chandrupatla's bracketing method (an Optimistix root finder,
   `_rootfind.py`) at the method's tight `rtol`, each trial point one base-state Newton solve
   (started from the linear interpolation of lambda_i across the bracket) and one single-mode
   Riccati solve. A root is accepted only if |residual| dropped below `pole_factor` times its
   size at the bracket ends: a sign change through a pole of the residual keeps it large, and is
   reported `root_failed`.

Why one loop rather than a scan followed by a vmapped `optimistix.root_find` per mode: the
compiled program then holds one copy of the base-state solve and of the ODE solve instead of
two, which halves its compile time (the time a user waits on a cold start; measured in
`benchmarks/README.md`), and on a CPU a single lane is faster than vmapped lanes that run in
lockstep until the slowest finishes. The same residual and root finder are available through
`optimistix.root_find` (`_rootfind.bracket_root`), which the tests use as an independent check.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ._continuation import Path, Tracker, advance, start
from ._kinematics import path_eta, path_gamma
from ._methods import AbstractImpedanceMethod, Residual
from ._results import RESULTS, status_code
from ._scene import Scene

__all__ = ["GrowthSearch", "accept_root", "path_gamma", "path_eta", "scan_brackets", "scan_rule", "search_modes"]

_PATH, _REFINE, _DONE = 0, 1, 2


class GrowthSearch(eqx.Module):
    """Settings of the growth-path search (the strategy object passed as `search=`).

    **Arguments:**

    - `n_scan`: grid points from eta = 1 to the end of the path, spaced in x = (eta/gamma - Gv)/(1 - Gv)
      (1 at eta = 1, 0 at the asymptote) uniformly in log(x + `grid_c`): almost uniform in eta/gamma
      near the start, geometric near the asymptote, where the critical ratios of many modes crowd
      together (at the paper's Gv = 0.5, Vbar = 0.25 modes 2-20 bifurcate within 0.009 of eta/gamma,
      some twice: a grid uniform in eta/gamma spans eta = 16.6 ... 50.5 with its last interval and
      misses them).
    - `grid_c`: the blend (large: uniform in eta/gamma; 0: uniform in log(eta/gamma - Gv)).
    - `rho_margin`: by default the path ends where eta/gamma is within `rho_margin |1 - Gv|` of
      its asymptote Gv (eta = (Gv + rho_margin (1 - Gv)) / rho_margin: 50.5 for Gv = 0.5 with the
      default 0.01). No root before the end gives `no_bifurcation`, and the end is reported
      (`Critical.eta_end`).
    - `eta_max`: an earlier end of the path (default none).
    - `rtol`: relative tolerance of the root in eta (bracket width).
    - `pole_factor`: a root must bring |residual| below this fraction of its bracket-end size.
    - `max_refine`: root-finder steps per mode (reaching it is `root_failed`).
    - `max_path`: continuation steps along the path (load ramp and growth) at most.
    """

    n_scan: int = eqx.field(static=True, default=48)
    grid_c: float = 0.1
    rho_margin: float = 0.01
    eta_max: float = float("inf")
    rtol: float = 1e-11
    pole_factor: float = 1e-5
    max_refine: int = eqx.field(static=True, default=48)
    max_path: int = eqx.field(static=True, default=400)

    def eta_end(self, scene: Scene):
        """The end of the searched growth path (see `rho_margin`, `eta_max`)."""
        d = jnp.asarray(self.rho_margin, jnp.float64)
        asymptote = (scene.Gv + d * (1.0 - scene.Gv)) / d
        return jnp.minimum(jnp.asarray(self.eta_max, jnp.float64), asymptote)

    def grid(self, scene: Scene):
        eta_end = self.eta_end(scene)
        rho_end = eta_end / path_gamma(scene, eta_end)
        x_end = (rho_end - scene.Gv) / (1.0 - scene.Gv)
        c = jnp.asarray(self.grid_c, jnp.float64)
        x = (1.0 + c) * ((x_end + c) / (1.0 + c)) ** jnp.linspace(0.0, 1.0, self.n_scan) - c
        rho = scene.Gv + x * (1.0 - scene.Gv)
        return path_eta(scene, rho).at[0].set(1.0).at[-1].set(eta_end)


class _Carry(eqx.Module):
    it: Int[Array, ""]
    phase: Int[Array, ""]
    k: Int[Array, ""]  # next grid point
    tr: Tracker  # the base state followed along the path
    lam_k: Float[Array, ""]  # lambda_i at the last grid point
    # per mode
    v_prev: Float[Array, " M"]
    ok_prev: Bool[Array, " M"]
    resolved: Bool[Array, " M"]
    found: Bool[Array, " M"]
    result: Int[Array, " M"]
    eta_end: Float[Array, " M"]  # how far along the path each mode was searched
    eta_lo: Float[Array, " M"]
    eta_hi: Float[Array, " M"]
    g_lo: Float[Array, " M"]
    g_hi: Float[Array, " M"]
    lam_lo: Float[Array, " M"]
    lam_hi: Float[Array, " M"]
    eta_cr: Float[Array, " M"]
    lam_i_cr: Float[Array, " M"]
    lam_o_cr: Float[Array, " M"]
    # the root finder of the mode being refined
    j: Int[Array, ""]
    steps_j: Int[Array, ""]
    fail_j: Int[Array, ""]
    root: "ChandrupatlaState"  # noqa: F821  (`_rootfind`, imported at trace time)
    # statistics
    solves: Int[Array, ""]
    mode_solves: Int[Array, ""]
    diffrax_steps: Int[Array, ""]
    refine_steps: Int[Array, ""]
    path_steps: Int[Array, ""]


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


def _next_found(found, after):
    idx = jnp.arange(found.shape[0])
    cand = found & (idx > after)
    return jnp.where(jnp.any(cand), jnp.argmax(cand), -1).astype(jnp.int32)


def search_modes(scene: Scene, m, active, method: AbstractImpedanceMethod, search: GrowthSearch):
    """First critical state of every mode in `m` (1-D float array) on the scene's growth path.

    `active` (bool, like `m`) marks the modes to search (padding lanes are left alone).
    Returns a dict of per-mode arrays (eta, lambda_i, lambda_o, result, eta_end) and statistics.
    """
    from ._rootfind import Chandrupatla, secant  # Optimistix, imported when a program is traced

    M = m.shape[0]
    no_growth = scene.Gv == 1.0
    sc = eqx.tree_at(lambda s: s.Gv, scene, jnp.where(no_growth, 0.5, scene.Gv))  # status set below
    etas = search.grid(sc)
    n = search.n_scan
    path = Path(gamma_t=jnp.ones(()), eta_t=jnp.ones(()), on_path=True)
    root = Chandrupatla(rtol=search.rtol, atol=0.0)
    f64 = lambda v: jnp.full((M,), v, jnp.float64)  # noqa: E731
    aux0 = (jnp.zeros(()), jnp.zeros(()))

    def residual_of(st, mask, scan):
        return method.residual(sc, st, m, scan=scan, active=mask)

    tr0 = start(sc, path)
    skip_res = Residual.skipped(M)  # no second trace of the solver just for the record's shapes

    def body(c: _Carry) -> _Carry:
        in_path, in_ref = c.phase == _PATH, c.phase == _REFINE
        j = jnp.maximum(c.j, 0)
        # The task of this iteration: a continuation step towards the next grid point, or a
        # trial point of the root finder. Both go through the same `advance` (one base-state
        # solve in the program): for a trial point the tracker stands at the bracket's left end
        # with the secant of lambda_i as tangent, so its predictor is the linear interpolation.
        xt = Chandrupatla.next_point(c.root)
        slope = (c.lam_hi[j] - c.lam_lo[j]) / (c.eta_hi[j] - c.eta_lo[j])
        trial = eqx.tree_at(lambda t: (t.s, t.lam, t.dlam, t.ds, t.result), c.tr,
                            (c.eta_lo[j], c.lam_lo[j], slope, xt - c.eta_lo[j], jnp.zeros((), jnp.int32)))
        tr_in = jax.tree.map(lambda a, b: jnp.where(in_ref, a, b), trial, c.tr)
        goal = jnp.where(in_ref, xt, etas[jnp.minimum(c.k, n - 1)])
        tr_out, st, reached = advance(sc, path, tr_in, goal, ds_max=jnp.inf)
        at_grid = in_path & reached
        mask = jnp.where(at_grid, ~c.resolved, in_ref & (jnp.arange(M) == j))
        res = jax.lax.cond(jnp.any(mask), lambda: residual_of(st, mask, in_path), lambda: skip_res)

        # --- the path: a grid point reached, or the branch from the unloaded state ended
        tr = jax.tree.map(lambda a, b: jnp.where(in_path, a, b), tr_out, c.tr)
        ended = in_path & (tr.result != 0)
        end_all = ended & ~c.resolved
        valid = res.ok & jnp.isfinite(res.value)
        found_k, bad_k = scan_rule(c.v_prev, c.ok_prev, c.resolved, res.value, valid, c.k == 0)
        new_found = at_grid & found_k
        bad = at_grid & bad_k
        bad_code = jnp.where(res.result != 0, res.result, status_code(RESULTS.riccati_blowup))
        code = jnp.where(end_all, tr.result, jnp.where(bad, bad_code, c.result))
        eta_here = path.at(sc, tr.s)[2]
        eta_end = jnp.where(end_all, eta_here, jnp.where(bad, goal, c.eta_end))
        prev_eta = etas[jnp.maximum(c.k - 1, 0)]
        pick = lambda new, old: jnp.where(new_found, new, old)  # noqa: E731
        eta_lo, eta_hi = pick(prev_eta, c.eta_lo), pick(goal, c.eta_hi)
        g_lo, g_hi = pick(c.v_prev, c.g_lo), pick(res.value, c.g_hi)
        lam_lo, lam_hi = pick(c.lam_k, c.lam_lo), pick(st.lam_i, c.lam_hi)
        found = c.found | new_found
        resolved = c.resolved | new_found | bad | end_all
        upd = at_grid & ~c.resolved
        v_prev = jnp.where(upd, res.value, c.v_prev)
        ok_prev = jnp.where(upd, valid, c.ok_prev)
        lam_k = jnp.where(at_grid, st.lam_i, c.lam_k)
        k = jnp.where(at_grid, c.k + 1, c.k)
        path_done = in_path & (ended | (k >= n) | jnp.all(resolved))
        # modes still open when the grid ends: no bifurcation up to its end
        tail = path_done & ~resolved
        code = jnp.where(tail, status_code(RESULTS.no_bifurcation), code)
        eta_end = jnp.where(tail, etas[n - 1], eta_end)
        resolved = resolved | tail

        # --- refine: one Chandrupatla step of mode j
        usable = (st.result == 0) & res.ok[j] & jnp.isfinite(res.value[j])
        f = jnp.where(usable, res.value[j], jnp.nan)
        stepped = root.update(c.root, xt, f, (st.lam_i, st.lam_o))
        fail_j = jnp.where(in_ref & ~usable & (c.fail_j == 0),
                           jnp.where(res.result[j] != 0, res.result[j], status_code(RESULTS.root_failed)), c.fail_j)
        steps_j = c.steps_j + in_ref
        finished = in_ref & (stepped.done | (steps_j >= search.max_refine))
        scale = jnp.maximum(jnp.abs(c.g_lo[j]), jnp.abs(c.g_hi[j]))
        converged = stepped.done & accept_root(stepped.f_best, scale, search.pole_factor) & (fail_j == 0)
        j_code = jnp.where(converged, status_code(RESULTS.ok),
                           jnp.where(fail_j != 0, fail_j, status_code(RESULTS.root_failed)))
        at_j = finished & (jnp.arange(M) == j)
        code = jnp.where(at_j, j_code, code)
        eta_cr = jnp.where(at_j, stepped.x_best, c.eta_cr)
        lam_i_cr = jnp.where(at_j, stepped.aux_best[0], c.lam_i_cr)
        lam_o_cr = jnp.where(at_j, stepped.aux_best[1], c.lam_o_cr)

        # --- next phase / next mode
        start_refine = path_done | finished
        j_next = jnp.where(finished, _next_found(found, j), _next_found(found, -1))
        j_new = jnp.where(start_refine, j_next, c.j)
        jn = jnp.maximum(j_new, 0)
        fresh = root.start(secant(eta_lo[jn], eta_hi[jn], g_lo[jn], g_hi[jn]), eta_lo[jn], eta_hi[jn], g_lo[jn],
                           g_hi[jn], aux0)
        root_state = jax.tree.map(lambda a, b: jnp.where(start_refine, a, b), fresh, stepped)
        phase = jnp.where(start_refine, jnp.where(j_new >= 0, _REFINE, _DONE), c.phase)
        n_active = jnp.sum(mask).astype(jnp.int32)
        return _Carry(
            it=c.it + 1, phase=phase, k=k, tr=tr, lam_k=lam_k,
            v_prev=v_prev, ok_prev=ok_prev, resolved=resolved, found=found, result=code, eta_end=eta_end,
            eta_lo=eta_lo, eta_hi=eta_hi, g_lo=g_lo, g_hi=g_hi, lam_lo=lam_lo, lam_hi=lam_hi,
            eta_cr=eta_cr, lam_i_cr=lam_i_cr, lam_o_cr=lam_o_cr,
            j=j_new, steps_j=jnp.where(start_refine, 0, steps_j), fail_j=jnp.where(start_refine, 0, fail_j),
            root=root_state,
            solves=c.solves + (n_active > 0), mode_solves=c.mode_solves + n_active,
            diffrax_steps=c.diffrax_steps + jnp.where(n_active > 0, res.num_steps, 0).astype(jnp.int32),
            refine_steps=c.refine_steps + in_ref, path_steps=c.path_steps + in_path,
        )

    zero = jnp.zeros((), jnp.float64)
    init = _Carry(
        it=jnp.zeros((), jnp.int32), phase=jnp.where(no_growth, _DONE, _PATH).astype(jnp.int32),
        k=jnp.zeros((), jnp.int32), tr=tr0, lam_k=jnp.ones(()),
        v_prev=f64(jnp.nan), ok_prev=jnp.zeros((M,), bool), resolved=~active, found=jnp.zeros((M,), bool),
        result=jnp.zeros((M,), jnp.int32), eta_end=f64(jnp.nan), eta_lo=f64(1.0), eta_hi=f64(2.0), g_lo=f64(-1.0),
        g_hi=f64(1.0), lam_lo=f64(1.0), lam_hi=f64(1.0), eta_cr=f64(jnp.nan), lam_i_cr=f64(jnp.nan),
        lam_o_cr=f64(jnp.nan),
        j=jnp.asarray(-1, jnp.int32), steps_j=jnp.zeros((), jnp.int32), fail_j=jnp.zeros((), jnp.int32),
        root=root.start(*(jnp.asarray(v) for v in (1.5, 1.0, 2.0, -1.0, 1.0)), aux0),
        solves=jnp.zeros((), jnp.int32), mode_solves=jnp.zeros((), jnp.int32),
        diffrax_steps=jnp.zeros((), jnp.int32), refine_steps=jnp.zeros((), jnp.int32),
        path_steps=jnp.zeros((), jnp.int32),
    )
    del zero
    limit = search.max_path + M * search.max_refine + 2
    out = jax.lax.while_loop(lambda c: (c.phase != _DONE) & (c.it < limit), body, init)
    code = jnp.where(no_growth, status_code(RESULTS.no_differential_growth), out.result)
    good = code == status_code(RESULTS.ok)
    nan = lambda v: jnp.where(good, v, jnp.nan)  # noqa: E731
    return dict(eta=nan(out.eta_cr), lam_i=nan(out.lam_i_cr), lam_o=nan(out.lam_o_cr), result=code.astype(jnp.int32),
                eta_end=jnp.where(good | no_growth, jnp.nan, out.eta_end),
                stats=dict(riccati_solves=out.solves, mode_solves=out.mode_solves, diffrax_steps=out.diffrax_steps,
                           scan_points=out.k, refine_steps=out.refine_steps, iterations=out.it,
                           path_steps=out.path_steps))
