"""The compiled kernels of the host-driven searches: three small programs, each traced once per
scene structure and method and shared by every lane count and mode bucket.

A search (`_search.py`) keeps its state on the host (NumPy) and calls the kernels on *lanes*,
each lane one task:

- `base_step`: one continuation step of every lane's base state (`_continuation.advance`,
  vmapped): towards a point's next grid point along the growth path, or to the trial point of a
  bracket's root finder from the left end of its bracket;
- `stroh_tables`: what the method needs of those states besides the states (`prepare_batch`: the
  Stroh tables of `TabulatedRiccati`; nothing for the other methods, which have no such kernel);
- `residual`: the bifurcation residual of T states for modes (T, M), at the scan tolerance or
  the refinement tolerance (an argument), and the root finder's step (`_bracket.ChandrupatlaRule`)
  for lanes that refine a bracket (M = 1: one bracket per lane).

**Shapes.** Every array argument's leading axis is symbolic in the exported program (`_programs`,
`poly`): the lane count L of `base_step` and `stroh_tables`, the state count T and the mode count
M of `residual`. One trace serves every batch size and mode bucket; each concrete shape is one XLA
compilation (cached on disk by XLA). A batch of P points uses two lane sets (`Lanes`): the *point
lanes* (P: the path steps, the tables of the points on a grid point, the scan's residual (P, M))
and the *bracket lanes* (B = P M: every bracket refined at once, one per lane, and the root-pair
searches); a single point uses the bracket lanes for everything (its path in lane 0, its scan as
one mode per lane), so that it compiles three executables, not six.

None of the kernels holds a loop over the search's iterations, a second copy of another, or a
vmapped loop inside a loop (the corrector's Newton iteration is the only loop under vmap, at the
top level of its kernel): a single fused search program that held all of it took 12-15 s to trace
and compile. Outputs are plain dicts of arrays (exported programs carry no custom pytree nodes).
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._base_state import BaseState
from ._bracket import ChandrupatlaRule, ChandrupatlaState
from ._continuation import Path, Tracker, advance
from ._methods import AbstractImpedanceMethod
from ._programs import Bound
from ._scene import Scene

__all__ = ["HostResidual", "HostState", "HostTracker", "Kernels", "fields"]


def fields(module) -> dict:
    """The fields of a module (a `Tracker`, `BaseState`, `Residual`) as a dict."""
    return {f.name: getattr(module, f.name) for f in dataclasses.fields(module)}


def _host(d: dict) -> dict:
    return {k: np.asarray(v) for k, v in d.items()}


# The host's records of the kernels' modules: NamedTuples with the same fields (pytrees that cost
# nothing to build; an `eqx.Module` costs ~0.1 ms per construction, several per iteration).
HostTracker = NamedTuple("HostTracker", [(f.name, Any) for f in dataclasses.fields(Tracker)])
HostState = NamedTuple("HostState", [(f.name, Any) for f in dataclasses.fields(BaseState)])


class HostResidual(NamedTuple):
    """A `Residual` on the host: the same fields as NumPy arrays (`Residual` converts to JAX arrays,
    and every later operation on those would be a dispatched JAX operation)."""

    value: Any
    ok: Any
    num_steps: Any
    result: Any


def _step_job(scenes: Scene, path: Path, trackers: HostTracker, goals, active):
    tr, st, reached = jax.vmap(lambda q, t, g, a: advance(q, path, Tracker(**t._asdict()), g, ds_max=jnp.inf,
                                                          active=a))(scenes, trackers, goals, active)
    return dict(tracker=fields(tr), state=fields(st), reached=reached)


def _tables_job(method: AbstractImpedanceMethod, scenes: Scene, states: HostState, used):
    return method.prepare_batch(scenes, BaseState(**states._asdict()), used)


def _residual_job(method, root_rtol, scenes, states, prepared, m, active, scan, root, xt, base_ok):
    """The residuals of T states for modes (T, M) (`scan`: a boolean array, the scan's tolerance or
    the refinement's) and, for a refinement (M = 1), the root finder's step on each lane's residual
    (inside the program: a few dozen operations on (T,) arrays, which on the host would be as many
    dispatched NumPy calls; a scan ignores it)."""
    st = BaseState(**states._asdict())
    res = method.residual_prepared(scenes, st, prepared, m, active, scan=scan)
    value = res.value[:, 0]
    f = jnp.where(base_ok & res.ok[:, 0] & jnp.isfinite(value), value, jnp.nan)
    stepped = ChandrupatlaRule(root_rtol, 0.0).update(ChandrupatlaState(*root), xt, f, (st.lam_i, st.lam_o))
    return dict(residual=fields(res), root=tuple(stepped))


_L, _LM = ("L",), ("L", "M")
_STEP_POLY = (_L, (), _L, _L, _L)  # scenes, path, trackers, goals, active
_TABLES_POLY = ((), _L, _L, _L)  # method, scenes, states, used
_RESIDUAL_POLY = ((), (), _L, _L, _L, _LM, _LM, (), _L, _L, _L)  # method, root_rtol, scenes, ..., base_ok


def _root_record(root) -> ChandrupatlaState:
    return ChandrupatlaState(*(np.asarray(v) for v in root[:-1]), tuple(np.asarray(v) for v in root[-1]))


def blank_root(n: int) -> ChandrupatlaState:
    one = np.ones(n)
    return ChandrupatlaRule(1e-11, 0.0).start(1.5 * one, one, 2.0 * one, -one, one, (one, one), xp=np)


class Kernels:
    """The kernels of one batch's search on its lanes (module docstring): the batch's scenes, path
    and method bound once (`_programs.Bound`), so that a call flattens only what changes.

    **Arguments:** `method`; `scenes` (P points, device arrays) and `host` (the same as NumPy
    arrays, gathered per bracket lane); `path`; `root_rtol` (the root finder's); `M` (the modes of
    the point lanes, padded); `brackets` (the most brackets at once: the real points times their
    real modes); `in_memory` (points sharded over devices: plain `jax.jit`, no export)."""

    def __init__(self, method: AbstractImpedanceMethod, scenes: Scene, host: Scene, path: Path, root_rtol, M: int,
                 brackets: int | None = None, *, in_memory: bool = False, progress=None):
        self.method, self.host, self.path, self.progress = method, host, path, progress
        self.P, self.M = int(np.shape(host.Gv)[0]), M
        # bracket lanes: every bracket of the batch at once (a few sizes: each is an XLA compilation)
        self.B = lane_bucket(self.P * M if brackets is None else brackets)
        self.single = self.P == 1  # one point: the bracket lanes serve its path and scan too
        self.tabulated = type(method).prepare_batch is not AbstractImpedanceMethod.prepare_batch
        kw = dict(in_memory=in_memory)
        rtol = np.asarray(root_rtol, np.float64)
        self._step_p = Bound("base_step", _step_job, scenes, path, poly=_STEP_POLY, **kw)
        self._tables_p = Bound("stroh_tables", _tables_job, method, scenes, poly=_TABLES_POLY, **kw)
        self._residual_p = Bound("residual", _residual_job, method, rtol, scenes, poly=_RESIDUAL_POLY, **kw)
        self._step_b = Bound("base_step", _step_job, poly=_STEP_POLY, **kw)
        self._tables_b = Bound("stroh_tables", _tables_job, method, poly=_TABLES_POLY, **kw)
        self._residual_b = Bound("residual", _residual_job, method, rtol, poly=_RESIDUAL_POLY, **kw)
        self.calls = 0
        self.diffrax_steps = 0

    # ------------------------------------------------------------------------------ bracket lanes
    def _lanes(self, p):
        """The scenes of bracket lanes serving points `p` (padded to B lanes with point 0)."""
        idx = np.zeros(self.B, np.int64)
        idx[: len(p)] = p
        return jax.tree.map(lambda x: x[idx], self.host)

    def _pad(self, x, fill):
        x = np.asarray(x)
        out = np.full((self.B,) + x.shape[1:], fill, x.dtype)
        out[: len(x)] = x
        return out

    def probe(self, p, trackers: HostTracker, goals, m, roots: ChandrupatlaState, *, scan: bool = False):
        """One trial of every task on the bracket lanes: task i serves point p[i] with the tracker
        `trackers[i]` towards `goals[i]`, and evaluates mode m[i] (at the scan's tolerance if
        `scan`); `roots[i]` its root finder (any state for a task that refines nothing). Returns
        (states, residual (n, 1), roots after the step), NumPy (n,) arrays."""
        n = len(p)
        scenes = self._lanes(p)
        act = self._pad(np.ones(n, bool), False)
        tr = HostTracker(*(self._pad(v, v[0] if len(v) else 0) for v in trackers))
        out = self._step_b(scenes, self.path, tr, self._pad(goals, 1.0), act, progress=self.progress)
        st = HostState(**_host(out["state"]))
        base_ok = act & (st.result == 0)
        res, stepped = self._residual_lanes(scenes, st, base_ok, self._pad(m, 2.0)[:, None], base_ok[:, None],
                                            roots, self._pad(goals, 1.0), scan)
        cut = lambda v: v[:n]
        return (HostState(*(cut(v) for v in st)), HostResidual(cut(res.value), cut(res.ok), res.num_steps,
                                                               cut(res.result)),
                ChandrupatlaState(*(cut(v) for v in stepped[:-1]), tuple(cut(v) for v in stepped[-1])))

    def _residual_lanes(self, scenes, st: HostState, used, m, active, roots, xt, scan):
        self.calls += 2
        st_used = _where_state(used, st)
        prep = self._tables_b(scenes, st_used, used, progress=self.progress) if self.tabulated else {}
        if roots is None:
            roots = blank_root(self.B)
        else:
            roots = ChandrupatlaState(*(self._pad(v, 1.0) for v in roots[:-1]),
                                      tuple(self._pad(v, 1.0) for v in roots[-1]))
        out = self._residual_b(scenes, st_used, prep, m, active, np.asarray(scan), tuple(roots), xt, used,
                               progress=self.progress)
        res = HostResidual(**_host(out["residual"]))
        self.diffrax_steps += int(res.num_steps)
        return res, _root_record(out["root"])

    # -------------------------------------------------------------------------------- point lanes
    def path_step(self, trackers: HostTracker, goals, active):
        """One continuation step of every point on its path: (trackers, states, reached), (P,)."""
        self.calls += 1
        if self.single:  # the path of the one point in bracket lane 0
            out = self._step_b(self._lanes(np.zeros(1, np.int64)), self.path,
                               HostTracker(*(self._pad(v, v[0]) for v in trackers)), self._pad(goals, 1.0),
                               self._pad(active, False), progress=self.progress)
            cut = lambda d: {k: np.asarray(v)[:1] for k, v in d.items()}
            return HostTracker(**cut(out["tracker"])), HostState(**cut(out["state"])), np.asarray(out["reached"])[:1]
        out = self._step_p(trackers, goals, active, progress=self.progress)
        return HostTracker(**_host(out["tracker"])), HostState(**_host(out["state"])), np.asarray(out["reached"])

    def scan(self, st: HostState, mask, m_all) -> HostResidual:
        """The scan's residuals (P, M) of the points' states for the open modes `mask`."""
        if self.single:  # one open mode per bracket lane, every lane the point's state
            j = np.flatnonzero(mask[0])
            n = len(j)
            lanes = HostState(*(self._pad(np.repeat(v, n), v[0]) for v in st))
            on = self._pad(np.ones(n, bool), False)
            res, _ = self._residual_lanes(self._lanes(np.zeros(n, np.int64)), lanes, on,
                                          self._pad(m_all[0][j], 2.0)[:, None], on[:, None], None, np.ones(self.B),
                                          True)
            M = mask.shape[1]
            value, ok, result = np.zeros((1, M)), np.zeros((1, M), bool), np.zeros((1, M), np.int32)
            value[0, j], ok[0, j], result[0, j] = res.value[:n, 0], res.ok[:n, 0], res.result[:n, 0]
            return HostResidual(value, ok, res.num_steps, result)
        self.calls += 2
        used = np.any(mask, axis=1)
        st_used = _where_state(used, st)
        prep = self._tables_p(st_used, used, progress=self.progress) if self.tabulated else {}
        P = self.P
        out = self._residual_p(st_used, prep, m_all, mask, np.asarray(True), tuple(blank_root(P)), np.ones(P),
                               used, progress=self.progress)
        res = HostResidual(**_host(out["residual"]))
        self.diffrax_steps += int(res.num_steps)
        return res

    # ------------------------------------------------------------------------------------ builds
    def build(self) -> None:
        """Compile (or load) every executable of the search before it needs them, side by side
        (the tracing is Python, one at a time; the XLA compilations run on another thread while
        the next kernel is traced)."""
        jobs = []
        B, P, M = self.B, self.P, self.M
        st_b, tr_b = blank_lanes(B)
        scenes_b = self._lanes(np.zeros(B, np.int64))
        ones_b = np.ones(B, bool)
        prep_b = self.method.prepared_like(scenes_b, B) if self.tabulated else {}
        scan = np.asarray(True)
        jobs.append((self._step_b, (scenes_b, self.path, tr_b, np.ones(B), ones_b)))
        if self.tabulated:
            jobs.append((self._tables_b, (scenes_b, st_b, ones_b)))
        jobs.append((self._residual_b, (scenes_b, st_b, prep_b, np.ones((B, 1)), ones_b[:, None], scan,
                                        tuple(blank_root(B)), np.ones(B), ones_b)))
        if not self.single:
            st_p, tr_p = blank_lanes(P)
            ones_p = np.ones(P, bool)
            prep_p = self.method.prepared_like(self.host, P) if self.tabulated else {}
            jobs.append((self._step_p, (tr_p, np.ones(P), ones_p)))
            if self.tabulated:
                jobs.append((self._tables_p, (st_p, ones_p)))
            jobs.append((self._residual_p, (st_p, prep_p, np.ones((P, M)), np.ones((P, M), bool), scan,
                                            tuple(blank_root(P)), np.ones(P), ones_p)))
        # Tracing is Python (the GIL: two at once are slower than one after the other), XLA's
        # compilation is not: trace one kernel after another here while the ones traced compile on
        # two other threads.
        with ThreadPoolExecutor(2) as pool:
            futures = []
            for bound, args in jobs:
                prog, shapes = bound.program(*args)
                prog.ensure_exported(shapes, self.progress)
                futures.append(pool.submit(prog.executable, shapes, self.progress))
            for f in futures:
                f.result()


LANES = (4, 8, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024)


def lane_bucket(n: int) -> int:
    """The bracket lanes for n brackets at once (a few sizes; powers of two and 1.5 times them)."""
    for b in LANES:
        if n <= b:
            return b
    return int(2 ** np.ceil(np.log2(n)))


def blank_lanes(n: int):
    one, zero, zi = np.ones(n), np.zeros(n), np.zeros(n, np.int32)
    st = HostState(lam_i=one, lam_o=one, gamma=one, eta=one, c=zero, locking=zero, result=zi)
    tr = HostTracker(s=zero, lam=one, dlam=zero, sign=zero, ds=np.full(n, 0.125), locking=zero, result=zi, steps=zi)
    return st, tr


_BLANK = (1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0)  # lam_i, lam_o, gamma, eta, c, locking, result: the unloaded shell


def _where_state(used, st: HostState) -> HostState:
    """The states of the used lanes, the unloaded shell elsewhere (a valid state: no NaN enters the
    shared step-size control of a batched solve)."""
    return HostState(*(np.where(used, v, b) for v, b in zip(st, _BLANK, strict=True)))
