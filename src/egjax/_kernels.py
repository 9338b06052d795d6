"""The compiled kernels of the host-driven searches: small programs of fixed shape, compiled once per
scene structure, method and lane count, and shared by every job that needs them.

A search (`_search.py`) keeps its state on the host (NumPy) and calls three kernels per iteration,
each on a batch of L lanes (one lane per point of the batch):

- `step`: one continuation step of every lane's base state (`_continuation.advance`, vmapped):
  towards the lane's next grid point along the growth path, or a trial point of a root finder
  from the left end of its bracket;
- `prepare`: what the method needs of those states besides the states (`prepare_batch`: the Stroh
  tables of `TabulatedRiccati`);
- `residual`: the bifurcation residual of the lanes' states for modes (L, M) at the scan tolerance,
  or for one mode per lane (L, 1) at the refinement tolerance (`residual_prepared`).

Each kernel is a `_programs` program: keyed by its name, the tree structure of its arguments (the
scene's structure, the method's static fields) and the shapes of its array leaves, so every number
(loads, material parameters, tolerances, the trial points) is an argument and never recompiles,
exported to disk and loaded from XLA's cache by a later process. None of them holds a loop over
the search's iterations, a second copy of another, or a vmapped loop inside a loop (the corrector's
Newton iteration is the only loop under vmap, at the top level of its kernel): that is what kept
a single fused search program at ~15 000 primitives and 12-15 s of tracing and compilation.

Outputs are plain dicts of arrays (the exported programs carry no custom pytree nodes); the
host rebuilds its objects from them.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ._base_state import BaseState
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


def _prepare_job(method: AbstractImpedanceMethod, scenes: Scene, states: HostState, used):
    return method.prepare_batch(scenes, BaseState(**states._asdict()), used)


def _residual_scan_job(method, scenes, states, prepared, m, active):
    st = BaseState(**states._asdict())
    return fields(method.residual_prepared(scenes, st, prepared, m, active, scan=True))


def _residual_refine_job(method, scenes, states, prepared, m, active):
    st = BaseState(**states._asdict())
    return fields(method.residual_prepared(scenes, st, prepared, m, active, scan=False))


class Kernels:
    """The kernels of one search: a batch's scenes, its path and the method bound once
    (`_programs.Bound`), so that each call flattens only what changes per iteration. `build`
    compiles (or loads) all of them before the search starts, side by side (`build`)."""

    def __init__(self, method: AbstractImpedanceMethod, scenes: Scene, path: Path, *, in_memory: bool = False,
                 progress=None):
        self.method, self.progress = method, progress
        self._step = Bound("base_step", _step_job, scenes, path, in_memory=in_memory)
        self.tabulated = type(method).prepare_batch is not AbstractImpedanceMethod.prepare_batch
        self._prepare = Bound("stroh_tables", _prepare_job, method, scenes, in_memory=in_memory)
        self._scan = Bound("residual_scan", _residual_scan_job, method, scenes, in_memory=in_memory)
        self._refine = Bound("residual_refine", _residual_refine_job, method, scenes, in_memory=in_memory)

    def step(self, trackers: HostTracker, goals, active):
        """One continuation step of every lane: (trackers, states, reached), NumPy on the host."""
        out = self._step(trackers, goals, active, progress=self.progress)
        return HostTracker(**_host(out["tracker"])), HostState(**_host(out["state"])), np.asarray(out["reached"])

    def prepare(self, states: HostState, used) -> dict:
        """`method.prepare_batch` of the lanes' states (device arrays: they go straight to `residual`)."""
        return self._prepare(states, used, progress=self.progress) if self.tabulated else {}

    def residual(self, states: HostState, prepared: dict, m, active, *, scan: bool) -> HostResidual:
        """The residuals of the lanes' states for modes `m` and `active` (L, M), NumPy on the host."""
        out = (self._scan if scan else self._refine)(states, prepared, m, active, progress=self.progress)
        return HostResidual(**_host(out))

    def build(self, trackers: HostTracker, states: HostState, M: int) -> None:
        """Compile (or load) the four kernels for lanes like `trackers` and M modes before the
        search needs them: the tracing is Python (one at a time), the XLA compilations run on other
        threads while the next kernel is traced (a cold start waits for about the tracing plus the
        longest compilation, not the sum)."""
        L = np.shape(trackers.s)[0]
        goals, used = np.ones(L), np.ones(L, bool)
        prepared = self.method.prepared_like(self._prepare.fixed[1], L) if self.tabulated else {}
        builds = [(self._step, (trackers, goals, used))]
        if self.tabulated:
            builds.append((self._prepare, (states, used)))
        builds += [(self._scan, (states, prepared, np.ones((L, M)), np.ones((L, M), bool))),
                   (self._refine, (states, prepared, np.ones((L, 1)), np.ones((L, 1), bool)))]
        with ThreadPoolExecutor(2) as pool:
            for f in [pool.submit(self._build, bound, *args) for bound, args in builds]:
                f.result()

    def _build(self, bound: Bound, *args) -> None:
        from ._programs import _program

        _program(bound.name, bound.fn, bound.fixed + args, bound.in_memory, self.progress)
