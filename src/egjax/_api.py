"""The batched public entry point: critical ratios over voltages (or any points) x modes.

`critical_ratios(scene, modes, voltages)` and `solve_points(scenes, modes)` solve every
(point, mode) pair with one compiled program per scene structure and batch size
(`_programs.py`): many points are one batch of the growth-path search (`_search.search_points`:
every kernel works on all points and modes at once); the mode axis is padded to a bucket size and
the point axis to a few batch sizes, so that other mode ranges and point counts reuse the
program, and every parameter is an array leaf, so new values never recompile. On a CPU the points
are split over the cores (`$EGJAX_THREADS`, default all cores), one batch per thread, since a
program runs on one core.

**The default method** (`method=None`) is `TabulatedRiccati` (the Stroh coefficients on a
Chebyshev table, `nodes=17`, or 33 for a shell with R_o/R_i > 1.3), with a fallback decided per
point: a point where the table does not resolve the shell (`coarse_table` in any mode) is
recomputed with a table of twice the resolution (up to 65 nodes), and then with the reference
`OuterRiccati` (the moduli evaluated in every Runge-Kutta stage); `stats["fallback"]` counts
the points each step took. A method given explicitly is used as it is.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from ._critical import Critical, Extreme, extreme
from ._methods import AbstractImpedanceMethod, TabulatedRiccati
from ._methods._choice import Auto
from ._programs import mode_bucket
from ._scene import Scene, as_scene, require_electric
from ._search import GrowthSearch, build_kernels, search_points
from ._settings import replace

__all__ = ["CGRSolution", "check_modes", "critical_modes", "critical_ratios", "prepare_points", "solve_point",
           "solve_points"]


class CGRSolution(eqx.Module):
    """Critical states for voltages x modes and the extreme CGR per voltage (Eq. 63).

    `stats` sums the work over all voltages (Riccati solves, mode evaluations, Diffrax steps,
    refinement steps) and names the compiled program's trace/compile/run seconds."""

    voltages: Float[Array, " V"]
    modes: Int[Array, " M"]
    critical: Critical  # fields shaped (V, M)
    extreme: Extreme  # fields shaped (V,)
    stats: dict = eqx.field(default_factory=dict)


_CRIT = ("eta", "gamma", "ratio", "lam_i", "lam_o", "result", "eta_end")
_EXT = ("ratio", "m", "result", "gap")
_STATS = ("riccati_solves", "mode_solves", "diffrax_steps", "scan_points", "refine_steps", "iterations", "path_steps",
          "pair_searches", "pair_steps", "pairs_found", "kernel_calls")
# point batch sizes of the compiled kernels (a batch is padded up to the next one): few, since each
# lane shape is an XLA compilation of every kernel (one to two seconds), and padding lanes is cheap
POINT_BUCKETS = (1, 4, 8, 12, 16, 32, 64)
# The most points in one batch on a CPU (benchmarks/README.md: larger batches gain little per
# point and leave a core idle). The batches depend on the number of points only, never on the
# number of threads, so that a point's numbers do not depend on the machine: the points of a
# batch share the Riccati solve's step size (`TabulatedRiccati`), and a point computed in
# another batch agrees to the solver's tolerance, not bitwise.
MAX_BATCH = 16


def _batch(scenes: Scene, modes, active, method, search, progress=None, in_memory=False) -> dict:
    """P points (a Scene with a leading point axis), modes (M,), active (P, M): the host-driven
    search (`_search.search_points`) of the batch, its critical ratios and extremes. Per-mode fields
    (P, M), the extreme (P,), batch statistics; NumPy arrays."""
    out = search_points(scenes, np.asarray(modes, np.float64), active, method, search, progress=progress,
                        in_memory=in_memory)
    Gv = np.asarray(scenes.Gv, np.float64)[:, None]
    gamma = (out["eta"] - 1.0) / Gv + 1.0  # the growth path (`path_gamma`)
    crit = dict(eta=out["eta"], gamma=gamma, ratio=out["eta"] / gamma, lam_i=out["lam_i"], lam_o=out["lam_o"],
                result=out["result"], eta_end=out["eta_end"])
    e = extreme(Gv[:, 0], Critical(**crit, stats={}), np.asarray(modes), active=np.asarray(active))
    res = dict(crit)
    res.update({f"extreme_{k}": np.asarray(getattr(e, k)) for k in _EXT})
    res.update({f"stats_{k}": np.asarray(v) for k, v in out["stats"].items()})
    return res


