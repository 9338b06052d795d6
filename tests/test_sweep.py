"""Sweeps: config validation, equality with direct API calls, sharding over two (simulated) CPU
devices (conftest sets --xla_force_host_platform_device_count=2), and resume after an interruption."""

import os
import subprocess
import sys

import jax
import numpy as np
import pytest
import xarray as xr

import egjax
from egjax._settings import SolverSettings
from egjax._sweep import ConfigError
from egjax._sweep.points import plan_chunks, point_scene, structure

CFG = dict(
    scene=dict(Gv=0.5, P=-0.001, beta=0.1, Jm=20.0, Ro=1.1, convention="paper"),
    grid=dict(V=[0.6, 0.7, 0.8, 0.9], m=[3, 4, 5]),
    solver=dict(chunk=2),
)


def _cfg(tmp_path, name):
    return dict(CFG, output=dict(path=str(tmp_path / name)))


@pytest.mark.parametrize(
    "patch,key",
    [
        (dict(scene=dict(Gv=0.5, bogus=1.0)), "scene.bogus"),
        (dict(scene=dict(Gv="0.5")), "scene.Gv"),
        (dict(scene=dict(Ro=1.0)), "scene.Ro"),
        (dict(scene=dict(convention="published")), "scene.convention"),
        (dict(grid=dict(V=[0.1, -0.2], m=[2])), "grid.V"),
        (dict(grid=dict(V=[0.1])), "grid.m"),
        (dict(grid=dict(V=[0.1], m=[1, 2])), "grid.m"),
        (dict(grid=dict(Jm=5.0, m=[2])), "grid.Jm"),
        (dict(output=dict(path="x.csv")), "output.path"),
        (dict(solver=dict(rtol=0.1)), "solver.rtol"),
        (dict(solver=dict(method="euler")), "solver.method"),
        (dict(extra=dict(a=1)), "[extra]"),
    ],
)
def test_bad_config_is_refused_naming_the_key(tmp_path, patch, key):
    cfg = dict(_cfg(tmp_path, "x.nc"))
    cfg.update(patch)
    with pytest.raises(ConfigError) as e:
        egjax.load_sweep_config(cfg)
    assert key in str(e.value)


def test_cli_refuses_bad_config_with_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[scene]\nGv = 0.5\nJm = -1\n[grid]\nm = [2]\n[output]\npath = "o.nc"\n')
    p = subprocess.run([sys.executable, "-m", "egjax.cli", "sweep", str(f)], capture_output=True, text=True)
    lines = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "scene.Jm" in lines[0] and "Traceback" not in p.stderr
    assert not (tmp_path / "o.nc").exists()


def test_structure_groups_and_parameter_placement():
    """Points are grouped by what their scene needs at compile time (its tree structure and leaf
    shapes); every number lands in the right leaf of the scene the registry builds."""
    p = dict(Gv=0.3, P=0.01, V=0.0, beta=0.2, alpha=0.1, Jm=float("inf"), Ro=2.0, convention="consistent")
    nh = point_scene(p)
    assert isinstance(nh.material, egjax.NeoHookean) and nh.electric is None
    el = point_scene(dict(p, V=0.1, Jm=5.0, convention="paper"))
    assert (float(el.Gv), float(el.P), float(el.V), float(el.electric.beta), float(el.electric.alpha),
            float(el.material.Jm), float(el.Ro)) == (0.3, 0.01, 0.1, 0.2, 0.1, 5.0, 2.0)
    assert isinstance(el.convention, egjax.Paper) and isinstance(el.material, egjax.Gent)
    mr = (("c2", 0.2), ("name", "mooney-rivlin"))  # a [material] table's spec
    k6 = (("gamma6", 0.3), ("name", "k6"))  # and a [dielectric] table's
    assert float(point_scene(dict(p, material=mr)).material.c2) == 0.2
    sc = point_scene(dict(p, V=0.1, dielectric=k6))
    assert type(sc.electric).__name__ == "ElectricK6" and float(sc.electric.gamma6) == 0.3
    mr3 = (("c2", 0.3), ("name", "mooney-rivlin"))
    scenes = [point_scene(q) for q in (p, dict(p, V=0.1), dict(p, Gv=0.4), dict(p, V=0.1, Jm=5.0),
                                       dict(p, material=mr), dict(p, material=mr3))]
    keys = [structure(sc) for sc in scenes]
    # V = 0 and V > 0, neo-Hookean and Gent, Mooney-Rivlin: four structures; values never split a group
    assert keys[0] == keys[2] and keys[4] == keys[5] and len(set(keys)) == 4
    assert [(g, idx) for g, _, idx in plan_chunks(scenes, 8)] == [(0, [0, 2]), (1, [1]), (2, [3]), (3, [4, 5])]


