"""The growth-path search for the first critical eta of every mode (Section 5.1, Eq. 59), for a
batch of scenes (points) at once, driven from the host.

Path: eta > 1, gamma = (eta - 1)/Gv + 1. The ratio rho = eta/gamma runs monotonically from 1
(eta = 1) towards Gv (eta -> infinity) and inverts as eta = rho (1 - Gv)/(rho - Gv); the scan
grid (`GrowthSearch.grid`) is fixed per scene.

**The driver** (`search_points`) follows `optimistix.iterative_solve`: a loop owns the budget and
the statuses, and each iteration is `init`/`step`/`terminate` of a small state. The state lives on
the host as NumPy arrays; the work of an iteration is three compiled kernels (`_kernels.py`) on all
points of the batch at once:

1. **one base-state step** (`_kernels.step`, one lane per point): a point in the *scan* phase
   takes a continuation step towards its next grid point (the load ramp at gamma = eta = 1, then
   the growth; tangent predictor, Newton corrector, branch and fold tests); a point in the
   *refine* or *pair* phase solves the base state at its root finder's trial point, from the left
   end of its bracket with the secant of lambda_i as predictor;
2. **one preparation** of the states that need a residual (`_kernels.prepare`: the Stroh tables
   of `TabulatedRiccati`);
3. **the residuals** (`_kernels.residual`): at the loose `scan_rtol` for the open modes of every
   point that reached a grid point (shape (P, M)), and at the tight `rtol` for the one mode that
   each refining point evaluates (shape (P, 1)); a kernel whose lanes are all idle is not called.

The phases then update on the host (the same rules for every point, vectorised over the batch):

- `ScanPhase`: the scan rule (`scan_rule`): a mode is resolved at its first sign change between
  two valid grid points (a `Bracket`) or at its first invalid point (a Riccati blow-up, a failed
  solve, the end of the base-state branch), so a root is never reported past a point where the
  method could not look; `no_bifurcation` at the end of the grid. The **root-pair safeguard**
  (`dip_rule`): a mode whose residual keeps its sign at three consecutive grid points while
  |residual| has a local minimum at the middle one may hide two roots between them;
- `PairPhase`: a golden-section search of |residual| over such a dip, one trial point per
  iteration, until the residual changes sign (a bracket of the mode's first root, refined as any
  other) or the interval is narrower than `pair_rtol` (no pair: the scan goes on);
- `RefinePhase`: one Chandrupatla step (`_bracket.ChandrupatlaRule`, the rule of the Optimistix
  root finder `_rootfind.Chandrupatla`) per trial point, one bracket after another. A root is
  accepted only if |residual| dropped below `pole_factor` times its size at the bracket ends: a
  sign change through a pole keeps it large (`root_failed`). A failed solve inside the bracket
  is the method's failure, reported with its own status, never used as a value.

A point that used its step budget (`max_path` continuation steps, `max_refine` per root) before
the end of its grid ends `budget_exhausted` with its `eta_end`. The statistics of a search
(`Search.stats`) are read from its final state.

Why a host loop and small kernels: a single compiled program holding the whole search (a
vmapped continuation step with its Newton loop, the tables, two Riccati solves and the phase
logic inside one `while_loop`) took 12-15 s to trace and compile and was rebuilt for every scene
structure, mode bucket, point bucket and search setting; the kernels are a few seconds together,
independent of the search's settings and of the mode count (all but the residual), and shared by
every job. The host's work per iteration is a few dozen NumPy operations on (P, M) arrays.
"""

from __future__ import annotations

import dataclasses
import types

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._bracket import ChandrupatlaRule, ChandrupatlaState, secant
from ._continuation import Path
from ._kernels import HostResidual, HostState, HostTracker, Kernels, blank_lanes, blank_root
from ._kinematics import path_eta, path_gamma
from ._methods import AbstractImpedanceMethod
from ._results import CODES
from ._scene import Scene

__all__ = ["Bracket", "GrowthSearch", "accept_root", "build_kernels", "dip_rule", "path_eta", "path_gamma",
           "scan_brackets", "scan_rule", "search_points"]