def _workers() -> int:
    """Batches solved at once on a CPU: `$EGJAX_THREADS`, default the number of cores."""
    n = os.environ.get("EGJAX_THREADS", "")
    return max(1, int(n)) if n.strip().isdigit() else (os.cpu_count() or 1)


def check_modes(modes) -> np.ndarray:
    m = np.atleast_1d(np.asarray(modes))
    if m.ndim != 1 or not np.issubdtype(m.dtype, np.integer):
        raise ValueError(f"modes must be a 1-D array of integers >= 2; got {modes!r}")
    if m.size == 0 or int(m.min()) < 2:
        raise ValueError("modes must be integers >= 2 (m = 1 is a rigid translation with det Z identically 0); "
                         f"got {m.tolist()}")
    return m


def _pad_modes(m: np.ndarray):
    b = mode_bucket(m.size)
    padded = np.concatenate([m, np.full(b - m.size, m[-1])]).astype(np.int32)
    return jnp.asarray(padded), jnp.asarray(np.arange(b) < m.size)


def _point_bucket(n: int) -> int:
    for b in POINT_BUCKETS:
        if n <= b:
            return b
    return int(2 ** math.ceil(math.log2(n)))


def canonical_scene(scene: Scene, share: bool = False) -> Scene:
    """The scene as programs take it: leaves as float64 arrays (no weak types, no Python floats).
    `share=True` also puts the convention in its shared form (`AbstractConvention.shared`), so
    that the paper and consistent conventions of one structure share a program (at the price of
    evaluating both field constants: for jobs that run both, like the demo)."""
    if share:
        scene = eqx.tree_at(lambda s: s.convention, scene, scene.convention.shared(scene))
    return jax.tree.map(lambda x: jnp.asarray(x, jnp.float64) if eqx.is_inexact_array_like(x)
                        and not isinstance(x, bool) else x, scene)


def _stack(scenes: list[Scene], b: int, share: bool) -> Scene:
    """The scenes as one Scene with a leading point axis of b lanes (padded with the last scene)."""
    group = [canonical_scene(sc, share) for sc in scenes]
    group += [group[-1]] * (b - len(group))
    return jax.tree.map(lambda *x: jnp.stack(x), *group)


def _run_batch(scenes: list[Scene], m: np.ndarray, method, search, share, progress, devices=None) -> dict:
    """One program call for up to a bucket of points (padded with copies of the last point, all of
    whose modes are inactive)."""
    mp, act = _pad_modes(m)
    n = len(scenes)
    b = _point_bucket(n)
    if devices is not None and len(devices) > 1:  # the point axis is split evenly over the devices
        b = len(devices) * math.ceil(b / len(devices))
    stacked = _stack(scenes, b, share)
    active = jnp.asarray(np.arange(b)[:, None] < n) & act[None, :]
    in_memory = False
    if devices is not None and len(devices) > 1:
        mesh = jax.sharding.Mesh(np.array(devices), ("points",))
        sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("points"))
        arrays, rest = eqx.partition(stacked, eqx.is_array)
        stacked = eqx.combine(jax.device_put(arrays, sharding), rest)
        in_memory = True
    out = _batch(stacked, mp, np.asarray(active), method, search, progress=progress, in_memory=in_memory)
    res = {}
    for k, v in out.items():
        v = np.asarray(v)
        if k.startswith("stats_"):
            res[k] = v
        elif k in _CRIT:
            res[k] = v[:n, : m.size]
        else:
            res[k] = v[:n]
    return res


