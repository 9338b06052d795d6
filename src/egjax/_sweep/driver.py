"""`egjax.sweep`: run (or resume) a sweep configuration into its store.

In process, the points are solved chunk by chunk (`points.solve_points`) and each chunk is saved as
a checksummed part (`store`); with an executor (a dask cluster, a process pool) the points run as
independent tasks (`egjax._distributed`), and a `.zarr` output is written by region by the tasks
themselves. Either way the result is one labelled `xarray.Dataset` on disk.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from .. import _distributed
from .config import ConfigError, SweepConfig, load_sweep_config
from .points import plan_chunks, point_scene, solve_points, sweep_method
from .store import Lock, Manifest, assemble, atomic_save, preflight, sha256

__all__ = ["sweep"]


def sweep(
    config: SweepConfig | str | os.PathLike | Mapping,
    *,
    progress: bool = True,
    force: bool = False,
    devices: Sequence | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    executor=None,
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int | None = None,
):
    """Run (or resume) a sweep and return its `xarray.Dataset` (also written to `config.path`).

    - `progress`: a tqdm bar per chunk (or task) on stderr.
    - `force`: discard a finished store or parts of a different configuration and start over.
    - `devices`: devices to shard each chunk over (default all of `jax.devices()`).
    - `on_chunk(done, total)`: called after each chunk is saved (tests use it to interrupt).
    - `executor`: run the points as independent tasks on this pool (a `distributed.Client`, a
      `concurrent.futures.ProcessPoolExecutor`, ...); `workers=N` starts an embedded dask cluster
      of N worker processes, `scheduler=ADDRESS` joins a running one (`[executor]` in the config
      says the same); `retries` per task (default 2). See `egjax._distributed`.
    - An output path ending in `.zarr` is a store written by region, by many workers (or in
      process); `egjax._distributed.export_netcdf` writes its netCDF file.

    Data variables: `ratio`, `eta`, `gamma`, `lambda_i`, `lambda_o`, `status` over all grid
    dimensions; `extreme_ratio`, `m_cr`, `extreme_status`, `gap` over the grid without `m`
    (Eq. 63 over the listed modes). Status codes are CF flags (`flag_values`, `flag_meanings`).
    Along a load path (`[path] along = "V"` or `"P"`): `critical_load`, `lambda_i`, `lambda_o`, `status`,
    `folds_before` per mode and `first_load`, `first_m`, `first_event` (an index of
    `egjax.EVENTS`) per point (`egjax.critical_loads` at the path's fixed growth).
    """
    import xarray as xr

    cfg = config if isinstance(config, SweepConfig) else load_sweep_config(config)
    workers = workers if workers is not None else cfg.executor.get("workers")
    scheduler = scheduler if scheduler is not None else cfg.executor.get("scheduler")
    retries = retries if retries is not None else cfg.executor.get("retries", _distributed.RETRIES)
    if workers is not None and scheduler is not None:
        raise ConfigError("workers and scheduler exclude each other: start a cluster here, or join one")
    distributed = executor is not None or workers is not None or scheduler is not None
    digest = cfg.digest()
    final = cfg.path
    if final.endswith(".zarr"):
        preflight(final, 1, 1)
        with Lock(final + ".lock"):
            return _distributed.sweep_zarr(cfg, executor=executor, workers=workers, scheduler=scheduler,
                                           retries=retries, force=force, progress=progress)
    parts = final + ".parts"
    if os.path.exists(final) and not force:
        try:
            with xr.open_dataset(final, engine="h5netcdf") as ds:
                if ds.attrs.get("config_hash") == digest:
                    return ds.load()
        except (OSError, ValueError):  # not a netCDF file (or a directory): not ours to overwrite
            raise ConfigError(f"output.path {final} exists and is not an egjax sweep store; remove it or use "
                              "--force") from None
        raise ConfigError(f"output.path {final} holds a different sweep; remove it or use --force")
    pdims = cfg.point_dims
    shape = [len(cfg.grid[d]) for d in pdims]
    points = cfg.points()
    modes = sorted(cfg.grid["m"])
    M = len(modes)
    preflight(final, len(points), M)
    with Lock(final + ".lock"):
        if force:
            shutil.rmtree(parts, ignore_errors=True)
        os.makedirs(parts, exist_ok=True)
        manifest = Manifest(os.path.join(parts, "manifest.json"), digest, cfg)
        if distributed:  # independent tasks on a pool; this process alone writes the parts
            tasks = _distributed.plan_tasks(cfg)
            names = [f"task{k}.npz" for k in range(len(tasks))]
            todo = [k for k in range(len(tasks)) if not manifest.verified(os.path.join(parts, names[k]), names[k])]

            def keep(res):
                path = os.path.join(parts, names[res["task"]])
                atomic_save(path, index=np.asarray(res["index"]), **res["arrays"])
                manifest.record(names[res["task"]], sha256(path))

            with _distributed.pool(executor, workers, scheduler) as ex:
                failures = _distributed.run_tasks(cfg, todo, executor=ex, retries=retries, progress=progress,
                                                  on_result=keep)
            if failures:
                raise _distributed.SweepIncomplete(failures, parts)
            method = sweep_method(cfg)
            ds = assemble(cfg, digest, final, parts, names, points, pdims, shape, modes, M, method)
            ds.attrs["tasks_run"] = len(todo)
            ds.attrs.update(parts_reused=len(tasks) - len(todo), parts=len(tasks))  # this run's (not in the file)
            return ds
        jobs = plan_chunks([point_scene(p) for p in points], cfg.solver["chunk"])
        names = [f"g{g}_c{k}.npz" for k, (g, _, _) in enumerate(jobs)]

        def store(k, idx, out):
            path = os.path.join(parts, names[k])
            atomic_save(path, index=np.asarray(idx), **out)
            manifest.record(names[k], sha256(path))

        def have(k):
            return manifest.verified(os.path.join(parts, names[k]), names[k])

        reused = sum(bool(have(k)) for k in range(len(jobs)))  # a resumed sweep's verified chunks
        method = solve_points(points, modes, cfg.solver, devices=devices, progress=progress, skip=have, save=store,
                              on_chunk=on_chunk, load_path=cfg.load_path)
        ds = assemble(cfg, digest, final, parts, names, points, pdims, shape, modes, M, method)
        ds.attrs.update(parts_reused=reused, parts=len(jobs))  # this run's (not in the file)
        return ds