def _xp(x):
    """`jax.numpy` for JAX values (inside a program or not), `numpy` for host values."""
    return jnp if isinstance(x, (jax.Array, jax.core.Tracer)) else np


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

    The search runs on the host (`search_points`): none of these settings is part of a compiled
    program, so changing any of them compiles nothing.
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

    @staticmethod
    def _scale(Gv, xp):
        """m / |1 - Gv|, m = min(Gv, |1 - Gv|): the margin's scale in units of the span (1 for Gv >= 1/2)."""
        span = xp.abs(1.0 - Gv)
        return xp.minimum(Gv, span) / xp.where(span > 0, span, 1.0)

    def eta_end(self, scene: Scene):
        """The end of the searched growth path (see `rho_margin`, `eta_max`); infinite for Gv = 1
        (no differential growth: eta/gamma stays 1). Array-valued for a batch of scenes."""
        xp = _xp(scene.Gv)
        Gv = xp.asarray(scene.Gv, xp.float64)
        d = xp.asarray(self.rho_margin, xp.float64) * self._scale(Gv, xp)  # the end's x
        # x = d: eta/gamma = Gv + d (1 - Gv), eta = (Gv + d (1 - Gv)) / d
        with np.errstate(divide="ignore", invalid="ignore"):
            asymptote = xp.where(Gv == 1.0, xp.inf, (Gv + d * (1.0 - Gv)) / d)
        return xp.minimum(xp.asarray(self.eta_max, xp.float64), asymptote)

    def grid(self, scene: Scene):
        """The scan grid of eta, (n_scan,) for a scene, (P, n_scan) for a batch (leaves (P,))."""
        xp = _xp(scene.Gv)
        Gv = xp.asarray(scene.Gv, xp.float64)[..., None]
        eta_end = self.eta_end(scene)[..., None]
        rho_end = eta_end / ((eta_end - 1.0) / Gv + 1.0)
        x_end = (rho_end - Gv) / (1.0 - Gv)
        c = xp.asarray(self.grid_c, xp.float64) * self._scale(Gv, xp)
        x = (1.0 + c) * ((x_end + c) / (1.0 + c)) ** xp.linspace(0.0, 1.0, self.n_scan) - c
        rho = Gv + x * (1.0 - Gv)
        eta = rho * (1.0 - Gv) / (rho - Gv)
        ones = xp.ones_like(eta[..., :1])
        return xp.concatenate([ones, eta[..., 1:-1], eta_end * ones], axis=-1)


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
    a2, a1, a0 = abs(v2), abs(v1), abs(value)
    same = (v2 * v1 > 0.0) & (v1 * value > 0.0)
    return open_ & ok2 & ok1 & valid & same & (a1 <= pair_factor * a2) & (a1 <= pair_factor * a0)


def scan_brackets(values, valid):
    """`scan_rule` applied along the rows of (n, M) residual values: for each mode the index k
    of its bracket [k-1, k], whether one was found, and the index where the mode was resolved
    (n if never). Used by the tests on synthetic residuals; the search applies the same rule."""
    values, valid = np.asarray(values, np.float64), np.asarray(valid, bool)
    n, M = values.shape
    v_prev, ok_prev = np.full(M, np.nan), np.zeros(M, bool)
    resolved, found = np.zeros(M, bool), np.zeros(M, bool)
    k_br, k_res = np.full(M, -1), np.full(M, n)
    with np.errstate(invalid="ignore"):
        for k in range(n):
            f, b = scan_rule(v_prev, ok_prev, resolved, values[k], valid[k], k == 0)
            k_br = np.where(f, k, k_br)
            k_res = np.where(f | b, k, k_res)
            upd = ~resolved
            v_prev, ok_prev = np.where(upd, values[k], v_prev), np.where(upd, valid[k], ok_prev)
            resolved, found = resolved | f | b, found | f
    return k_br, found, k_res


def accept_root(f_best, scale, pole_factor):
    """A converged bracket holds a root only if |residual| fell below `pole_factor` times its
    size at the bracket ends: through a pole the sign changes too, but |residual| stays large."""
    xp = _xp(f_best)
    return xp.isfinite(f_best) & (xp.abs(f_best) <= pole_factor * scale)


def _where(c, a, b):
    """`np.where(c, a, b)` field by field of two records of (P,) arrays (NamedTuples, possibly
    holding tuples: a root finder's auxiliary output)."""
    if isinstance(a, tuple):
        return type(a)(*(_where(c, x, y) for x, y in zip(a, b, strict=True))) if hasattr(a, "_fields") else \
            tuple(_where(c, x, y) for x, y in zip(a, b, strict=True))
    return np.where(c, a, b)


def _at(a, j):
    """a[p, j[p]] for every row p of a (P, M) array (j clipped to >= 0)."""
    return a[np.arange(a.shape[0]), np.maximum(j, 0)]


_SCAN, _REFINE, _DONE, _PAIRS = 0, 1, 2, 3
_GOLD = 0.3819660112501051  # 2 - the golden ratio


@dataclasses.dataclass(frozen=True)
class Bracket:
    """The brackets of every point and mode (P, M): eta at the ends, the residual there (of opposite
    signs), and lambda_i there (the refinement's predictor interpolates it)."""

    lo: np.ndarray
    hi: np.ndarray
    f_lo: np.ndarray
    f_hi: np.ndarray
    lam_lo: np.ndarray
    lam_hi: np.ndarray

    def pick(self, j):
        """The brackets of modes j[p] of the points p: a `Bracket` of (P,) arrays."""
        idx = (np.arange(self.lo.shape[0]), np.maximum(j, 0))
        return Bracket(self.lo[idx], self.hi[idx], self.f_lo[idx], self.f_hi[idx], self.lam_lo[idx], self.lam_hi[idx])

    def set(self, mask, new: Bracket) -> Bracket:
        """Where `mask` (P, M): the brackets of `new` ((P, M) or (P, 1) arrays)."""
        return Bracket(*(np.where(mask, getattr(new, f.name), getattr(self, f.name))
                         for f in dataclasses.fields(self)))


