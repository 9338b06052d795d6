"""Sweeps on a pool of worker processes: dask.distributed (or any `concurrent.futures` pool) and
zarr stores written by region.

The points of a sweep are independent, so they run as independent *tasks*, not as one SPMD
program: a task is one block of points - `solver.chunk` consecutive values of the last swept
coordinate at one index of the others - and is a pure function of the configuration and its
index (`run_task(config_json, k)`), keyed `egjax-<config hash>-<k>` and submitted with retries.
A worker that dies takes its task with it; the scheduler gives the task to another worker, and
because the task recomputes the same points with the same compiled program it writes the same
bytes.

Stores.
- `.zarr` (many writers): the client writes a *template* first (every variable, coordinate and
  attribute of the netCDF store, data left at the fill value; zarr chunks one task wide along the
  last swept coordinate, one along the others, all modes), then each task writes its own
  chunk-aligned region and sets its element of `task_done` (its own zarr chunk), so no two tasks
  ever touch the same chunk. A rerun computes only the tasks whose flag is not set; a task that
  failed after its retries leaves its region at the fill value and its flag unset.
  `export_netcdf` writes the single-writer netCDF file of today's engine from a complete store.
- `.nc` with an executor: tasks return their arrays and the client alone writes them, as
  checksummed parts (the same durability as the in-process engine).

Workers. `local_cluster(n)` starts n single-threaded worker processes (spawned, not forked:
a forked JAX runtime is unsafe) with XLA and BLAS limited to `threads` threads each
(n x threads = cores), the persistent compilation cache shared through `EGJAX_CACHE` (each
program structure compiles once per node and is loaded by the other workers), and, on GPUs, one
worker per device with memory preallocation off.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from ._files import replacing
from ._programs import cache_dir
from ._sweep.config import ConfigError, load_sweep_config
from ._sweep.points import EXTREME, FIELDS, dtype_fill, solve_points, sweep_method
from ._sweep.store import dataset_attrs, variable_attrs

__all__ = ["SweepIncomplete", "plan_tasks", "pool", "run_task", "local_cluster", "worker_env", "sweep_zarr",
           "export_netcdf", "run_tasks"]

RETRIES = 2


class SweepIncomplete(RuntimeError):
    """Some tasks failed after their retries; their regions are marked missing in the store."""

    def __init__(self, failures: list[dict], path: str):
        self.failures = failures
        lines = [f"task {f['task']} (points {f['points']}): {f['error']}" for f in failures[:5]]
        more = f" and {len(failures) - 5} more" if len(failures) > 5 else ""
        super().__init__(f"{len(failures)} task(s) failed after their retries{more}; their regions stay missing "
                         f"in {path} (rerun to retry them):\n  " + "\n  ".join(lines))


def require(module: str) -> None:
    """Import `module` or say how to install it (the distributed parts are an optional extra)."""
    import importlib

    try:
        importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{module} is needed for sweeps on workers and zarr stores: "
                          "pip install 'egjax[distributed]'") from None


# --------------------------------------------------------------------------------------- tasks
def plan_tasks(cfg) -> list[dict]:
    """The tasks of a sweep, in order: each a dict with `lead` (index over all swept coordinates
    but the last), `block` (slice of the last), `index` (flat point indices, C order)."""
    pdims = cfg.point_dims
    shape = [len(cfg.grid[d]) for d in pdims] or [1]
    chunk = int(cfg.solver["chunk"])
    tasks = []
    for lead in itertools.product(*(range(n) for n in shape[:-1])):
        for b in range(math.ceil(shape[-1] / chunk)):
            sl = slice(b * chunk, min((b + 1) * chunk, shape[-1]))
            flat = [int(np.ravel_multi_index((*lead, j), shape)) for j in range(sl.start, sl.stop)]
            tasks.append(dict(lead=tuple(lead), block=(sl.start, sl.stop), b=b, index=flat))
    return tasks


def _task_grid(cfg) -> tuple[int, ...]:
    pdims = cfg.point_dims
    shape = [len(cfg.grid[d]) for d in pdims] or [1]
    return (*shape[:-1], math.ceil(shape[-1] / int(cfg.solver["chunk"])))


@functools.lru_cache(maxsize=4)
def _sweep_method(config_json: str):
    return sweep_method(load_sweep_config(json.loads(config_json)))


def run_task(config_json: str, k: int, zarr_path: str | None = None) -> dict:
    """Solve task k of the sweep described by `config_json` (`SweepConfig.to_json()`).

    Pure: the same arguments give the same numbers. With `zarr_path`, the results are written to
    the task's region of that store and its `task_done` flag is set; the return value is then a
    small summary. Without it the arrays are returned (the client writes them)."""
    t0 = time.perf_counter()
    cfg = load_sweep_config(json.loads(config_json))
    task = plan_tasks(cfg)[k]
    points = cfg.points()
    pts = [points[i] for i in task["index"]]
    solver = dict(cfg.solver, chunk=len(pts))  # one compiled call per structure within the task
    # the method of the whole sweep (the table of its thickest shell), the one the store names, not
    # the one this task's points alone would get; once per sweep in a worker process
    method = _sweep_method(config_json)
    per_mode, per_point = solve_points(pts, sorted(cfg.grid["m"]), solver, progress=False, method=method)
    out = {f: per_mode[f] for f in FIELDS}
    out.update({f: per_point[f] for f in EXTREME})
    if zarr_path is None:
        return dict(task=k, index=task["index"], arrays=out, seconds=time.perf_counter() - t0, pid=os.getpid(),
                    method=repr(method))
    _write_region(zarr_path, cfg, task, out)
    return dict(task=k, index=task["index"], seconds=time.perf_counter() - t0, pid=os.getpid(), method=repr(method))


# ------------------------------------------------------------------------------------- workers
def worker_env(threads: int = 1, *, gpu: int | None = None, cache: str | None = None) -> dict[str, str]:
    """Environment of one worker process: XLA and BLAS threads, the shared program cache, and on a
    GPU the device it owns with memory preallocation off."""
    env = {
        "OMP_NUM_THREADS": str(threads), "OPENBLAS_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads),
        "EGJAX_THREADS": str(threads),
        "XLA_FLAGS": " ".join(f for f in os.environ.get("XLA_FLAGS", "").split()
                              if not f.startswith("--xla_force_host_platform_device_count"))
        + f" --xla_cpu_multi_thread_eigen={'true' if threads > 1 else 'false'}",
    }
    if cache is None:
        c = cache_dir()
        cache = "" if c is None else str(c)
    env["EGJAX_CACHE"] = cache
    if gpu is not None:
        env.update(CUDA_VISIBLE_DEVICES=str(gpu), XLA_PYTHON_CLIENT_PREALLOCATE="false")
    return env


def local_cluster(n_workers: int, *, threads: int | None = None, gpus: int = 0, cache: str | None = None):
    """An embedded dask.distributed cluster of `n_workers` spawned single-process workers (one per
    GPU when `gpus` > 0); threads per worker default to cores // workers."""
    import dask
    from distributed import LocalCluster, Nanny, Scheduler, SpecCluster

    dask.config.set({"distributed.worker.multiprocessing-method": "spawn"})
    if gpus:
        workers = {i: {"cls": Nanny, "options": {"nthreads": 1, "env": worker_env(1, gpu=i, cache=cache)}}
                   for i in range(gpus)}
        return SpecCluster(workers=workers, scheduler={"cls": Scheduler, "options": {"dashboard_address": ":0"}})
    threads = threads or max(1, (os.cpu_count() or 1) // n_workers)
    return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                        env=worker_env(threads, cache=cache))