def _merge(outs: list[dict]) -> dict:
    res = {}
    for k in outs[0]:
        if k.startswith("stats_"):
            res[k] = np.sum([o[k] for o in outs], axis=0)
        else:
            res[k] = np.concatenate([o[k] for o in outs])
    return res


def _batches(n: int, batch: int) -> list[list[int]]:
    """n points in ceil(n / batch) batches of (almost) equal size, in order."""
    k = max(1, math.ceil(n / batch))
    edges = [round(i * n / k) for i in range(k + 1)]
    return [list(range(a, b)) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def _solve(scenes, m, method, search, share, progress, on_point, batch, devices) -> dict:
    """All points with one method: batches of at most `batch` points (`_batches`), the batches
    spread over the cores by a thread pool (XLA releases the GIL; a program runs on one core)."""
    n = len(scenes)
    chunks = _batches(n, batch)
    workers = 1 if devices is not None else min(_workers(), len(chunks))
    # the first batch compiles (or loads) the program; the others reuse it
    first = _run_batch([scenes[i] for i in chunks[0]], m, method, search, share, progress, devices)
    outs = [first]
    if on_point is not None:
        on_point(chunks[0][-1])
    if workers > 1 and len(chunks) > 1:
        with ThreadPoolExecutor(workers) as pool:
            futures = [pool.submit(_run_batch, [scenes[i] for i in c], m, method, search, share, None)
                       for c in chunks[1:]]
            for c, fut in zip(chunks[1:], futures, strict=True):
                outs.append(fut.result())
                if on_point is not None:
                    on_point(c[-1])
    else:
        for c in chunks[1:]:
            outs.append(_run_batch([scenes[i] for i in c], m, method, search, share, None, devices))
            if on_point is not None:
                on_point(c[-1])
    return _merge(outs)


def solve_points(scenes: list[Scene], modes, *, method: AbstractImpedanceMethod | None = None,
                 search: GrowthSearch = GrowthSearch(), batch: int | None = None,
                 progress: Callable[[str], None] | None = None, on_point: Callable[[int], None] | None = None,
                 devices=None, share: bool = False) -> dict:
    """Scenes of one structure, all modes each: a dict of arrays with a leading point axis
    (per-mode fields (points, modes), the extreme's fields (points,), summed statistics).

    `method=None`: the default, `Auto()` (the table size from the shells; a `TabulatedRiccati`,
    chosen or given, falls back to finer tables and the reference method where its table does not
    resolve a point: `Auto.solve`); `batch`: the most points in one program call (default
    `MAX_BATCH` on a CPU, all points elsewhere: the batches are the same for any number of cores);
    `devices` (several): each batch sharded over them along the point axis; `share`: one program
    for both conventions (`canonical_scene`)."""
    m = check_modes(modes)
    if batch is None:
        batch = MAX_BATCH if jax.default_backend() == "cpu" else len(scenes)
    if method is None:
        method = Auto()
    if isinstance(method, Auto):
        method = method.choose(scenes)
    if not isinstance(method, TabulatedRiccati):
        return _solve(scenes, m, method, search, share, progress, on_point, batch, devices)
    # a table (the default's or a given one) and its fallbacks where it does not resolve a point
    return Auto.solve(method, len(scenes), lambda meth, idx: _solve(
        [scenes[i] for i in idx], m, meth, search, share, progress, on_point if len(idx) == len(scenes) else None,
        batch, devices), progress)


def prepare_points(scenes: list[Scene], modes, *, method: AbstractImpedanceMethod | None = None,
                   search: GrowthSearch = GrowthSearch(), batch: int | None = None, share: bool = False,
                   progress: Callable[[str], None] | None = None) -> None:
    """Compile (or load) the kernels that `solve_points(scenes, modes, ...)` runs on its first
    method (the batches of `batch` points and fewer), without solving anything."""
    m = check_modes(modes)
    if batch is None:
        batch = MAX_BATCH if jax.default_backend() == "cpu" else len(scenes)
    method = Auto().choose(scenes) if method is None else method.choose(scenes) if isinstance(method, Auto) else method
    mp, _ = _pad_modes(m)
    for n in sorted({len(c) for c in _batches(len(scenes), batch)}):
        build_kernels(_stack(scenes[:n], _point_bucket(n), share), np.asarray(mp, np.float64), method, search,
                      n * m.size, progress=progress)


def solve_point(scene: Scene, modes, *, method: AbstractImpedanceMethod | None = None,
                search: GrowthSearch = GrowthSearch(), progress: Callable[[str], None] | None = None,
                share: bool = False) -> dict:
    """All modes of one scene: a dict of NumPy arrays, per-mode fields shaped like `modes`."""
    out = solve_points([scene], modes, method=method, search=search, progress=progress, share=share)
    return {k: (v if k.startswith("stats_") else v[0]) for k, v in out.items()}


def critical_ratios(
    scene: Scene,
    modes,
    voltages=None,
    *,
    method: AbstractImpedanceMethod | None = None,
    search: GrowthSearch | None = None,
    batch: int | None = None,
    progress: Callable[[str], None] | None = None,
    **settings,
) -> CGRSolution:
    """Critical growth ratio eta/gamma for every (voltage, mode), and the extreme CGR.

    **Arguments:**

    - `scene`: the `Scene` (its `V` is replaced by each of `voltages`).
    - `modes`: 1-D integer modes, each >= 2 (m = 1 is a rigid translation: det Z vanishes
      identically).
    - `voltages`: 1-D array of Vbar; default `[scene.V]`.
    - `method`: the bifurcation residual; default (None) the fast `TabulatedRiccati` with a
      fallback to finer tables and to `OuterRiccati` where a table does not resolve the shell.
    - `search`: a `GrowthSearch`; keyword `settings` (e.g. `eta_max=100.0`) replace its fields.
    - `batch`: the most voltages in one program call (default `MAX_BATCH`, 16, on a CPU).
    - `progress`: called with a line of text before compiling (the CLI prints it on stderr).

    **Returns:** a `CGRSolution`; `critical` fields have shape (len(voltages), len(modes)).
    """
    scene = as_scene(scene)
    m = check_modes(modes)
    search = GrowthSearch() if search is None else search
    if settings:
        search = replace(search, **settings)
    if voltages is None:
        voltages = np.atleast_1d(np.asarray(scene.V, np.float64))
    Vs = np.atleast_1d(np.asarray(voltages, np.float64))
    if Vs.ndim != 1:
        raise ValueError("voltages must be a 1-D array")
    if not bool(np.all(Vs >= 0)):
        raise ValueError(f"V must be >= 0; got {Vs}")
    if bool(np.any(Vs != 0)):
        require_electric(scene, f"voltages={Vs.tolist()}")
    scenes = [eqx.tree_at(lambda s: s.V, scene, jnp.asarray(V)) for V in Vs]
    on_point = (lambda i: progress(f"solved voltage {i + 1} of {len(Vs)}")) if progress and len(Vs) > 1 else None
    out = solve_points(scenes, m, method=method, search=search, batch=batch, progress=progress, on_point=on_point)
    crit = Critical(**{k: jnp.asarray(out[k]) for k in _CRIT}, stats={})
    ext = Extreme(**{k: jnp.asarray(out[f"extreme_{k}"]) for k in _EXT})
    stats = {k: int(np.sum(out[f"stats_{k}"])) for k in _STATS}
    if "stats_fallback" in out:
        stats["fallback"] = [int(v) for v in out["stats_fallback"]]
    return CGRSolution(voltages=jnp.asarray(Vs), modes=jnp.asarray(m), critical=crit, extreme=ext, stats=stats)


def _traced(tree) -> bool:
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(tree))