@dataclasses.dataclass(frozen=True)
class Modes:
    """The scan's findings per point and mode (P, M)."""

    v_prev: np.ndarray
    ok_prev: np.ndarray
    v_prev2: np.ndarray  # the two grid values before v_prev (the root-pair safeguard)
    ok_prev2: np.ndarray
    v_prev3: np.ndarray
    dip: np.ndarray  # a dip (`dip_rule`) waiting for its pair search
    resolved: np.ndarray
    found: np.ndarray  # a bracket was found
    result: np.ndarray  # the status of a mode resolved without a bracket
    eta_end: np.ndarray  # how far along the path each mode was searched
    bracket: Bracket


@dataclasses.dataclass(frozen=True)
class Scan:
    """Per point (P): the continuation along the path and the position on the grid."""

    tr: HostTracker
    k: np.ndarray  # next grid point
    lam_k: np.ndarray  # lambda_i at the last grid point ...
    lam_k1: np.ndarray  # ... and at the two before it
    lam_k2: np.ndarray
    steps: np.ndarray  # continuation steps taken


@dataclasses.dataclass(frozen=True)
class Refine:
    """Per point and mode (P, M): the root finder of every bracket, all refined at once."""

    active: np.ndarray  # being refined
    root: ChandrupatlaState  # (P, M) fields
    steps: np.ndarray
    fail: np.ndarray  # the status of a failed solve inside the bracket (0: none)


@dataclasses.dataclass(frozen=True)
class Pair:
    """Per point (P): the golden-section search for a root pair of mode j inside a dip, on
    u = sign * residual over the bracketed minimum a < m < b (u(m) < u(a), u(b))."""

    j: np.ndarray
    x: np.ndarray  # (3, P): a, m, b
    u: np.ndarray  # (3, P): u at a, m, b
    lam: np.ndarray  # (3, P): lambda_i at a, m, b
    sign: np.ndarray
    steps: np.ndarray


@dataclasses.dataclass(frozen=True)
class Found:
    """The critical states found per point and mode (P, M)."""

    result: np.ndarray
    eta: np.ndarray
    lam_i: np.ndarray
    lam_o: np.ndarray
    eta_end: np.ndarray  # where a failed refinement stopped: its last trial point


@dataclasses.dataclass(frozen=True)
class Search:
    """The state of a batch's search: its phase per point, each phase's state, the findings and
    the statistics of the work done (counted as it is done)."""

    phase: np.ndarray
    scan: Scan
    modes: Modes
    refine: Refine
    pair: Pair
    found: Found
    stats: dict


def _replace(obj, **kw):
    return dataclasses.replace(obj, **kw)


class ScanPhase:
    """The scan along the grid: the scan rule, the root-pair safeguard and the end of the path."""

    @staticmethod
    def update(s: Search, tr_out: HostTracker, st: HostState, reached, res: HostResidual, etas,
               search: GrowthSearch):
        """After one continuation step of every point on the path: the scan rule at the points that
        reached their next grid point, and the end of the path (branch end, step budget, end of
        the grid). Returns (scan, modes, done)."""
        P, n = etas.shape
        on_path = s.phase == _SCAN
        md, pa = s.modes, s.scan
        at_grid = on_path & reached
        tr = _where(on_path, tr_out, pa.tr)
        steps = pa.steps + on_path
        valid = res.ok & np.isfinite(res.value)
        k = pa.k
        found_k, bad_k = scan_rule(md.v_prev, md.ok_prev, md.resolved, res.value, valid, (k == 0)[:, None])
        at = at_grid[:, None]
        new_found = at & found_k
        bad = at & bad_k
        # the root-pair safeguard: a dip of |residual| over the last three grid points without a sign change
        dip_new = at & ~found_k & ~bad_k & (k >= 2)[:, None] & dip_rule(
            md.v_prev2, md.ok_prev2, md.v_prev, md.ok_prev, res.value, valid, ~md.resolved, float(search.pair_factor))
        rows = np.arange(P)
        eta_here = etas[rows, np.minimum(k, n - 1)][:, None]
        eta_prev = etas[rows, np.maximum(k - 1, 0)][:, None]
        bad_code = np.where(res.result != 0, res.result, CODES.riccati_blowup)
        upd = at & ~md.resolved
        result = np.where(bad, bad_code, md.result)
        eta_end = np.where(bad, eta_here, md.eta_end)
        resolved = md.resolved | new_found | bad
        # where a point's path stopped: its branch ended (a fold, Gent locking), or it ran out of steps
        eta_stop = np.where(tr.s >= 1.0, tr.s, 1.0)[:, None]  # eta at the tracker (`Path.at` on the path)
        ended = (on_path & (tr.result != 0))[:, None] & ~resolved
        out_of_steps = (on_path & (tr.result == 0) & ~at_grid & (steps >= search.max_path))[:, None] & ~resolved
        result = np.where(ended, tr.result[:, None], np.where(out_of_steps, CODES.budget_exhausted, result))
        eta_end = np.where(ended | out_of_steps, eta_stop, eta_end)
        resolved = resolved | ended | out_of_steps
        k = k + at_grid
        # no bifurcation up to the end of the grid (a mode with a dip there: after its pair search)
        grid_end = (on_path & (k >= n))[:, None] & ~resolved & ~dip_new
        result = np.where(grid_end, CODES.no_bifurcation, result)
        eta_end = np.where(grid_end, etas[:, -1:], eta_end)
        resolved = resolved | grid_end
        new = Bracket(eta_prev, eta_here, md.v_prev, res.value, pa.lam_k[:, None], st.lam_i[:, None])
        modes = Modes(
            v_prev=np.where(upd, res.value, md.v_prev), ok_prev=np.where(upd, valid, md.ok_prev),
            v_prev2=np.where(upd, md.v_prev, md.v_prev2), ok_prev2=np.where(upd, md.ok_prev, md.ok_prev2),
            v_prev3=np.where(upd, md.v_prev2, md.v_prev3), dip=md.dip | dip_new, resolved=resolved,
            found=md.found | new_found, result=result.astype(np.int32), eta_end=eta_end,
            bracket=md.bracket.set(new_found, new))
        scan = Scan(tr=tr, k=k, lam_k=np.where(at_grid, st.lam_i, pa.lam_k),
                    lam_k1=np.where(at_grid, pa.lam_k, pa.lam_k1), lam_k2=np.where(at_grid, pa.lam_k1, pa.lam_k2),
                    steps=steps)
        return scan, modes, on_path & np.all(resolved, axis=1)


