"""Sweeps on worker processes (`egjax._distributed`), with a real dask `LocalCluster` (spawned
workers) and real signals: the same numbers as the in-process engine, workers or the client
killed mid-sweep, regions that never overlap, a changed config refused."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest
import xarray as xr
import zarr

from egjax import ConfigError, sweep
from egjax._distributed import export_netcdf, local_cluster, plan_tasks
from egjax._sweep import EXTREME, FIELDS, load_sweep_config

distributed = pytest.importorskip("distributed")

VARS = FIELDS + EXTREME


def config(path, V=(0.0, 0.01, 0.02, 0.03), chunk=2):
    """A thick consistent shell that bifurcates (Ro = 2, Gv = 0.2), V = 0 and V > 0 structures."""
    return dict(scene=dict(Gv=0.2, Ro=2.0, P=0.0, beta=0.5), grid=dict(V=list(V), m=[7, 8, 9]),
                output=dict(path=str(path)), solver=dict(rtol=1e-8, chunk=chunk))


def assert_same(a, b, rtol=2e-9, atol=2e-9):
    """Equal to the solver's accuracy: 2e-9 (the root refined to 1e-9 at rtol 1e-8; atol for
    `gap`, a difference of two O(1) ratios). A worker's task batches other points together than
    the in-process engine's chunks, and the points of a batch share the Riccati solve's step size
    (`TabulatedRiccati`), so results agree to the tolerance, not bitwise; statuses and NaNs
    exactly."""
    for v in VARS:
        x, y = np.asarray(a[v].values), np.asarray(b[v].values)
        assert a[v].dims == b[v].dims, v
        assert np.array_equal(np.isnan(x), np.isnan(y)) if x.dtype.kind == "f" else np.array_equal(x, y), v
        if x.dtype.kind == "f":
            np.testing.assert_allclose(x[~np.isnan(x)], y[~np.isnan(y)], rtol=rtol, atol=atol if v == "gap" else 0,
                                       err_msg=v)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Today's in-process engine, netCDF."""
    d = tmp_path_factory.mktemp("ref")
    return sweep(config(d / "ref.nc"), progress=False)


@pytest.fixture(scope="module")
def client():
    cluster = local_cluster(2)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_two_workers_equal_the_in_process_engine_and_export_equals_its_store(reference, client, tmp_path):
    ds = sweep(config(tmp_path / "s.zarr"), executor=client, progress=False)
    assert ds.attrs["tasks_run"] == len(plan_tasks(load_sweep_config(config(tmp_path / "s.zarr"))))
    assert_same(ds, reference)
    assert int((ds["status"].values == 0).sum()) > 0  # a sweep with bifurcations, not only statuses
    with warnings.catch_warnings():  # a reader's plain open_zarr: consolidated metadata, no warning
        warnings.simplefilter("error")
        with xr.open_zarr(str(tmp_path / "s.zarr")) as plain:
            np.testing.assert_array_equal(plain["status"].values, ds["status"].transpose(*plain["status"].dims).values)
    out = export_netcdf(str(tmp_path / "s.zarr"), str(tmp_path / "export.nc"))
    with xr.open_dataset(out, engine="h5netcdf") as e:
        assert_same(e, ds, rtol=0, atol=0)  # the export is the store, bit for bit
        assert_same(e, reference)
        assert sorted(e.data_vars) == sorted(reference.data_vars)
        assert {c: list(e[c].values) for c in e.coords} == {c: list(reference[c].values) for c in reference.coords}
        for k, v in reference.attrs.items():
            if k in ("parts_reused", "parts"):  # the returned dataset's account of its run, not the store's
                assert k not in e.attrs
            elif k in ("config", "config_hash"):  # the output path differs (.zarr / .nc), nothing else
                ce, cr = json.loads(e.attrs["config"]), json.loads(reference.attrs["config"])
                ce["output"], cr["output"] = None, None
                assert ce == cr
            else:
                assert str(e.attrs[k]) == str(v), k
        for v in VARS:
            assert e[v].attrs.keys() == reference[v].attrs.keys()