def test_sweep_sharded_equals_single_device_and_direct_calls(tmp_path):
    assert len(jax.devices()) == 2
    two = egjax.sweep(_cfg(tmp_path, "two.nc"), progress=False)
    one = egjax.sweep(_cfg(tmp_path, "one.nc"), progress=False, devices=jax.devices()[:1])
    assert two.ratio.dims == ("V", "m") and two.extreme_ratio.dims == ("V",)
    for v in ("ratio", "eta", "gamma", "lambda_i", "lambda_o", "extreme_ratio", "gap"):
        # other point batches (sharded over two devices): the shared step size of a batch moves
        # results at the solver's tolerance, not bitwise (`TabulatedRiccati`)
        np.testing.assert_allclose(two[v].values, one[v].values, rtol=1e-10, atol=1e-11)  # gap: a difference
    for v in ("status", "m_cr", "extreme_status"):
        np.testing.assert_array_equal(two[v].values, one[v].values)
    assert np.all(two.status.values == 0)
    for V in (0.6, 0.9):  # sampled points against the public API
        sc = egjax.make_scene(**dict(CFG["scene"], V=V))
        sol = egjax.critical_ratios(sc, [3, 4, 5])
        np.testing.assert_allclose(two.ratio.sel(V=V).values, np.asarray(sol.critical.ratio[0]), rtol=1e-10)
        np.testing.assert_allclose(two.lambda_i.sel(V=V).values, np.asarray(sol.critical.lam_i[0]), rtol=1e-10)
        assert int(two.m_cr.sel(V=V)) == int(sol.extreme.m[0])
    assert "config" in two.attrs and "egjax_version" in two.attrs
    # the store names the table its points were solved with: 17 nodes for this thin shell (Ro = 1.1)
    chosen = SolverSettings().impedance_method  # the method [solver]'s defaults choose for some scenes
    assert two.attrs["method"] == repr(chosen([sc])) != repr(chosen([egjax.make_scene(Ro=2.0)]))
    assert "nodes=" not in two.attrs["method"]  # the default table size, 17


def test_interrupted_sweep_resumes_to_an_identical_store(tmp_path):
    cfg = _cfg(tmp_path, "r.nc")
    ref = egjax.sweep(_cfg(tmp_path, "ref.nc"), progress=False)

    def stop(done, total):
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        egjax.sweep(cfg, progress=False, on_chunk=stop)
    assert not os.path.exists(cfg["output"]["path"])  # never half written
    parts = os.listdir(cfg["output"]["path"] + ".parts")
    assert sorted(p for p in parts if p.endswith(".npz")) == ["g0_c0.npz"]
    calls = []
    res = egjax.sweep(cfg, progress=False, on_chunk=lambda d, t: calls.append(d))
    assert calls == [2]  # only the missing chunk was computed
    assert (res.attrs["parts_reused"], res.attrs["parts"], ref.attrs["parts_reused"]) == (1, 2, 0)  # and says so
    from egjax import records

    rec = records.sweep_record(res, cfg["output"]["path"], "r.toml", already_complete=False, devices=1, seconds=1.0)
    assert f"resumed: 1 of 2 parts reused from {cfg['output']['path']}.parts" in records.render(rec)
    with xr.open_dataset(cfg["output"]["path"], engine="h5netcdf") as a:
        assert "parts_reused" not in a.attrs  # this run's, not the store's
    assert not os.path.exists(cfg["output"]["path"] + ".parts")
    with xr.open_dataset(cfg["output"]["path"], engine="h5netcdf") as a:
        for v in ref.data_vars:
            np.testing.assert_array_equal(a[v].values, ref[v].values)
    # a different configuration at the same path is refused, not silently mixed
    other = dict(cfg, scene=dict(CFG["scene"], beta=0.2))
    with pytest.raises(ConfigError, match="different sweep"):
        egjax.sweep(other, progress=False)
    np.testing.assert_array_equal(res.ratio.values, ref.ratio.values)