class RefinePhase:
    """The refinement of every bracket of a point at once by Chandrupatla's rule, one trial point
    per bracket and iteration (each bracket on a lane of its own, `_kernels.Kernels.probe`)."""

    def __init__(self, search):
        self.rule = ChandrupatlaRule(rtol=float(search.rtol), atol=0.0)
        self.search = search

    def init(self, P: int, M: int) -> Refine:
        one = np.ones((P, M))
        root = self.rule.start(1.5 * one, one, 2.0 * one, -one, one, (0.0 * one, 0.0 * one), xp=np)
        zeros = np.zeros((P, M), np.int32)
        return Refine(active=np.zeros((P, M), bool), root=root, steps=zeros, fail=zeros)

    def start(self, rf: Refine, md: Modes, points) -> Refine:
        """The root finders of every bracket of the points `points` (a (P,) mask), each from its
        secant estimate."""
        b = md.bracket
        at = points[:, None] & md.found
        fresh = self.rule.start(secant(b.lo, b.hi, b.f_lo, b.f_hi, xp=np), b.lo, b.hi, b.f_lo, b.f_hi,
                                (np.zeros_like(b.lo), np.zeros_like(b.lo)), xp=np)
        zero = np.zeros_like(rf.steps)
        return Refine(active=rf.active | at, root=_where(at, fresh, rf.root), steps=np.where(at, zero, rf.steps),
                      fail=np.where(at, zero, rf.fail))

    def tasks(self, rf: Refine, md: Modes, tr: HostTracker):
        """The trial of every bracket being refined: (p, j, trial point, tracker at the bracket's
        left end with the secant of lambda_i across the bracket as tangent, root finder)."""
        p, j = np.nonzero(rf.active)
        root = ChandrupatlaState(*(v[p, j] for v in rf.root[:-1]), tuple(v[p, j] for v in rf.root[-1]))
        xt = ChandrupatlaRule.next_point(root)
        b = md.bracket
        lo, lam_lo = b.lo[p, j], b.lam_lo[p, j]
        slope = (b.lam_hi[p, j] - lam_lo) / (b.hi[p, j] - lo)
        return p, j, xt, _trial(tr, p, lo, lam_lo, slope, xt), root

    def update(self, rf: Refine, found: Found, md: Modes, p, j, xt, st: HostState, res: HostResidual,
               stepped: ChandrupatlaState):
        """After one trial point of the brackets (p, j): `stepped` their root finders after it (the
        rule's step on the residual where it is usable, NaN where not: the residual kernel takes
        that step). Returns (refine, found)."""
        search = self.search
        value, ok, code = res.value[:, 0], res.ok[:, 0], res.result[:, 0]
        base_ok = st.result == 0
        usable = base_ok & ok & np.isfinite(value)
        # a failed solve inside the bracket is the method's failure, reported as such, never a value
        fail0 = rf.fail[p, j]
        fail = np.where(~usable & (fail0 == 0), np.where(base_ok & (code != 0), code, CODES.root_failed), fail0)
        steps = rf.steps[p, j] + 1
        finished = stepped.done | (steps >= search.max_refine)
        scale = np.maximum(np.abs(md.bracket.f_lo[p, j]), np.abs(md.bracket.f_hi[p, j]))
        converged = stepped.done & accept_root(stepped.f_best, scale, search.pole_factor) & (fail == 0)
        code_j = np.where(converged, CODES.ok, np.where(fail != 0, fail, CODES.root_failed))
        f, fp, fj = finished, p[finished], j[finished]
        result, eta, lam_i, lam_o, eta_end = (v.copy() for v in (found.result, found.eta, found.lam_i, found.lam_o,
                                                                   found.eta_end))
        result[fp, fj] = code_j[f]
        eta[fp, fj] = stepped.x_best[f]
        lam_i[fp, fj], lam_o[fp, fj] = stepped.aux_best[0][f], stepped.aux_best[1][f]
        bad = f & ~converged
        eta_end[p[bad], j[bad]] = xt[bad]
        root = ChandrupatlaState(*(_scatter(v, p, j, n) for v, n in zip(rf.root[:-1], stepped[:-1], strict=True)),
                                 tuple(_scatter(v, p, j, n) for v, n in zip(rf.root[-1], stepped[-1], strict=True)))
        active = rf.active.copy()
        active[fp, fj] = False
        return (Refine(active=active, root=root, steps=_scatter(rf.steps, p, j, steps),
                       fail=_scatter(rf.fail, p, j, fail)),
                Found(result=result, eta=eta, lam_i=lam_i, lam_o=lam_o, eta_end=eta_end))