@pytest.mark.slow  # 30 s; the dask path (two workers, export to netCDF) stays in the default suite
def test_any_concurrent_futures_pool_and_a_netcdf_output(reference, tmp_path):
    """`executor=` a ProcessPoolExecutor (spawned), output netCDF: the client writes the parts."""
    import concurrent.futures as cf
    import multiprocessing as mp

    with cf.ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        ds = sweep(config(tmp_path / "p.nc"), executor=pool, progress=False)
    assert_same(ds, reference)


def test_regions_are_disjoint_chunk_aligned_and_cover_the_grid(tmp_path):
    cfg = load_sweep_config(dict(config(tmp_path / "g.zarr", V=(0.0, 0.01, 0.02, 0.03, 0.04)), grid=dict(
        V=[0.0, 0.01, 0.02, 0.03, 0.04], Ro=[1.5, 2.0], m=[7, 8])))
    tasks = plan_tasks(cfg)
    flat = sorted(i for t in tasks for i in t["index"])
    assert flat == list(range(5 * 2))  # every point once
    from egjax._distributed import _dataset_template

    _dataset_template(cfg, cfg.digest()).to_zarr(str(tmp_path / "g.zarr"), compute=False, consolidated=False)
    g = zarr.open_group(str(tmp_path / "g.zarr"), mode="r")
    shape, chunks = g["extreme_ratio"].shape, g["extreme_ratio"].chunks  # dims (V, Ro): tasks run along Ro
    assert chunks == (1, 2)
    for t in tasks:
        j0, j1 = t["block"]
        assert j0 % chunks[-1] == 0 and (j1 - j0 == chunks[-1] or j1 == shape[-1])  # exactly one zarr chunk
    assert len({(t["lead"], t["block"]) for t in tasks}) == len(tasks)


def test_every_task_is_solved_with_the_method_its_store_names(tmp_path, monkeypatch):
    """Tasks along V, one per Ro: the thin shell's task alone would get a 17-node table, the thick
    one's 65 nodes; both are solved with the sweep's method (65 nodes, its thickest shell), the one
    the store's `method` attribute names, as the in-process engine solves every point (the method
    each task's solve is called with, recorded)."""
    from egjax import _distributed
    from egjax._sweep.store import dataset_attrs

    real, used = _distributed.solve_points, []

    def recording(*args, **kw):
        out = real(*args, **kw)
        used.append(repr(kw.get("method")))
        return out

    monkeypatch.setattr(_distributed, "solve_points", recording)
    cfg = load_sweep_config(dict(config(tmp_path / "t.zarr"), grid=dict(Ro=[1.1, 2.0], V=[0.0], m=[7])))
    named = dataset_attrs(cfg, cfg.digest())["method"]
    assert "nodes=65" in named
    tasks = plan_tasks(cfg)
    assert len(tasks) == 2
    for k in range(len(tasks)):
        assert _distributed.run_task(cfg.to_json(), k)["method"] == named, k
    assert used == [named, named]


def test_a_changed_config_at_the_same_path_is_refused(tmp_path):
    sweep(config(tmp_path / "c.zarr", V=(0.0, 0.01)), progress=False)
    with pytest.raises(ConfigError, match="different sweep"):
        sweep(config(tmp_path / "c.zarr", V=(0.0, 0.02)), progress=False)


def _worker_pids(client):
    return client.run(os.getpid)