def critical_modes(
    scene: Scene,
    modes,
    *,
    method: AbstractImpedanceMethod | None = None,
    search: GrowthSearch | None = None,
    active=None,
    **settings,
) -> Critical:
    """Critical growth of each mode in `modes` (1-D, integers >= 2) for one scene.

    **Arguments:**

    - `method`: how the bifurcation residual is evaluated (default None: the default method of
      `critical_ratios`, `default_method` with its fallback to finer tables).
    - `search`: a `GrowthSearch` (grid, path end, root tolerance, pole test); keyword settings
      such as `eta_max=` or `n_scan=` override fields of the default one.
    - `active`: optional bool mask over `modes`; inactive modes are not searched (padding).

    The search runs on the host (`_search.search_points`). Inside a traced function (`jax.jit`,
    `jax.vmap`) it is called back from the program (`jax.pure_callback`; under `vmap` with every
    point of the batch in one search). It is not differentiable itself: `critical_eta` and
    `critical_ratio` give the derivatives at the root by the implicit function theorem.

    **Returns:** a `Critical` with fields shaped like `modes`; `stats` holds the number of
    Riccati solves, mode-evaluations and Diffrax steps.
    """
    scene = as_scene(scene)
    search = replace(GrowthSearch() if search is None else search, **settings)  # e.g. eta_max=20.0
    if _traced((scene, modes, active, method, search)):
        return _critical_callback(scene, modes, method, search, active)
    m = np.asarray(modes)
    act = np.ones(m.shape, bool) if active is None else np.asarray(active, bool).reshape(m.shape)
    flat = m.reshape(-1).astype(int)
    keep = act.reshape(-1)
    out = {k: np.full(flat.shape, np.nan) for k in ("eta", "gamma", "ratio", "lam_i", "lam_o", "eta_end")}
    out["result"] = np.zeros(flat.shape, np.int32)
    stats: dict = {}
    if np.any(keep):
        sol = solve_point(scene, flat[keep], method=method, search=search)
        for k in out:
            out[k][keep] = sol[k]
        stats = {k[6:]: int(np.sum(v)) for k, v in sol.items() if k.startswith("stats_")}
    fields = {k: jnp.asarray(v.reshape(m.shape)) for k, v in out.items()}
    return Critical(**fields, stats=stats)