def _scatter(a, p, j, v):
    out = a.copy()
    out[p, j] = v
    return out


def _trial(tr: HostTracker, p, lo, lam_lo, slope, xt) -> HostTracker:
    """The trackers of trial points of points p: at `lo` (the left end of their bracket or pair
    interval) with lambda_i `lam_lo` and the tangent `slope`, one step to `xt`; the branch's sign,
    locking fraction and step count those of the point's path."""
    return HostTracker(s=lo, lam=lam_lo, dlam=slope, sign=tr.sign[p], ds=xt - lo, locking=tr.locking[p],
                       result=np.zeros(len(p), np.int32), steps=tr.steps[p])


class PairPhase:
    """The golden-section search for a root pair inside a dip of |residual| (`dip_rule`)."""

    def __init__(self, search: GrowthSearch):
        self.search = search

    @staticmethod
    def init(P: int) -> Pair:
        one = np.ones(P)
        three = np.stack([one, 1.5 * one, 2.0 * one])
        return Pair(j=np.full(P, -1, np.int32), x=three, u=three, lam=three, sign=one, steps=np.zeros(P, np.int32))

    @staticmethod
    def trial(pr: Pair):
        """The next trial point of the golden section: into the larger part of [a, b] beside m."""
        a, m, b = pr.x
        return np.where(b - m > m - a, m + _GOLD * (b - m), m - _GOLD * (m - a))

    @staticmethod
    def start(pair: Pair, md: Modes, sc: Scan, etas, start_at, j_new) -> Pair:
        """Where `start_at`: the pair search of mode j_new over the last three grid points (the dip)."""
        P, n = etas.shape
        rows = np.arange(P)
        x = np.stack([etas[rows, np.clip(sc.k - d, 0, n - 1)] for d in (3, 2, 1)])
        v = np.stack([_at(w, j_new) for w in (md.v_prev3, md.v_prev2, md.v_prev)])
        sign = np.sign(v[1])
        lam = np.stack([sc.lam_k2, sc.lam_k1, sc.lam_k])
        w = lambda a, b: np.where(start_at, a, b)  # (the (3, P) leaves broadcast on their last axis)
        return Pair(j=w(j_new, pair.j), x=w(x, pair.x), u=w(sign * v, pair.u), lam=w(lam, pair.lam),
                    sign=w(sign, pair.sign), steps=w(0, pair.steps))

    def update(self, s: Search, xt, st: HostState, res: HostResidual, etas):
        """After one trial point: a sign change is a bracket of the mode's first root (between the
        trial point and the nearest point on its left, all of whose values kept the sign);
        otherwise the golden section narrows the minimum. Without a pair the mode stays open (or,
        at the end of the grid, `no_bifurcation`). Returns (pair, modes, finished, hit)."""
        pr, md, search = s.pair, s.modes, self.search
        pairing = s.phase == _PAIRS
        a, m, b = pr.x
        ua, um, ub = pr.u
        la, lm, lb = pr.lam
        f, ok = res.value[:, 0], res.ok[:, 0]
        usable = (st.result == 0) & ok & np.isfinite(f)
        u = pr.sign * f
        hit = pairing & usable & (u <= 0.0)
        right = xt > m
        lower = u < um  # the new point is the new minimum
        x_new = np.stack([np.where(lower, np.where(right, m, a), np.where(right, a, xt)),
                          np.where(lower, xt, m),
                          np.where(lower, np.where(right, b, m), np.where(right, xt, b))])

        def pick(va, vm, vb, vt):
            return np.stack([np.where(lower, np.where(right, vm, va), np.where(right, va, vt)),
                             np.where(lower, vt, vm),
                             np.where(lower, np.where(right, vb, vm), np.where(right, vt, vb))])

        u_new, lam_new = pick(ua, um, ub, u), pick(la, lm, lb, st.lam_i)
        steps = pr.steps + pairing
        narrow = x_new[2] - x_new[0] <= float(search.pair_rtol) * x_new[2]
        finished = pairing & (hit | ~usable | narrow | (steps >= search.max_pair))
        # the bracket of a pair: the trial point and the nearest point left of it (m if it is left, else a)
        lo, u_lo, lam_lo = np.where(right, m, a), np.where(right, um, ua), np.where(right, lm, la)
        new = Bracket(*(v[:, None] for v in (lo, xt, pr.sign * u_lo, f, lam_lo, st.lam_i)))
        at_j = (np.arange(md.found.shape[1])[None, :] == pr.j[:, None]) & finished[:, None]
        found_j = at_j & hit[:, None]
        at_end = (s.scan.k >= etas.shape[1])[:, None] & at_j & ~found_j  # no pair, and the grid has ended
        modes = _replace(md, dip=md.dip & ~at_j, found=md.found | found_j, resolved=md.resolved | found_j | at_end,
                         bracket=md.bracket.set(found_j, new),
                         result=np.where(at_end, CODES.no_bifurcation, md.result).astype(np.int32),
                         eta_end=np.where(at_end, etas[:, -1:], md.eta_end))
        keep = pairing & ~finished
        pair = Pair(j=pr.j, x=np.where(keep, x_new, pr.x), u=np.where(keep, u_new, pr.u),
                    lam=np.where(keep, lam_new, pr.lam), sign=pr.sign, steps=steps)
        return pair, modes, finished, hit


