"""The batched public entry point: critical ratios over voltages x modes.

`critical_ratios(scene, modes, voltages)` solves every (voltage, mode) pair with one compiled
program per scene structure (`_programs.py`): all modes of one voltage share the base state and
one Riccati ODE (`_search.py`); the mode axis is padded to a bucket size so that other mode
ranges reuse the program, and every parameter is an array leaf, so new values never recompile.

Voltages: on a CPU each voltage is one call of the single-point program (a vmapped adaptive
solve runs until its slowest lane finishes, so lanes in lockstep cost more than they save:
measured 2x on the Section 5.2 map), the calls spread over the cores by a thread pool
(`$EGJAX_THREADS`, default all cores); on an accelerator, or with `batch=k`, the point is
`jax.vmap`ped over the voltages, k at a time.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from ._critical import Critical, Extreme, critical_modes, extreme
from ._methods import AbstractImpedanceMethod, OuterRiccati
from ._programs import mode_bucket, run
from ._scene import Scene
from ._search import GrowthSearch
from ._settings import replace

__all__ = ["CGRSolution", "critical_ratios", "solve_point", "solve_points", "check_modes"]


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
_STATS = ("riccati_solves", "mode_solves", "diffrax_steps", "scan_points", "refine_steps", "iterations", "path_steps")


def _point(scene: Scene, modes, active, method, search) -> dict:
    """One scene, all (padded) modes: the body of every critical-ratio program."""
    crit = critical_modes(scene, modes, method=method, search=search, active=active)
    ext = extreme(scene, crit, modes, active=active)
    out = {k: getattr(crit, k) for k in _CRIT}
    out.update({f"extreme_{k}": getattr(ext, k) for k in _EXT})
    out.update({f"stats_{k}": v for k, v in crit.stats.items()})
    return out


def _points(scenes: Scene, modes, active, method, search) -> dict:
    return jax.vmap(lambda s: _point(s, modes, active, method, search))(scenes)


def _workers() -> int:
    """Points solved at once on a CPU: `$EGJAX_THREADS`, default the number of cores."""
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


def canonical_scene(scene: Scene) -> Scene:
    """The scene as programs take it: leaves as float64 arrays (no weak types, no Python floats),
    and the convention in its shared form (`AbstractConvention.shared`: the paper and consistent
    conventions of one structure share a program)."""
    scene = eqx.tree_at(lambda s: s.convention, scene, scene.convention.shared(scene))
    return jax.tree.map(lambda x: jnp.asarray(x, jnp.float64) if eqx.is_inexact_array_like(x)
                        and not isinstance(x, bool) else x, scene)


def solve_point(scene: Scene, modes, *, method: AbstractImpedanceMethod = OuterRiccati(),
                search: GrowthSearch = GrowthSearch(), progress: Callable[[str], None] | None = None) -> dict:
    """All modes of one scene with the shared compiled program; a dict of NumPy arrays, per-mode
    fields shaped like `modes`."""
    m = check_modes(modes)
    mp, act = _pad_modes(m)
    out = run("critical", _point, canonical_scene(scene), mp, act, method, search, progress=progress)
    M = m.size
    return {k: np.asarray(v)[:M] if v.ndim == 1 and k in _CRIT else np.asarray(v) for k, v in out.items()}


def solve_points(scenes: list[Scene], modes, *, method: AbstractImpedanceMethod = OuterRiccati(),
                 search: GrowthSearch = GrowthSearch(), batch: int | None = None,
                 progress: Callable[[str], None] | None = None, on_point: Callable[[int], None] | None = None,
                 devices=None) -> dict:
    """Scenes of one structure, all modes each: a dict of arrays with a leading point axis.

    `batch=None`: one point at a time on a CPU, all at once (vmapped) elsewhere. With `devices`
    (several), each batch is sharded over them along the point axis (`batch` a multiple of
    their number)."""
    if batch is None:
        batch = 1 if jax.default_backend() == "cpu" else len(scenes)
    m = check_modes(modes)
    outs = []
    if batch == 1:
        # The first point compiles (or loads) the program; the others run on a thread pool, one
        # point per core: XLA releases the GIL, and a point's program is single-threaded.
        first = solve_point(scenes[0], m, method=method, search=search, progress=progress)
        if on_point is not None:
            on_point(0)
        outs = [first]
        workers = min(_workers(), len(scenes) - 1)
        if workers > 1:
            with ThreadPoolExecutor(workers) as pool:
                futures = [pool.submit(solve_point, sc, m, method=method, search=search) for sc in scenes[1:]]
                for i, fut in enumerate(futures, start=1):
                    outs.append(fut.result())
                    if on_point is not None:
                        on_point(i)
        else:
            for i, sc in enumerate(scenes[1:], start=1):
                outs.append(solve_point(sc, m, method=method, search=search))
                if on_point is not None:
                    on_point(i)
        return {k: np.stack([o[k] for o in outs]) for k in outs[0]}
    mp, act = _pad_modes(m)
    for s in range(0, len(scenes), batch):
        group = [canonical_scene(sc) for sc in scenes[s:s + batch]]
        n = len(group)
        group += [group[-1]] * (batch - n)
        stacked = jax.tree.map(lambda *x: jnp.stack(x), *group)
        sharding = None
        if devices is not None and len(devices) > 1:
            mesh = jax.sharding.Mesh(np.array(devices), ("points",))
            sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("points"))
            arrays, rest = eqx.partition(stacked, eqx.is_array)
            stacked = eqx.combine(jax.device_put(arrays, sharding), rest)
        out = run(f"critical_x{batch}", _points, stacked, mp, act, method, search, progress=progress,
                  in_memory=sharding is not None)
        outs.append({k: np.asarray(v)[:n] for k, v in out.items()})
        if on_point is not None:
            on_point(s + n - 1)
    out = {k: np.concatenate([o[k] for o in outs]) for k in outs[0]}
    return {k: v[:, : m.size] if k in _CRIT else v for k, v in out.items()}


def critical_ratios(
    scene: Scene,
    modes,
    voltages=None,
    *,
    method: AbstractImpedanceMethod = OuterRiccati(),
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
    - `method`: the bifurcation residual (`OuterRiccati()` by default).
    - `search`: a `GrowthSearch`; keyword `settings` (e.g. `eta_max=100.0`) replace its fields.
    - `batch`: voltages vmapped together; default 1 on CPU, all at once on an accelerator.
    - `progress`: called with a line of text before compiling (the CLI prints it on stderr).

    **Returns:** a `CGRSolution`; `critical` fields have shape (len(voltages), len(modes)).
    """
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
    if scene.electric is None and bool(np.any(Vs != 0)):
        raise ValueError("V must be 0 in a scene without electric coupling (give alpha/beta)")
    scenes = [eqx.tree_at(lambda s: s.V, scene, jnp.asarray(V)) for V in Vs]
    on_point = (lambda i: progress(f"solved voltage {i + 1} of {len(Vs)}")) if progress and len(Vs) > 1 else None
    out = solve_points(scenes, m, method=method, search=search, batch=batch, progress=progress, on_point=on_point)
    crit = Critical(**{k: jnp.asarray(out[k]) for k in _CRIT}, stats={})
    ext = Extreme(**{k: jnp.asarray(out[f"extreme_{k}"]) for k in _EXT})
    stats = {k: int(np.sum(out[f"stats_{k}"])) for k in _STATS}
    return CGRSolution(voltages=jnp.asarray(Vs), modes=jnp.asarray(m), critical=crit, extreme=ext, stats=stats)