_FIELDS = ("eta", "gamma", "ratio", "lam_i", "lam_o", "result", "eta_end")


def _critical_callback(scene, modes, method, search, active) -> Critical:
    """`critical_modes` called back from a traced program: the host search of every point of a
    (vmapped) batch at once (`vmap_method="broadcast_all"`)."""
    modes = jnp.asarray(modes)
    act = jnp.ones(modes.shape, bool) if active is None else jnp.asarray(active, bool)
    arrays, static = eqx.partition((scene, method, search), eqx.is_array)
    leaves, treedef = jax.tree.flatten(arrays)
    shape = modes.shape

    def host(m, a, *flat):
        m, a = np.asarray(m), np.asarray(a)
        batch = m.shape[: m.ndim - len(shape)]
        mm = m.reshape((-1,) + shape)
        aa = a.reshape((-1,) + shape)
        nb = mm.shape[0]
        flat = [np.asarray(x).reshape((nb,) + np.shape(x)[len(batch):]) for x in flat]
        out = {k: np.full((nb,) + shape, np.nan) for k in _FIELDS}
        out["result"] = np.zeros((nb,) + shape, np.int32)
        for i in range(nb):  # points with one mode list share a batch
            sc, meth, srch = eqx.combine(jax.tree.unflatten(treedef, [x[i] for x in flat]), static)
            keep = aa[i].reshape(-1)
            if not np.any(keep):
                continue
            mi = mm[i].reshape(-1).astype(int)[keep]
            sol = solve_points([sc], mi, method=meth, search=srch)
            for k in _FIELDS:
                v = out[k][i].reshape(-1)
                v[keep] = sol[k][0]
                out[k][i] = v.reshape(shape)
        return {k: v.reshape(batch + shape).astype(np.int32 if k == "result" else np.float64)
                for k, v in out.items()}

    structs = {k: jax.ShapeDtypeStruct(shape, jnp.int32 if k == "result" else jnp.float64) for k in _FIELDS}
    out = jax.pure_callback(host, structs, modes, act, *leaves, vmap_method="broadcast_all")
    return Critical(**out, stats={})