@contextlib.contextmanager
def pool(executor=None, workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """The executor to submit to: the one given, a client of `scheduler`, or an embedded cluster
    of `workers` processes (closed on exit); None for in-process."""
    if executor is not None:
        yield executor
        return
    if scheduler is None and workers is None:
        yield None
        return
    require("distributed")
    from distributed import Client

    if scheduler is not None:
        client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    cluster = local_cluster(workers)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _is_dask(executor) -> bool:
    return type(executor).__module__.startswith("distributed")


def run_tasks(cfg, todo: Sequence[int], *, executor=None, zarr_path: str | None = None, retries: int = RETRIES,
              progress: bool = True, on_result: Callable[[dict], None] | None = None) -> list[dict]:
    """Run the tasks `todo` (in-process when `executor` is None) and call `on_result` with each
    finished one; return the failures (task, points, error) after `retries` retries each."""
    from tqdm import tqdm  # (tqdm.auto warns in a kernel without ipywidgets; the bar goes to stderr anyway)

    cfg_json = cfg.to_json()
    tasks = plan_tasks(cfg)
    failures: list[dict] = []
    bar = tqdm(total=len(todo), desc="egjax sweep", unit="task", disable=not progress, file=sys.stderr)
    if executor is not None and _is_dask(executor) and progress:
        link = getattr(executor, "dashboard_link", None)
        bar.write(f"egjax: {len(todo)} tasks on {len(executor.scheduler_info().get('workers', {}))} workers; "
                  f"dashboard {link}" if link else "egjax: dashboard not available (pip install bokeh)",
                  file=sys.stderr)

    def fail(k, err):
        failures.append(dict(task=k, points=tasks[k]["index"], error=f"{type(err).__name__}: {err}"))

    if executor is None:
        for k in todo:
            for attempt in range(retries + 1):
                try:
                    res = run_task(cfg_json, k, zarr_path)
                    break
                except Exception as e:  # reported with the task's points
                    if attempt == retries:
                        fail(k, e)
                        res = None
            if res is not None and on_result is not None:
                on_result(res)
            bar.update(1)
    elif _is_dask(executor):
        from distributed import as_completed

        digest = cfg.digest()

        def submit(ks):
            return {executor.submit(run_task, cfg_json, k, zarr_path, key=f"egjax-{digest}-{k}", retries=retries,
                                    pure=False): k for k in ks}

        # The first task runs alone: its worker compiles the programs into the shared cache, and
        # the other workers then load them instead of compiling the same programs side by side.
        futures = submit(todo[:1])
        ac = as_completed(futures)
        primed = False
        for fut in ac:
            if not primed:
                primed = True
                more = submit(todo[1:])
                futures.update(more)
                ac.update(more)
            k = futures[fut]
            try:
                res = fut.result()
            except Exception as e:
                fail(k, e)
            else:
                if on_result is not None:
                    on_result(res)
            bar.update(1)
    else:  # any concurrent.futures-like pool: retries on the client
        import concurrent.futures as cf

        attempts = {k: 0 for k in todo}
        pending = {executor.submit(run_task, cfg_json, k, zarr_path): k for k in todo}
        while pending:
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                k = pending.pop(fut)
                try:
                    res = fut.result()
                except Exception as e:
                    attempts[k] += 1
                    if attempts[k] > retries:
                        fail(k, e)
                        bar.update(1)
                    else:
                        pending[executor.submit(run_task, cfg_json, k, zarr_path)] = k
                    continue
                if on_result is not None:
                    on_result(res)
                bar.update(1)
    bar.close()
    return failures


# ---------------------------------------------------------------------------------------- zarr
def _dataset_template(cfg, digest: str):
    """The store's variables, coordinates and attributes (lazy: nothing but metadata is written)."""
    import dask.array as da
    import xarray as xr

    pdims = cfg.point_dims
    shape = [len(cfg.grid[d]) for d in pdims]
    modes = sorted(cfg.grid["m"])
    chunk = int(cfg.solver["chunk"])
    chunks = (*[1] * max(len(pdims) - 1, 0), *([chunk] if pdims else []))
    data = {}
    for f in FIELDS:
        dtype, fill = dtype_fill(f)
        data[f] = xr.DataArray(da.full((*shape, len(modes)), fill, dtype=dtype, chunks=(*chunks, len(modes))),
                               dims=[*pdims, "m"], attrs=variable_attrs(f))
    for f in EXTREME:
        dtype, fill = dtype_fill(f)
        data[f] = xr.DataArray(da.full(tuple(shape), fill, dtype=dtype, chunks=chunks), dims=pdims,
                               attrs=variable_attrs(f))
    grid = _task_grid(cfg)
    data["task_done"] = xr.DataArray(
        da.zeros(grid, dtype=np.int8, chunks=(1,) * len(grid)), dims=[*[f"task_{d}" for d in pdims[:-1]], "task_block"],
        attrs=dict(long_name="1 where the task that writes this block of points has finished (resume marker)"))
    coords = {d: np.asarray(cfg.grid[d]) for d in pdims}
    coords["m"] = np.asarray(modes)
    return xr.Dataset(data, coords=coords, attrs=dataset_attrs(cfg, digest))


def _write_region(path: str, cfg, task: dict, out: Mapping[str, np.ndarray]) -> None:
    """Write one task's results into its chunk-aligned region, then set its done flag."""
    import zarr

    g = zarr.open_group(path, mode="r+")
    lead, (j0, j1) = task["lead"], task["block"]
    region = (*lead, slice(j0, j1)) if cfg.point_dims else ()
    for f in FIELDS:
        a = np.asarray(out[f])
        g[f][region] = a.astype(dtype_fill(f)[0]) if cfg.point_dims else a[0]
    for f in EXTREME:
        a = np.asarray(out[f]).astype(dtype_fill(f)[0])
        g[f][region] = a if cfg.point_dims else a[0]
    g["task_done"][(*lead, task["b"])] = 1


def _open_store(path: str):
    import xarray as xr

    return xr.open_zarr(path, consolidated=False)


def sweep_zarr(cfg, *, executor=None, workers: int | None = None, scheduler: str | None = None,
               retries: int = RETRIES, force: bool = False, progress: bool = True):
    """Run (or resume) a sweep into a zarr store; return the store opened as an `xarray.Dataset`.

    Tasks already marked done are skipped; the others run on the executor (in-process without
    one). Raises `SweepIncomplete` (after writing everything else) when tasks failed."""
    import shutil

    require("zarr")
    require("dask")
    digest = cfg.digest()
    path = cfg.path
    if os.path.exists(path) and force:
        shutil.rmtree(path)
    if os.path.exists(path):
        try:
            stored = _open_store(path).attrs.get("config_hash")
        except Exception:  # a store that cannot be read is not ours to overwrite
            stored = None
        if stored != digest:
            raise ConfigError(f"output.path {path} holds a different sweep (or no egjax store); "
                              "remove it or use --force")
    else:
        # the zarr fill value is what an unwritten region reads as: -1 (no status) for the codes
        fill = {v: {"fill_value": -1} for v in ("status", "extreme_status", "m_cr")}
        # consolidated metadata (the store's metadata does not change after the template: tasks write
        # array regions only), so that a reader's plain `xr.open_zarr(path)` opens it without a warning;
        # zarr 3 warns that consolidation is not yet in its format's specification: said here, once
        with warnings.catch_warnings(), replacing(path) as tmp:
            warnings.filterwarnings("ignore", message="Consolidated metadata is currently not part")
            _dataset_template(cfg, digest).to_zarr(tmp, compute=False, mode="w", consolidated=True, encoding=fill)
    done = np.asarray(_open_store(path)["task_done"].values).ravel()
    todo = [k for k in range(done.size) if not done[k]]
    with pool(executor, workers, scheduler) as ex:
        failures = run_tasks(cfg, todo, executor=ex, zarr_path=path, retries=retries, progress=progress)
    ds = _open_store(path)
    ds.attrs["tasks_run"] = len(todo)
    if failures:
        raise SweepIncomplete(failures, path)
    return ds.transpose(*cfg.dims, *[d for d in ds.dims if d.startswith("task_")])


def export_netcdf(zarr_path: str, nc_path: str) -> str:
    """Write a complete zarr sweep store as the netCDF file today's engine writes (the same
    variables, coordinates and attributes; `task_done` dropped)."""
    ds = _open_store(zarr_path)
    missing = int((ds["task_done"].values == 0).sum())
    if missing:
        raise ConfigError(f"{zarr_path} is incomplete ({missing} task(s) missing): rerun the sweep before exporting")
    cfg = load_sweep_config(json.loads(ds.attrs["config"]))
    out = ds.drop_vars("task_done").load().transpose(*cfg.dims)
    for v in out.variables.values():
        v.encoding = {}
    with replacing(nc_path) as tmp:
        out.to_netcdf(tmp, engine="h5netcdf")
    return nc_path