def _numbers(search: GrowthSearch) -> types.SimpleNamespace:
    """The search's settings as Python numbers."""
    return types.SimpleNamespace(**{f.name: (int(v) if isinstance(v, int) else float(v))
                                    for f in dataclasses.fields(search) for v in [getattr(search, f.name)]})


def _next(found, after):
    """The first mode index > after with a bracket, per point (-1 if none)."""
    idx = np.arange(found.shape[1])
    cand = found & (idx[None, :] > after[:, None])
    return np.where(np.any(cand, axis=1), np.argmax(cand, axis=1), -1).astype(np.int32)


def _skipped(P: int, M: int) -> HostResidual:
    """The record of a residual not evaluated (zeros; no lane needed it)."""
    z = np.zeros((P, M))
    return HostResidual(z, z.astype(bool), np.zeros((), np.int32), z.astype(np.int32))


def _host(tree):
    return jax.tree.map(np.asarray, tree)


_STATS = ("riccati_solves", "mode_solves", "refine_steps", "iterations", "pair_searches", "pair_steps",
          "pairs_found")


def _growth_path(method: AbstractImpedanceMethod) -> Path:
    """The continuation's path object of a growth-path search (its growth set per lane by the goals)."""
    return Path(gamma_t=np.ones(()), eta_t=np.ones(()), on_path=True, quadrature=method.quadrature)