def test_labels_with_unsorted_modes_and_several_structures(tmp_path):
    """grid.m in the config's order [5, 3, 4]; a grid that spans four program structures (V = 0
    is mechanical, V > 0 electric; Gent and neo-Hookean): every stored value, looked up by its
    labels, equals a single-point `critical_ratios` call for that mode."""
    cfg = dict(scene=dict(Gv=0.2, P=-0.001, beta=0.5, Ro=2.0, convention="consistent"),
               grid=dict(V=[0.0, 0.05], Jm=[20.0, "inf"], m=[5, 3, 4]),
               solver=dict(chunk=1), output=dict(path=str(tmp_path / "labels.nc")))
    ds = egjax.sweep(cfg, progress=False)
    assert ds.ratio.dims == ("V", "Jm", "m")
    for V in (0.0, 0.05):
        for Jm in (20.0, float("inf")):
            sc = egjax.make_scene(Ro=2.0, P=-0.001, V=V, Gv=0.2, Jm=None if Jm == float("inf") else Jm, beta=0.5,
                                  electric=None)  # by the voltage, as the sweep builds its points
            assert (sc.electric is None) == (V == 0.0)
            for m in (5, 3, 4):
                one = egjax.critical_ratios(sc, [m])
                pt = ds.sel(V=V, Jm=Jm, m=m)
                assert int(pt.status) == int(one.critical.result[0, 0]) == 0
                # (a sweep point's modes share their Riccati solves: agreement to the solver's tolerance)
                np.testing.assert_allclose(float(pt.ratio), float(one.critical.ratio[0, 0]), rtol=1e-10)
                np.testing.assert_allclose(float(pt.lambda_o), float(one.critical.lam_o[0, 0]), rtol=1e-10)
            ext = egjax.critical_ratios(sc, [3, 4, 5]).extreme
            assert int(ds.m_cr.sel(V=V, Jm=Jm)) == int(ext.m[0])
            np.testing.assert_allclose(float(ds.extreme_ratio.sel(V=V, Jm=Jm)), float(ext.ratio[0]), rtol=1e-12)
    # the table the points were solved with (65 nodes for Ro = 2), not the default one (17)
    assert ds.attrs["method"] == repr(SolverSettings().impedance_method([sc])) and "nodes=65" in ds.attrs["method"]
    # m_cr at an end of the modes searched (5, the highest; 3, the lowest above 2) is flagged, and said
    m_cr = ds.m_cr.values
    np.testing.assert_array_equal(ds.m_cr_at_edge.values, ((m_cr == 5) | (m_cr == 3)).astype(np.int8))
    assert ds.m_cr_at_edge.values.sum() >= 1 and ds.m_cr_at_edge.attrs["long_name"].startswith("1 where m_cr is an end")
    from egjax import records

    rec = records.sweep_record(ds, str(tmp_path / "labels.nc"), "labels.toml", already_complete=False, devices=1,
                               workers=2, export=str(tmp_path / "labels_export.nc"), seconds=1.0)
    text = " ".join(records.render(rec).split())
    assert rec["extreme_at_edge"] == int(ds.m_cr_at_edge.values.sum())
    assert f"{rec['extreme_at_edge']} point(s) with m_cr at an end of the modes searched" in text
    assert "s on 2 worker process(es)" in text and f"exported {tmp_path / 'labels_export.nc'}" in text


def test_changed_solver_at_an_existing_path_is_refused(tmp_path):
    cfg = _cfg(tmp_path, "s.nc")
    cfg["grid"] = dict(V=[0.8], m=[4])
    egjax.sweep(cfg, progress=False)
    other = dict(cfg, solver=dict(chunk=2, method="lambda_riccati"))
    with pytest.raises(ConfigError, match="different sweep"):
        egjax.sweep(other, progress=False)
    with pytest.raises(ConfigError, match="different sweep"):
        egjax.sweep(dict(cfg, solver=dict(chunk=2, rtol=1e-9)), progress=False)


def test_a_store_of_another_egjax_version_is_not_taken_as_this_one_s(tmp_path, monkeypatch):
    """The same config under another egjax version is another sweep (its numbers may differ): the
    store of the first is refused, not resumed or reused."""
    cfg = _cfg(tmp_path, "v.nc")
    cfg["grid"] = dict(V=[0.8], m=[4])
    egjax.sweep(cfg, progress=False)
    monkeypatch.setattr(egjax, "__version__", egjax.__version__ + ".post1")
    with pytest.raises(ConfigError, match="different sweep"):
        egjax.sweep(cfg, progress=False)
