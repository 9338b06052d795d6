"""Critical loads along a load path at fixed growth: the voltage or the pressure (inner, or external
for P < 0) at which each mode first wrinkles, through folds, and the ordered events along the path.

**The path is a graph over lambda_i.** At fixed growth (gamma, eta) the deformation of the shell
is fixed by its inner stretch lambda_i (Eq. 17), and the load that holds it follows from the
equilibrium Eq. 27: the pressure explicitly, P = int 2 (tau_tt - tau_rr) dr/r at the scene's voltage
(`_base_state.pressure_voltage`), and the voltage from P(V) = P, quadratic in V for an energy
quadratic in D_g (a Newton solve for a saturating dielectric; `voltage_for_stretch`). So the
branch traced by pseudo-arclength continuation (`_limits.trace`, through pull-in and pressure
maxima) is mu = mu(lambda_i), and a fold is an extremum of it. The trace states the range (where
it stops and why: `TRACE_ENDS`) and the folds; the search then runs in lambda_i, where every
point of the branch - before or after a fold - has one coordinate:

1. **scan**: `n_scan` points spaced uniformly in the arclength of the traced branch (lambda_i and
   the load each scaled by its range, so that a branch that moves mostly in one of them is
   resolved in both), the bifurcation residual of every mode at each (`residual` kernel);
2. **root pairs**: where a mode's residual keeps its sign at three consecutive points while the
   middle one is a local minimum of |residual| (`_search.dip_rule`), that interval is subdivided
   (`pair_points` points, `pair_rounds` times around the smallest value) until a sign change
   shows or the dip closes;
3. **refine**: every first sign change is refined in lambda_i by Chandrupatla's rule
   (`_bracket.ChandrupatlaRule`, on the host, all brackets in one kernel call per step) at the
   method's refinement tolerance; a converged bracket whose |residual| stays above `pole_factor`
   times its ends is a pole (`accept_root`), and the scan goes on to the mode's next sign change.

The statuses are those of the growth search: `ok`; `no_bifurcation` where no root comes before
the end of the traced range; `gent_locking` where the trace ends at Gent locking first;
`no_equilibrium` where the branch does not start (no state at the start value); a method failure
(`riccati_blowup`, `coarse_table`, ...) where the residual could not be evaluated before a root.
**Fallbacks** (the default `Auto`): a mode that its table does not resolve is redone with the
finer tables and the reference `OuterRiccati`; a mode whose outer-start impedance blows up before
a root is redone with the inner start (`InnerRiccati`, the other integration direction), and its
`method` says which answered.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._base_state import _finish, base_state_for_stretch, pressure_voltage
from ._bracket import ChandrupatlaRule, ChandrupatlaState, secant
from ._kernels import (
    _L,
    _RESIDUAL_POLY,
    _TABLES_POLY,
    HostResidual,
    HostState,
    _residual_job,
    _tables_job,
    _where_state,
    blank_root,
    fields,
    lane_bucket,
)
from ._limits import TRACE_ENDS, branch
from ._methods import AbstractImpedanceMethod, InnerRiccati, TabulatedRiccati
from ._methods._choice import Auto
from ._programs import Bound, mode_bucket
from ._results import CODES, METHOD_FAILURES, STATUS, STATUS_NAMES
from ._scene import Scene, as_scene, require_electric
from ._search import accept_root, dip_rule

__all__ = ["LOADS", "LoadPath", "LoadSearch", "critical_loads", "load_at"]

LOADS = ("V", "P")
ALONG = ("growth", "V", "P")
LANES = 16  # the lanes of every kernel call of the search
LOCKED = 0.99  # a state this close to Gent locking ((I1 - 3)/J_m) is the end of the branch (`_limits.trace`)


class LoadSearch(eqx.Module):
    """Settings of the search along a load path (module docstring): `n_scan` scan points, the
    root-pair safeguard (`pair_factor` as `GrowthSearch`'s, 0 off; `pair_points`, `pair_rounds`),
    the root's relative tolerance in lambda_i `rtol`, `pole_factor`, `max_refine` root-finder
    steps. None of them is part of a compiled program."""

    n_scan: int = 64
    pair_factor: float = 1.0
    pair_points: int = 6
    pair_rounds: int = 5
    rtol: float = 1e-13
    pole_factor: float = 1e-5
    max_refine: int = 60


def _states_job(along):
    def job(scenes: Scene, gamma, eta, lam):
        def one(sc, g, e, lam_i):
            if along == "P":
                P = pressure_voltage(sc, lam_i, g, e)
                sc = eqx.tree_at(lambda s: s.P, sc, jnp.where(jnp.isfinite(P), P, 0.0))
                return P, _finish(sc, lam_i, g, e, jnp.isfinite(P))
            return base_state_for_stretch(sc, lam_i, g, e)

        mu, st = jax.vmap(one)(scenes, gamma, eta, lam)
        return dict(mu=mu, state=fields(st))

    job.__name__ = f"load_states_{along}"
    return job


_STATES = {a: _states_job(a) for a in LOADS}


def load_at(scene: Scene, along: str, lam_i, gamma=1.0, eta=1.0):
    """(load, BaseState) on the path at inner stretch lambda_i (module docstring): the Pbar
    (along P) or Vbar (along V) that holds it at fixed growth; differentiable (no solver loop for
    an energy quadratic in D_g)."""
    lam_i, gamma, eta = (jnp.asarray(x, jnp.float64) for x in (lam_i, gamma, eta))
    if along == "P":
        P = pressure_voltage(scene, lam_i, gamma, eta)
        sc = eqx.tree_at(lambda s: s.P, scene, P)
        return P, _finish(sc, lam_i, gamma, eta, jnp.isfinite(P))
    return base_state_for_stretch(scene, lam_i, gamma, eta)


def with_load(scene: Scene, along: str, mu):
    """The scene with its V or P set to mu (NaN loads set to 0: their states are not ok)."""
    mu = jnp.where(jnp.isfinite(mu), mu, 0.0) if isinstance(mu, jax.Array) else np.where(np.isfinite(mu), mu, 0.0)
    return eqx.tree_at(lambda s: s.V if along == "V" else s.P, scene, mu)


class _Lanes:
    """The kernels of a load-path search on lanes (each lane one state, or one state and mode):
    the states at given lambda_i, the Stroh tables and the residual, all with symbolic lanes and
    shared with the growth search (the same `residual` and `stroh_tables` programs)."""

    def __init__(self, scene: Scene, along: str, gamma: float, eta: float, method, progress, lanes: int = LANES):
        self.scene, self.along, self.progress, self.method = scene, along, progress, method
        # every call on this many lanes (longer ones in chunks of consecutive points): few shapes to
        # compile, and the states of one Diffrax solve alike (its step size is shared: one state
        # next to Gent locking in a solve of the whole path would exhaust the step budget of all)
        self.B = lane_bucket(lanes)
        self.gamma, self.eta = gamma, eta
        self.tabulated = type(method).prepare_batch is not AbstractImpedanceMethod.prepare_batch
        rtol = np.asarray(method.rtol / 10.0, np.float64)
        self._states = Bound(f"load_states_{along}", _STATES[along], poly=(_L, _L, _L, _L))
        self._tables = Bound("stroh_tables", _tables_job, method, poly=_TABLES_POLY)
        self._residual = Bound("residual", _residual_job, method, rtol, poly=_RESIDUAL_POLY)
        self.evaluations = 0

    def _scenes(self, n: int, mu=None):
        sc = jax.tree.map(lambda x: np.broadcast_to(np.asarray(x), (n,) + np.shape(x)).copy(), self.scene)
        return sc if mu is None else with_load(sc, self.along, np.asarray(mu))

    def states(self, lam):
        """(load, HostState) at the inner stretches `lam` (n,)."""
        lam = np.asarray(lam, np.float64)
        if len(lam) > self.B:
            parts = [self.states(lam[i:i + self.B]) for i in range(0, len(lam), self.B)]
            return (np.concatenate([p[0] for p in parts]),
                    HostState(*(np.concatenate(v) for v in zip(*(p[1] for p in parts), strict=True))))
        n, B = len(lam), self.B
        lam_p = np.ones(B)
        lam_p[:n] = lam
        lam_p[n:] = lam[0] if n else 1.0
        out = self._states(self._scenes(B), np.full(B, self.gamma), np.full(B, self.eta), lam_p,
                           progress=self.progress)
        mu = np.asarray(out["mu"])[:n]
        st = HostState(**{k: np.asarray(v)[:n] for k, v in out["state"].items()})
        return mu, st

    def residual(self, mu, st: HostState, m, active, *, scan: bool) -> HostResidual:
        """Residuals (n, M) of n states (loads mu) for modes m (n, M) where `active`."""
        n, M = np.shape(m)
        if n > self.B:
            parts = [self.residual(mu[i:i + self.B], HostState(*(v[i:i + self.B] for v in st)), m[i:i + self.B],
                                   active[i:i + self.B], scan=scan) for i in range(0, n, self.B)]
            return HostResidual(*(np.concatenate([getattr(p, f) for p in parts]) if f != "num_steps" else None
                                  for f in HostResidual._fields))
        # one mode per lane (a refinement, a root-pair trial) is the growth search's bracket-lane shape
        # (B, 1), whose executables it shares; a scan's modes are padded to a mode bucket
        B, Mb = self.B, (1 if M == 1 else mode_bucket(M))
        pad = lambda x, fill: np.concatenate([x, np.full((B - n,) + x.shape[1:], fill, x.dtype)])
        used = pad(np.asarray(st.result == 0), False)
        st_b = _where_state(used, HostState(*(pad(np.asarray(v), v[0] if len(v) else 0) for v in st)))
        m_b = np.full((B, Mb), 2.0)
        m_b[:n, :M] = m
        a_b = np.zeros((B, Mb), bool)
        a_b[:n, :M] = active
        a_b &= used[:, None]
        scenes = self._scenes(B, pad(np.asarray(mu, np.float64), 0.0))
        prep = self._tables(scenes, st_b, used, progress=self.progress) if self.tabulated else {}
        out = self._residual(scenes, st_b, prep, m_b, a_b, np.asarray(scan), tuple(blank_root(B)), np.ones(B), used,
                             progress=self.progress)
        res = out["residual"]
        self.evaluations += int(np.sum(a_b))
        return HostResidual(np.asarray(res["value"])[:n, :M], np.asarray(res["ok"])[:n, :M], None,
                            np.asarray(res["result"])[:n, :M])


@dataclasses.dataclass
class LoadPath:
    """What `critical_loads` found along a path.

    - `along`, `modes`, `gamma`, `eta`: the path and the modes searched;
    - `modes_out`: per mode a dict `m`, `status`, `load`, `lam_i`, `lam_o`, `folds_before` (how
      many folds of the branch come before the root along the path), `side` ("before" or "after"
      per fold), `method` (the method that answered) and, where a fallback answered, `note`;
    - `folds`: the folds of the traced branch (`limit_points`' dicts: `load`, `lam_i`, ...);
    - `end`: where the trace ended and why (`reason`, `description`, `load`, `lam_i`, the range);
    - `events`: wrinkling (per mode), folds, Gent locking and the end, in their order along the
      path; `first`: the first of them; `branch`: the traced points (`lam_i`, `load` lists), in
      order along the path."""

    along: str
    gamma: float
    eta: float
    modes: list
    results: list
    folds: list
    end: dict
    events: list
    first: dict
    stats: dict
    branch: dict = dataclasses.field(default_factory=dict)

    def __repr__(self):
        rows = ", ".join(f"m={r['m']}: {r['status']}" + (f" {r['load']:.10g}" if r["load"] is not None else "")
                         for r in self.results)
        return f"LoadPath(along={self.along!r}, {rows}; first={self.first.get('kind')})"


def _check(scene: Scene, along: str, load_max):
    if along not in ALONG:
        raise ValueError(f"along must be one of {ALONG}; got {along!r}")
    if along == "V":
        require_electric(scene, 'a critical voltage (critical_loads, along="V")')
        if load_max is not None and not float(load_max) > 0.0:
            raise ValueError(f"load_max along V must be a voltage > 0 (or inf); got {load_max!r}")
    if along == "P" and load_max is not None and (not np.isfinite(float(load_max)) and np.isnan(float(load_max))
                                                  or float(load_max) == 0.0):
        raise ValueError(f"load_max along P must be a pressure other than 0 (< 0: external pressure); got {load_max!r}")


def _scan_points(lam, mu, n: int) -> np.ndarray:
    """n inner stretches spaced uniformly in the scaled arclength of the traced branch (lam, mu)."""
    span_l = max(float(np.ptp(lam)), 1e-300)
    span_m = max(float(np.ptp(mu)), 1e-300)
    ds = np.hypot(np.diff(lam) / span_l, np.diff(mu) / span_m)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    return np.interp(np.linspace(0.0, s[-1], n), s, lam)


def critical_loads(scene: Scene, along: str, modes, *, gamma=1.0, eta=1.0, load_max=None, stretch_max=None,
                   stretch_min=None, method: AbstractImpedanceMethod | None = None,
                   search: LoadSearch | None = None, check_start: bool = True, progress=None) -> LoadPath:
    """The first critical load of every mode along V or P at fixed growth (gamma, eta), through
    folds (module docstring), and the ordered events along the path.

    `load_max`: the end of the range (along P a negative value traces external pressure, the
    shell compressed; default none: the stretch bounds end the trace), `stretch_max` and
    `stretch_min`: the bounds of the elastic inner hoop stretch lambda_i/eta (`limit_points`).
    `method`: default `Auto()` (with the fallbacks of the module docstring; an `Auto` with other
    settings does the same), or any method alone. `check_start`: whether a grown shell's start is
    checked for modes already past their critical growth (`past_at_start`; a growth search at the
    start load: False skips it, and `past_at_start` is None)."""
    from ._api import canonical_scene, check_modes
    from ._programs import _configure

    scene = as_scene(scene)
    _check(scene, along, load_max)
    _configure()
    modes = check_modes(modes)
    if along == "growth":
        return _growth(scene, modes, load_max, stretch_max, method, progress)
    search = LoadSearch() if search is None else search
    gamma, eta = float(gamma), float(eta)
    scene = canonical_scene(scene)
    br = branch(scene, along, gamma, eta, mu_max=load_max, stretch_max=stretch_max, stretch_min=stretch_min,
                progress=progress)
    n = int(br["n"])
    folds, end = _trace_record(br)
    reason = end["reason"]
    stats = dict(evaluations=0, methods=[])
    if reason == "no_start" or n < 2:
        results = [_row(int(m), STATUS.no_equilibrium) for m in modes]
        return _finish_path(along, gamma, eta, modes, results, folds, end, stats)
    lam_t, mu_t = np.array(br["lam_i"][:n]), np.array(br["mu"][:n])
    auto = Auto() if method is None else method if isinstance(method, Auto) else None
    first = auto.choose([scene]) if auto is not None else method
    lanes0 = _Lanes(scene, along, gamma, eta, first, progress)
    if reason == "range_end":  # the range ends at load_max exactly, between the trace's last two points
        lam_t[-1], mu_t[-1] = _at_load(lanes0, lam_t[-2], lam_t[-1], mu_t[-2], mu_t[-1], float(br["mu_max"]))
        end.update(load=float(mu_t[-1]), lam_i=float(lam_t[-1]))
    elif reason == "stretch_bound":  # ... and at the stretch bound exactly (lambda_i = bound x eta)
        bound = end["stretch_max"] if lam_t[-1] > lam_t[0] else end["stretch_min"]
        mu_b, _ = lanes0.states(np.array([bound * eta]))
        if np.isfinite(mu_b[0]):
            lam_t[-1], mu_t[-1] = bound * eta, float(mu_b[0])
            end.update(load=float(mu_t[-1]), lam_i=float(lam_t[-1]))
    lam = _scan_points(lam_t, mu_t, search.n_scan)
    # the start (V = 0, P = 0) is the trace's solved state; its lambda_i holds V = 0 only to the
    # solver's tolerance, so that V^2 (linear in lambda_i there) may come out a rounding error below
    # 0 (no real voltage): the scan starts a 1e-7 part of its first interval inside the branch
    lam[0] += 1e-7 * (lam[1] - lam[0])
    chain = ([first] + Auto.chain(first) + [InnerRiccati(first.integrator, blowup=first.blowup)]
             if auto is not None else [first])
    results: list = [None] * len(modes)
    failed: dict = {}  # mode index -> (status, method) of its first method failure
    todo, k, inner = list(range(len(modes))), 0, []
    while todo:
        meth = chain[k]
        if progress and k:
            progress(f"{len(todo)} mode(s) again with {_method_name(meth)}")
        lanes = lanes0 if k == 0 else _Lanes(scene, along, gamma, eta, meth, progress)
        rows = _search_modes(lanes, modes[todo], lam, reason, search)
        stats["evaluations"] += lanes.evaluations
        stats["methods"].append(_method_name(meth))
        coarse, other = [], []
        for i, row in zip(todo, rows, strict=True):
            row["method"] = _method_name(meth)
            if row["status"] in METHOD_FAILURES:
                failed.setdefault(i, (row["status"], row["method"]))
                (coarse if row["status"] == STATUS.coarse_table else other).append(i)
            elif i in failed:
                row["note"] = f"{failed[i][1]} ended in {failed[i][0]}; {row['method']} answered"
            results[i] = row
        # a table that does not resolve the shell: the next (finer, then the reference method);
        # any other failure of the outer start: the inner start, the chain's last method
        inner += other
        if coarse and k + 1 < len(chain) - 1:
            todo, k = coarse, k + 1
        elif (coarse or inner) and k < len(chain) - 1:
            todo, k, inner = sorted(coarse + inner), len(chain) - 1, []
        else:
            todo = []
    d = float(np.sign(lam_t[-1] - lam_t[0])) or 1.0
    _mark_sides(results, folds, "lam_i", d)
    stats["start"] = (_start_stability(scene, along, gamma, eta, modes, method, progress) if check_start else
                      dict(checked=False, past=None, how="not asked for (check_start=False)"))
    past = stats["start"]["past"]
    for r in results:
        r["past_at_start"] = None if past is None else r["m"] in past
    out = _finish_path(along, gamma, eta, modes, results, folds, end, stats, d)
    out.branch = dict(lam_i=[float(x) for x in lam_t], load=[float(x) for x in mu_t])
    return out


def _trace_record(br: dict) -> tuple[list, dict]:
    """The folds of a traced branch (`_limits.branch`) and where and why the trace ended, as records."""
    reason = list(TRACE_ENDS)[int(br["stop"])]
    folds = [dict(kind="fold", load=float(br["fold_mu"][i]), lam_i=float(br["fold_lam"][i]),
                  status=STATUS_NAMES[int(br["fold_status"][i])]) for i in range(int(br["n_folds"]))]
    end = dict(reason=reason, description=TRACE_ENDS[reason], load=float(br["mu_end"]), lam_i=float(br["lam_end"]),
               load_max=float(br["mu_max"]), stretch_max=float(br["stretch_max"]),
               stretch_min=float(br["stretch_min"]))
    return folds, end


def _mark_sides(results: list, folds: list, key: str, d: float) -> None:
    """Each root's side of each fold along the path (`key` its coordinate there, increasing with
    d along the path) and the number of folds before it (in place)."""
    for r in results:
        if r[key] is not None:
            r["side"] = ["after" if d * (r[key] - f[key]) > 0 else "before" for f in folds]
            r["folds_before"] = sum(s == "after" for s in r["side"])


def _growth(scene: Scene, modes, eta_max, stretch_max, method, progress) -> LoadPath:
    """The growth path as a load path: the critical growth of every mode from the growth search
    (`critical_ratios`, the same numbers), the folds and the end from the trace along growth to
    the search's end; the load is eta, and each mode also states its ratio eta/gamma."""
    from ._api import critical_ratios
    from ._search import GrowthSearch

    search = GrowthSearch() if eta_max is None else GrowthSearch(eta_max=float(eta_max))
    eta_end = float(search.eta_end(scene))
    sol = critical_ratios(scene, modes, method=method, search=search, progress=progress)
    c = sol.critical
    results = []
    for j, m in enumerate(modes):
        code = int(c.result[0, j])
        ok = code == CODES.ok
        num = [float(x[0, j]) if ok else None for x in (c.eta, c.lam_i, c.lam_o, c.ratio, c.gamma)]
        row = _row(int(m), STATUS_NAMES[code], *num[:3])
        row.update(ratio=num[3], gamma=num[4], method="default" if method is None else _method_name(method))
        results.append(row)
    br = branch(scene, "growth", mu_max=eta_end, stretch_max=stretch_max, progress=progress)
    folds, end = _trace_record(br)
    _mark_sides(results, folds, "load", 1.0)  # along growth the load, eta, grows along the path
    stats = dict(sol.stats, methods=["default" if method is None else _method_name(method)])
    out = _finish_path("growth", None, None, modes, results, folds, end, stats, key="load")
    n = int(br["n"])
    out.branch = dict(lam_i=[float(x) for x in br["lam_i"][:n]], load=[float(x) for x in br["mu"][:n]])
    return out


def _start_stability(scene: Scene, along: str, gamma: float, eta: float, modes, method, progress) -> dict:
    """Whether the shell is stable at the start of the path (the load 0 at this growth), per mode.

    The roots along a load path are its critical loads only where the path starts stable: a grown
    shell whose growth went past a mode's critical growth at the start loads is wrinkled before
    any load. The ungrown shell (gamma = eta = 1) starts unloaded, stable. A growth on the scene's
    growth path is checked by the growth search at the start loads up to eta (`past`: the modes
    whose critical growth comes before eta); any other growth is not checked (`past` None)."""
    from ._api import critical_ratios
    from ._kinematics import path_gamma
    from ._search import GrowthSearch

    if gamma == 1.0 and eta == 1.0:
        return dict(checked=True, past=[], how="the ungrown, unloaded shell")
    if not (eta > 1.0 and abs(gamma - float(path_gamma(scene, eta))) <= 1e-9 * abs(gamma)):
        return dict(checked=False, past=None, how="the growth is not on the scene's growth path (Gv): not checked")
    start = with_load(scene, along, jnp.zeros(()))
    sol = critical_ratios(start, modes, search=GrowthSearch(eta_max=eta), progress=progress,
                          method=method if not isinstance(method, InnerRiccati) else None)
    c = sol.critical
    past = [int(m) for j, m in enumerate(modes) if int(c.result[0, j]) == CODES.ok and float(c.eta[0, j]) < eta]
    return dict(checked=True, past=past, how=f"the growth search at {along} = 0 up to eta = {eta:g}")


def _at_load(lanes: _Lanes, a, b, fa_mu, fb_mu, target, steps: int = 40):
    """(lambda_i, load) where the load reaches `target` between trace points a, b (the Illinois
    variant of regula falsi on the load, which the trace passed between them)."""
    fa, fb = fa_mu - target, fb_mu - target
    x, fx = b, fb
    for _ in range(steps):
        if fb == fa:
            break
        x = b - fb * (b - a) / (fb - fa)
        mu, _ = lanes.states(np.array([x]))
        fx = float(mu[0]) - target
        if not np.isfinite(fx) or abs(fx) <= 1e-15 * (1.0 + abs(target)):
            break
        if fx * fb < 0:
            a, fa = b, fb
        else:
            fa *= 0.5
        b, fb = x, fx
    return x, (target + fx if np.isfinite(fx) else fb_mu)


def _method_name(meth) -> str:
    name = type(meth).__name__
    return f"{name} ({meth.nodes} nodes)" if isinstance(meth, TabulatedRiccati) else name


def _row(m: int, status: str, load=None, lam_i=None, lam_o=None) -> dict:
    return dict(m=m, status=status, load=load, lam_i=lam_i, lam_o=lam_o, folds_before=None, side=[], method=None,
                past_at_start=None)


def _search_modes(lanes: _Lanes, modes: np.ndarray, lam: np.ndarray, reason: str, search: LoadSearch) -> list:
    """Scan, root pairs and refinement of `modes` on the scan points `lam` (module docstring)."""
    n, M = len(lam), len(modes)
    mu, st = lanes.states(lam)
    # a state next to Gent locking is the end of the branch (`LOCKED`), not evaluated
    base_ok = (st.result == 0) & ~(st.locking > LOCKED)
    st = st._replace(result=np.where((st.result == 0) & ~base_ok, CODES.gent_locking, st.result))
    res = lanes.residual(mu, st, np.broadcast_to(modes[None, :], (n, M)), np.ones((n, M), bool), scan=True)
    with np.errstate(invalid="ignore"):
        valid = res.ok & base_ok[:, None] & np.isfinite(res.value)
    value = np.where(valid, res.value, np.nan)
    # every sign change of each mode, in order, and where each mode's first invalid point is
    brackets: list[list[tuple]] = [[] for _ in range(M)]
    bad = np.full(M, n)
    for j in range(M):
        inv = np.flatnonzero(~valid[:, j])
        bad[j] = inv[0] if inv.size else n
        for k in range(1, bad[j]):
            if value[k - 1, j] * value[k, j] <= 0.0:
                brackets[j].append((lam[k - 1], lam[k], value[k - 1, j], value[k, j]))
    # root pairs: dips before the first sign change
    if search.pair_factor > 0:
        _pairs(lanes, modes, lam, value, valid, bad, brackets, search)
    # refine the first sign change of every mode; a pole moves on to the next
    rows: list = [None] * M
    nxt = [0] * M
    while True:
        tasks = [j for j in range(M) if rows[j] is None and nxt[j] < len(brackets[j])]
        if not tasks:
            break
        found = _refine(lanes, modes[tasks], [brackets[j][nxt[j]] for j in tasks], search)
        for j, f in zip(tasks, found, strict=True):
            if f is not None:
                rows[j] = _row(int(modes[j]), f[0], *f[1:])
            else:
                nxt[j] += 1
    for j in range(M):
        if rows[j] is not None:
            continue
        if bad[j] < n and base_ok[bad[j]]:  # the method could not look there
            rows[j] = _row(int(modes[j]), STATUS_NAMES[int(res.result[bad[j], j])] if res.result[bad[j], j] else
                           STATUS.riccati_blowup)
        elif reason == "gent_locking" or (bad[j] < n and st.result[bad[j]] == CODES.gent_locking):
            rows[j] = _row(int(modes[j]), STATUS.gent_locking)
        elif bad[j] < n:
            rows[j] = _row(int(modes[j]), STATUS.no_equilibrium)
        else:
            rows[j] = _row(int(modes[j]), STATUS.gent_locking if reason == "gent_locking" else STATUS.no_bifurcation)
    return rows


def _pairs(lanes, modes, lam, value, valid, bad, brackets, search: LoadSearch) -> None:
    """The root-pair safeguard (module docstring): adds the first bracket of a pair found in a dip
    before a mode's first sign change (in place)."""
    n, M = value.shape
    dips = []  # (mode j, lower, upper)
    with np.errstate(invalid="ignore"):
        for j in range(M):
            stop = min(bad[j], n)
            first = next((k for k in range(1, stop) if value[k - 1, j] * value[k, j] <= 0.0), stop)
            for k in range(1, min(first, n - 1)):
                v2, v1, v0 = value[k - 1, j], value[k, j], value[k + 1, j]
                if dip_rule(v2, True, v1, True, v0, bool(valid[k + 1, j]), True, search.pair_factor):
                    dips.append([j, lam[k - 1], lam[k + 1], abs(v1)])
    q = search.pair_points
    for _ in range(search.pair_rounds):
        if not dips:
            return
        x = np.concatenate([np.linspace(a, b, q + 2)[1:-1] for _, a, b, _ in dips])
        mu, st = lanes.states(x)
        m = np.repeat([modes[d[0]] for d in dips], q)[:, None].astype(float)
        res = lanes.residual(mu, st, m, np.ones_like(m, bool), scan=True)
        f = np.where(res.ok[:, 0] & (st.result == 0), res.value[:, 0], np.nan).reshape(len(dips), q)
        keep = []
        for i, (j, a, b, fmin) in enumerate(dips):
            xs = np.linspace(a, b, q + 2)[1:-1]
            fs = f[i]
            if not np.all(np.isfinite(fs)):
                continue
            ch = np.flatnonzero(fs[:-1] * fs[1:] <= 0.0)
            if ch.size:  # a pair: its first root goes before the mode's other brackets
                c = ch[0]
                brackets[j].insert(0, (xs[c], xs[c + 1], fs[c], fs[c + 1]))
                continue
            c = int(np.argmin(np.abs(fs)))
            if abs(fs[c]) >= fmin or c in (0, q - 1):  # the dip does not deepen inside: no pair here
                continue
            keep.append([j, xs[c - 1], xs[c + 1], abs(fs[c])])
        dips = keep


def _refine(lanes: _Lanes, modes, brackets, search: LoadSearch) -> list:
    """Chandrupatla in lambda_i on every bracket at once: per bracket (status, load, lam_i, lam_o)
    of the root, or None where the bracket holds a pole."""
    T = len(brackets)
    lo = np.array([b[0] for b in brackets])
    hi = np.array([b[1] for b in brackets])
    m = np.asarray(modes, float)[:, None]
    # the ends at the refinement tolerance
    mu, st = lanes.states(np.concatenate([lo, hi]))
    res = lanes.residual(mu, st, np.concatenate([m, m]), np.ones((2 * T, 1), bool), scan=False)
    f = np.where(res.ok[:, 0] & (st.result == 0), res.value[:, 0], np.nan)
    f_lo, f_hi = f[:T], f[T:]
    scan_lo, scan_hi = np.array([b[2] for b in brackets]), np.array([b[3] for b in brackets])
    keep = np.isfinite(f_lo) & np.isfinite(f_hi) & (f_lo * f_hi <= 0.0)
    f_lo, f_hi = np.where(keep, f_lo, scan_lo), np.where(keep, f_hi, scan_hi)
    rule = ChandrupatlaRule(search.rtol, 0.0)
    one = np.ones(T)
    state = rule.start(secant(lo, hi, f_lo, f_hi, xp=np), lo, hi, f_lo, f_hi, (np.nan * one, np.nan * one), xp=np)
    for _ in range(search.max_refine):
        if np.all(state.done):
            break
        xt = rule.next_point(state)
        mu, st = lanes.states(xt)
        res = lanes.residual(mu, st, m, ~state.done[:, None], scan=False)
        ft = np.where(res.ok[:, 0] & (st.result == 0), res.value[:, 0], np.nan)
        new = rule.update(state, xt, ft, (mu, st.lam_o), xp=np)
        state = ChandrupatlaState(*(np.where(state.done, o, nw) if not isinstance(o, tuple) else
                                    tuple(np.where(state.done, a, b) for a, b in zip(o, nw, strict=True))
                                    for o, nw in zip(state, new, strict=True)))
    scale = np.minimum(np.abs(f_lo), np.abs(f_hi))
    ok = accept_root(state.f_best, scale, search.pole_factor)
    out = []
    for i in range(T):
        if not state.done[i]:
            out.append((STATUS.root_failed, None, None, None))
        elif ok[i]:
            out.append((STATUS.ok, float(state.aux_best[0][i]), float(state.x_best[i]), float(state.aux_best[1][i])))
        else:
            out.append(None)
    return out


def _finish_path(along, gamma, eta, modes, results, folds, end, stats, d=1.0, key="lam_i") -> LoadPath:
    """The events along the path in order (by lambda_i in the direction of the trace; by eta
    along the growth path)."""
    events = [dict(kind="wrinkling", m=r["m"], load=r["load"], lam_i=r["lam_i"]) for r in results
              if r["status"] == STATUS.ok]
    events += [dict(kind="fold", load=f["load"], lam_i=f["lam_i"], status=f["status"]) for f in folds]
    events.sort(key=lambda e: (d * e[key], e.get("m", 0)))
    kind = "gent_locking" if end["reason"] == "gent_locking" else "end"
    if end["reason"] != "no_start":
        events.append(dict(kind=kind, load=end["load"], lam_i=end["lam_i"], reason=end["reason"]))
    first = events[0] if events else dict(kind=STATUS.no_equilibrium)  # no equilibrium to start from
    return LoadPath(along=along, gamma=gamma, eta=eta, modes=[int(m) for m in modes], results=results, folds=folds,
                    end=end, events=events, first=first, stats=stats)


# ------------------------------------------------------------------------------------ gradients
@eqx.filter_jit
def _load_jacobian(scene: Scene, along: str, m, lam, gamma, eta, method):
    """The Jacobian of (residual, load) on the path with respect to (lambda_i, scene, gamma, eta)
    at the critical state (forward mode, a primal computation: no solver iteration is
    differentiated; `load_at` has no loop for an energy quadratic in D_g)."""

    def h(lam_i, sc, g, e):
        mu, st = load_at(sc, along, lam_i, g, e)
        r = method.residual(with_load(sc, along, mu), st, jnp.asarray(m, jnp.float64)[None]).value[0]
        return jnp.stack([r, mu])

    sg = jax.lax.stop_gradient
    return jax.jacfwd(h, argnums=(0, 1, 2, 3))(sg(lam), sg(scene), sg(gamma), sg(eta))


def critical_load(scene: Scene, m: int, along: str, *, gamma=1.0, eta=1.0, method=None, **kw):
    """(load, lambda_i, status) of mode m's first critical load along V or P (`critical_loads`);
    the load is differentiable in the scene's array leaves and in (gamma, eta), forward and
    reverse mode, by the implicit function theorem at the root: with r(lambda_i, theta) = 0 the
    residual on the path and mu(lambda_i, theta) the load that holds lambda_i (`load_at`),

        d lambda_i / d theta = -r_theta / r_lambda,   d mu_cr / d theta = mu_lambda d lambda_i / d theta + mu_theta.

    The Jacobian is taken with `OuterRiccati` (or `method`); the derivative is NaN where the
    status is not ok. Call it outside `jax.jit` (the search runs on the host). The start's
    stability (`critical_loads`' `check_start`) is not checked unless asked for: it does not enter
    the load or its derivative."""
    from ._methods import OuterRiccati

    if along not in LOADS:
        raise ValueError(f"along must be one of {LOADS} for critical_load (the growth path: egjax.critical_eta); "
                         f"got {along!r}")
    jac_method = OuterRiccati() if method is None else method

    def host(sc, g, e):
        r = critical_loads(sc, along, [int(m)], gamma=float(g), eta=float(e), method=method,
                           **{"check_start": False, **kw}).results[0]
        val = lambda x: np.asarray(np.nan if x is None else x, np.float64)
        return val(r["load"]), val(r["lam_i"]), np.asarray(STATUS_NAMES.index(r["status"]), np.int32)

    def forward(sc, g, e, *, callback: bool):
        """The host search; from inside a transformation's rule (where every new array is staged
        into its trace) as a `jax.pure_callback`, which runs it on concrete values."""
        if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves((sc, g, e))) and not callback:
            raise TypeError("critical_load runs its search on the host: call it (or jax.grad / jax.jacfwd of it) "
                            "outside jax.jit")
        if not callback:
            return tuple(jnp.asarray(x) for x in host(sc, g, e))
        arrays, rest = eqx.partition(sc, eqx.is_array)
        shapes = (jax.ShapeDtypeStruct((), jnp.float64), jax.ShapeDtypeStruct((), jnp.float64),
                  jax.ShapeDtypeStruct((), jnp.int32))
        return jax.pure_callback(lambda a, gg, ee: host(eqx.combine(a, rest), gg, ee), shapes, arrays, g, e,
                                 vmap_method="sequential")

    @jax.custom_jvp
    def f(sc, g, e):
        return forward(sc, g, e, callback=False)

    @f.defjvp
    def _jvp(primals, tangents):
        sc, g, e = primals
        dsc, dg, de = tangents
        mu, lam, code = forward(sc, g, e, callback=True)
        J_l, J_sc, J_g, J_e = _load_jacobian(sc, along, jnp.asarray(float(m)), jnp.where(jnp.isfinite(lam), lam, 1.0),
                                             g, e, jac_method)
        leaves_j = jax.tree.leaves(eqx.filter(J_sc, eqx.is_inexact_array))
        leaves_t = jax.tree.leaves(eqx.filter(dsc, eqx.is_inexact_array))
        d_theta = sum(a * jnp.sum(b) for a, b in zip(leaves_j, leaves_t, strict=True)) + J_g * dg + J_e * de
        dlam = -d_theta[0] / J_l[0]
        dmu = J_l[1] * dlam + d_theta[1]
        # NaN where the status is not ok, in forward and reverse mode (a factor, linear in the tangent:
        # where(ok, d, nan) would transpose to 0)
        mask = jnp.where(code == CODES.ok, 1.0, jnp.nan)
        return (mu, lam, code), (dmu * mask, dlam * mask,
                                 jax.custom_derivatives.zero_from_primal(code))

    return f(scene, jnp.asarray(gamma, jnp.float64), jnp.asarray(eta, jnp.float64))