def search_points(scenes: Scene, m, active, method: AbstractImpedanceMethod, search: GrowthSearch, *,
                  progress=None, in_memory: bool = False) -> dict:
    """First critical state of every mode in `m` (1-D, shared) for every point of `scenes` (a Scene
    whose array leaves have a leading point axis P) on its growth path.

    `active` (bool, like `m`, or per point (P, M)) marks the modes to search (padding modes and
    padding points are left alone). Returns a dict of NumPy (P, M) arrays (eta, lambda_i,
    lambda_o, result, eta_end) and the statistics of the whole batch (`stats`). `progress` is
    called with a line of text before a kernel is compiled or loaded; `in_memory`: the kernels
    are jitted in memory only (points sharded over several devices)."""
    host = _host(scenes)
    P = int(np.shape(host.Gv)[0])
    m = np.asarray(m, np.float64)
    M = m.shape[0]
    no_growth = host.Gv == 1.0
    # the scenes as the kernels take them (array leaves, the Gv = 1 points given a stand-in growth path)
    Gv = np.where(no_growth, 0.5, host.Gv)
    sc = eqx.tree_at(lambda q: q.Gv, scenes, jnp.asarray(Gv))
    host = eqx.tree_at(lambda q: q.Gv, host, Gv)
    etas = search.grid(types.SimpleNamespace(Gv=Gv))
    path_obj = _growth_path(method)
    search = _numbers(search)  # the settings as plain numbers (an eqx.Module's attributes are slow to read)
    refine_phase, pair_phase = RefinePhase(search), PairPhase(search)
    f64 = lambda v: np.full((P, M), v, np.float64)
    resolved0 = ~np.broadcast_to(np.asarray(active, bool), (P, M)) | no_growth[:, None]
    no = np.zeros((P, M), bool)
    bracket0 = Bracket(f64(1.0), f64(2.0), f64(-1.0), f64(1.0), f64(1.0), f64(1.0))
    modes = Modes(v_prev=f64(np.nan), ok_prev=no, v_prev2=f64(np.nan), ok_prev2=no, v_prev3=f64(np.nan), dip=no,
                  resolved=resolved0.copy(), found=no, result=np.zeros((P, M), np.int32), eta_end=f64(np.nan),
                  bracket=bracket0)
    zeros_i = np.zeros(P, np.int32)
    one = np.ones(P)
    tr0 = HostTracker(s=np.zeros(P), lam=one, dlam=np.zeros(P), sign=np.zeros(P), ds=np.full(P, 0.125),
                      locking=np.zeros(P), result=zeros_i, steps=zeros_i)
    scan = Scan(tr=tr0, k=zeros_i, lam_k=one, lam_k1=one, lam_k2=one, steps=zeros_i)
    found = Found(result=np.zeros((P, M), np.int32), eta=f64(np.nan), lam_i=f64(np.nan), lam_o=f64(np.nan),
                  eta_end=f64(np.nan))
    phase = np.where(np.all(resolved0, axis=1), _DONE, _SCAN).astype(np.int32)
    s = Search(phase=phase, scan=scan, modes=modes, refine=refine_phase.init(P, M), pair=pair_phase.init(P),
               found=found, stats={k: 0 for k in _STATS})
    m_all = np.broadcast_to(m, (P, M))
    # Every point's path is bounded by `max_path` steps and each refinement by `max_refine`, so this
    # limit only guards against a loop that would not end.
    limit = search.max_path + M * (search.max_refine + search.max_pair) + 2
    # the most brackets at once: the real points times their real modes (padding lanes are computed too)
    act = np.broadcast_to(np.asarray(active, bool), (P, M))
    brackets = max(1, int(np.sum(np.any(act, axis=1))) * int(np.max(np.sum(act, axis=1), initial=1)))
    kernels = Kernels(method, sc, host, path_obj, search.rtol, M, brackets, in_memory=in_memory, progress=progress)
    if not in_memory and np.any(s.phase != _DONE):
        kernels.build()  # every executable side by side before the first iteration needs them
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        while np.any(s.phase != _DONE) and s.stats["iterations"] < limit:
            s = _iteration(s, kernels, search, refine_phase, pair_phase, etas, m, m_all)
    md, fd = s.modes, s.found
    code = np.where(md.found, fd.result, md.result)
    eta_end = np.where(md.found, fd.eta_end, md.eta_end)
    # A point the loop left unfinished: a mode it had not resolved or refined has no answer (never
    # `ok` with a NaN) and says where its search stood (its bracket's end, or the path's last point).
    act = np.broadcast_to(np.asarray(active, bool), (P, M))
    open_ = (s.phase != _DONE)[:, None] & act & ((md.found & (fd.result == CODES.ok) & ~np.isfinite(fd.eta))
                                                 | ~md.resolved)
    stood = np.where(md.found, md.bracket.hi, np.where(s.scan.tr.s >= 1.0, s.scan.tr.s, 1.0)[:, None])
    code = np.where(open_, CODES.budget_exhausted, code)
    eta_end = np.where(open_, stood, eta_end)
    code = np.where(no_growth[:, None], CODES.no_differential_growth, code)
    good = code == CODES.ok
    nan = lambda v: np.where(good, v, np.nan)
    stats = dict(s.stats, scan_points=int(np.sum(s.scan.k)), path_steps=int(np.sum(s.scan.steps)),
                 kernel_calls=kernels.calls, diffrax_steps=kernels.diffrax_steps)
    return dict(eta=nan(fd.eta), lam_i=nan(fd.lam_i), lam_o=nan(fd.lam_o), result=code.astype(np.int32),
                eta_end=np.where(good | no_growth[:, None], np.nan, eta_end), stats=stats)


def build_kernels(scenes: Scene, m, method: AbstractImpedanceMethod, search: GrowthSearch, brackets: int, *,
                  progress=None) -> None:
    """Compile (or load) every executable `search_points(scenes, m, ...)` would use for `brackets`
    brackets at once (real points times real modes), without searching (`egjax warmup`)."""
    host = _host(scenes)
    path_obj = _growth_path(method)
    Kernels(method, scenes, host, path_obj, search.rtol, np.shape(m)[0], brackets, progress=progress).build()