def test_a_worker_killed_mid_task_is_replaced_and_the_store_is_identical(reference, client, tmp_path):
    """SIGKILL the worker that runs the first task (it is compiling or solving); the scheduler gives
    the task to another worker and the store equals the uninterrupted run."""
    path = tmp_path / "k.zarr"
    result, errors = {}, []

    def run():
        try:
            result["ds"] = sweep(config(path, chunk=1), executor=client, progress=False)
        except Exception as e:
            errors.append(e)

    pids = _worker_pids(client)
    th = threading.Thread(target=run)
    th.start()
    victim, t0 = None, time.time()
    while victim is None and time.time() - t0 < 120:
        busy = [w for w, keys in client.processing().items() if keys]
        if busy:
            victim = busy[0]
        time.sleep(0.02)
    assert victim is not None, "no task ever started"
    os.kill(pids[victim], signal.SIGKILL)
    th.join(300)
    assert not errors, errors
    assert_same(result["ds"], reference)
    assert pids[victim] not in _worker_pids(client).values()  # the killed worker was replaced


def test_the_client_killed_mid_sweep_resumes_from_the_finished_regions(reference, tmp_path):
    """`egjax sweep --workers 2` killed (SIGKILL) after some tasks; the rerun computes only the
    missing tasks and the store equals the uninterrupted run."""
    Vs = [round(0.002 * i, 3) for i in range(12)]
    cfg_dict = config(tmp_path / "r.zarr", V=Vs, chunk=1)
    toml = tmp_path / "r.toml"
    toml.write_text(f'[scene]\nGv = 0.2\nRo = 2.0\nP = 0.0\nbeta = 0.5\n[grid]\nV = {Vs}\nm = [7, 8, 9]\n'
                    f'[output]\npath = "r.zarr"\n[solver]\nrtol = 1e-8\nchunk = 1\n')
    p = subprocess.Popen([sys.executable, "-m", "egjax.cli", "sweep", str(toml), "--workers", "2", "--no-progress"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    done_at_kill, t0 = 0, time.time()
    while time.time() - t0 < 240 and p.poll() is None:
        try:
            done_at_kill = int(np.asarray(zarr.open_group(str(tmp_path / "r.zarr"), mode="r")["task_done"][:]).sum())
        except Exception:  # the template is not written yet
            done_at_kill = 0
        if done_at_kill >= 1:
            break
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    missing = 12 - int(np.asarray(zarr.open_group(str(tmp_path / "r.zarr"), mode="r")["task_done"][:]).sum())
    assert done_at_kill >= 1 and missing >= 1, (done_at_kill, missing)
    ds = sweep(cfg_dict, progress=False)  # resume in process
    assert ds.attrs["tasks_run"] == missing
    full = sweep(config(tmp_path / "full.nc", V=Vs, chunk=1), progress=False)
    assert_same(ds, full)


def test_a_task_that_keeps_failing_is_reported_with_its_points_and_stays_missing(tmp_path, monkeypatch):
    """After its retries a failing task is named with its points and error; its region keeps the
    fill value and its done flag stays unset, so a rerun retries exactly it."""
    from egjax import _distributed

    real = _distributed.run_task
    calls = []

    def flaky(cfg_json, k, zarr_path=None):
        calls.append(k)
        if k == 1:
            raise RuntimeError("disk quota exceeded")
        return real(cfg_json, k, zarr_path)

    monkeypatch.setattr(_distributed, "run_task", flaky)
    cfg = config(tmp_path / "f.zarr")
    failed = r"task 1 \(points \[2, 3\]\): RuntimeError: disk quota"
    with pytest.raises(_distributed.SweepIncomplete, match=failed) as e:
        sweep(cfg, progress=False, retries=2)
    assert calls.count(1) == 3 and e.value.failures[0]["points"] == [2, 3]
    g = zarr.open_group(str(tmp_path / "f.zarr"), mode="r")
    assert list(g["task_done"][:]) == [1, 0]
    assert np.isnan(g["extreme_ratio"][2:4]).all() and (g["extreme_status"][2:4] == -1).all()
    monkeypatch.setattr(_distributed, "run_task", real)
    ds = sweep(cfg, progress=False)
    assert ds.attrs["tasks_run"] == 1 and int((ds["task_done"].values == 1).sum()) == 2