def _iteration(s: Search, kernels: Kernels, search, refine_phase: RefinePhase, pair_phase: PairPhase, etas, m,
               m_all) -> Search:
    """One iteration of the search: the kernels on the point lanes (the path steps and the scan)
    and on the bracket lanes (a trial point of every bracket being refined and of every root-pair
    search), then the phase updates."""
    P, n = etas.shape
    M = m_all.shape[1]
    on_path, pairing = s.phase == _SCAN, s.phase == _PAIRS
    md, pa, rf, pr = s.modes, s.scan, s.refine, s.pair
    none = np.zeros(P, bool)
    # --- the point lanes: a continuation step of every point on its path towards its next grid
    # point, and the scan's residual of the open modes of the points that reached it
    res_scan, scan_mask = _skipped(P, M), np.zeros((P, M), bool)
    if np.any(on_path):
        goal = etas[np.arange(P), np.minimum(pa.k, n - 1)]
        tr_out, st_path, reached = kernels.path_step(pa.tr, goal, on_path)
        scan_mask = (on_path & reached)[:, None] & ~md.resolved
        if np.any(scan_mask):
            res_scan = kernels.scan(st_path, scan_mask, m_all)
    # --- the bracket lanes: one base-state solve at the trial point of each task, from the left end
    # of its bracket (or pair interval) with the secant of lambda_i as predictor, and its residual
    rp, rj, rxt, rtr, rroot = refine_phase.tasks(rf, md, pa.tr)
    pp = np.flatnonzero(pairing)
    nr = len(rp)
    if len(pp):
        a, b = pr.x[0][pp], pr.x[2][pp]
        pxt = PairPhase.trial(pr)[pp]
        ptr = _trial(pa.tr, pp, a, pr.lam[0][pp], (pr.lam[2][pp] - pr.lam[0][pp]) / (b - a), pxt)
        tp = np.concatenate([rp, pp])
        ttr = HostTracker(*(np.concatenate([x, y]) for x, y in zip(rtr, ptr, strict=True)))
        txt = np.concatenate([rxt, pxt])
        tm = np.concatenate([m[rj], m[pr.j[pp]]])
        blank = blank_root(len(pp))
        troot = ChandrupatlaState(*(np.concatenate([x, y]) for x, y in zip(rroot[:-1], blank[:-1], strict=True)),
                                  tuple(np.concatenate([x, y]) for x, y in zip(rroot[-1], blank[-1], strict=True)))
    else:
        tp, ttr, txt, tm, troot = rp, rtr, rxt, m[rj], rroot
    if len(tp):
        st_t, res_t, stepped_t = kernels.probe(tp, ttr, txt, tm, troot)
    # --- the scan phase (each phase's update only where some point is in it)
    scan, modes, path_done = s.scan, s.modes, none
    if np.any(on_path):
        scan, modes, path_done = ScanPhase.update(s, tr_out, st_path, reached, res_scan, etas, search)
    # --- the refinement of every bracket
    refine, found = rf, s.found
    if nr:
        cut = lambda x: x[:nr]
        refine, found = refine_phase.update(
            rf, s.found, md, rp, rj, rxt, HostState(*(cut(v) for v in st_t)),
            HostResidual(cut(res_t.value), cut(res_t.ok), res_t.num_steps, cut(res_t.result)),
            ChandrupatlaState(*(cut(v) for v in stepped_t[:-1]), tuple(cut(v) for v in stepped_t[-1])))
    # --- the pair phase (it reads the modes as the scan left them: a point is in one phase)
    pair, pair_done, hit = s.pair, none, none
    if len(pp):
        xt_p, st_p, res_p = _per_point(P, pp, txt[nr:], st_t, res_t, nr)
        pair, modes, pair_done, hit = pair_phase.update(_replace(s, modes=modes, scan=scan), xt_p, st_p, res_p, etas)
    # --- next phase: a dip waiting for its pair search, then the scan goes on; then all brackets
    all_res = np.all(modes.resolved, axis=1)
    j_dip = _next(modes.dip, np.full(P, -1))
    to_pair = (on_path | pair_done) & (j_dip >= 0)
    if np.any(to_pair):
        pair = PairPhase.start(pair, modes, scan, etas, to_pair, j_dip)
    to_path = pair_done & (j_dip < 0) & ~all_res
    start_at = (path_done & ~to_pair) | (pair_done & (j_dip < 0) & all_res)
    if np.any(start_at):
        refine = refine_phase.start(refine, modes, start_at)
    busy = np.any(refine.active, axis=1)
    phase = np.where(start_at, np.where(busy, _REFINE, _DONE), s.phase)
    phase = np.where((phase == _REFINE) & ~busy, _DONE, phase)
    phase = np.where(to_pair, _PAIRS, np.where(to_path, _SCAN, phase)).astype(np.int32)
    st_ = s.stats
    n_tasks = len(tp)
    stats = dict(
        st_, riccati_solves=st_["riccati_solves"] + int(np.sum(np.any(scan_mask, axis=1))) + n_tasks,
        mode_solves=st_["mode_solves"] + int(np.sum(scan_mask)) + n_tasks, refine_steps=st_["refine_steps"] + nr,
        iterations=st_["iterations"] + 1, pair_searches=st_["pair_searches"] + int(np.sum(to_pair)),
        pair_steps=st_["pair_steps"] + len(pp), pairs_found=st_["pairs_found"] + int(np.sum(hit)))
    return Search(phase=phase, scan=scan, modes=modes, refine=refine, pair=pair, found=found, stats=stats)


def _per_point(P: int, pp, xt, st_t: HostState, res_t: HostResidual, offset: int):
    """The pair trials' results (tasks offset.. of the bracket lanes) as (P,) arrays at the points `pp`."""
    sl = slice(offset, offset + len(pp))
    xt_p = np.full(P, np.nan)
    xt_p[pp] = xt
    st_p = blank_lanes(P)[0]  # the unloaded shell: valid states for the lanes of no pair trial
    st_p = HostState(*(_put(v, pp, w[sl]) for v, w in zip(st_p, st_t, strict=True)))
    z = np.zeros((P, 1))
    res_p = HostResidual(_put(z, pp, res_t.value[sl]), _put(z.astype(bool), pp, res_t.ok[sl]), res_t.num_steps,
                         _put(z.astype(np.int32), pp, res_t.result[sl]))
    return xt_p, st_p, res_p


def _put(a, idx, v):
    out = a.copy()
    out[idx] = v
    return out
