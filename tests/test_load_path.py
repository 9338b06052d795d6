"""Critical loads along V and P at fixed growth (`egjax.critical_loads`): the classical limit of
external-pressure buckling, an independent root finder on another formulation, the growth path
inverted along V and P, roots past pull-in, the statuses and refusals, and the derivative."""

import json
import pathlib
import re

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_cli
from scipy.optimize import brentq

import egjax
from egjax._kinematics import path_gamma


def _mechanical(Ro):
    return egjax.make_scene(Ro=Ro, V=0.0, Jm=None)  # neo-Hookean, no field


def _roots(path):
    return {r["m"]: r for r in path.results}


def test_external_pressure_buckling_tends_to_the_classical_thin_shell_value():
    """For a thin incompressible shell the critical external pressure is 4 mu (h/R)^2 (h the
    thickness, R the mid-surface radius; 2 E/sqrt(3 (1 - nu^2)) (h/R)^2 with E = 3 mu, nu = 1/2):
    the minimum over modes of the first critical Pbar tends to it with an error of first order
    in h/R (halving h/R halves it), and the first event along the path is that mode's wrinkling."""
    err = []
    page = (pathlib.Path(__file__).resolve().parent.parent / "docs" / "load-paths.md").read_text()
    for Ro in (1.04, 1.02):
        h, R = Ro - 1.0, (1.0 + Ro) / 2.0
        classical = 4.0 * (h / R) ** 2
        path = egjax.critical_loads(_mechanical(Ro), "P", range(2, 31), load_max=-3.0 * classical)
        ok = [r for r in path.results if r["status"] == "ok"]
        best = max(ok, key=lambda r: r["load"])  # the least negative: the first along the path
        assert path.first["kind"] == "wrinkling" and path.first["m"] == best["m"]
        assert 2 < best["m"] < 30  # an interior minimum over the modes
        assert best["load"] < 0 and best["lam_i"] < 1.0  # compressed
        err.append(-best["load"] / classical - 1.0)
        # the docs page's table (docs/load-paths.md) to its printed digits
        row = re.search(rf"^\s*\| {Ro:g} \| ([\d.]+) \| (\d+) \| ([-\d.]+) \| ([\d.]+) \|$", page, re.M)
        assert row, f"docs/load-paths.md has no row for Ro = {Ro:g}"
        assert [float(x) for x in row.groups()] == pytest.approx([h / R, best["m"], best["load"], 1.0 + err[-1]],
                                                                  abs=6e-6)
        assert path.end["reason"] == "range_end" and path.end["load"] == pytest.approx(-3.0 * classical, rel=1e-12)
    assert 0 < err[1] < err[0] < 0.1
    assert err[1] / err[0] == pytest.approx(0.5, abs=0.08)
    # Mooney-Rivlin (the same shear modulus): the same classical limit, to the same order
    h, R = 0.02, 1.01
    sc = egjax.make_scene(Ro=1.02, V=0.0, material="mooney-rivlin", c2=0.2, Jm=None)
    mr = egjax.critical_loads(sc, "P", range(2, 31), load_max=-3.0 * 4.0 * (h / R) ** 2)
    assert mr.first["kind"] == "wrinkling" and 0 < -mr.first["load"] / (4.0 * (h / R) ** 2) - 1.0 < 2 * err[1]


def test_thick_shell_roots_agree_with_an_independent_route_and_the_inner_start_fails():
    """Ro = 2 under external pressure: each root is a sign change of another formulation's
    residual (`OuterOrthonormal`, homogeneous coordinates) found by SciPy's brentq on the same
    path (`load_at`) to 1e-9 in lambda_i and the load; the inner-start Riccati equation blows up
    in the high modes there (the atlas' regime), where the default answers."""
    sc = _mechanical(2.0)
    modes = [2, 4, 8]
    path = egjax.critical_loads(sc, "P", modes, load_max=-5.0)
    meth = egjax.OuterOrthonormal()
    m = jnp.asarray(modes, jnp.float64)

    @jax.jit
    def residual(lam):
        P, st = egjax.load_at(sc, "P", lam)
        return meth.residual(eqx.tree_at(lambda s: s.P, sc, P), st, m).value

    for j, mm in enumerate(modes):
        r = _roots(path)[mm]
        assert r["status"] == "ok" and r["folds_before"] == 0
        lam = brentq(lambda x, j=j: float(residual(x)[j]), r["lam_i"] * (1 - 1e-4), r["lam_i"] * (1 + 1e-4),
                     xtol=1e-15, rtol=1e-15)
        assert lam == pytest.approx(r["lam_i"], rel=1e-9)
        assert float(egjax.load_at(sc, "P", lam)[0]) == pytest.approx(r["load"], rel=1e-8)
        assert float(egjax.pressure_voltage(sc, r["lam_i"], 1.0, 1.0)) == pytest.approx(r["load"], rel=1e-12)
    inner = _roots(egjax.critical_loads(sc, "P", [5, 6, 8], load_max=-5.0, method=egjax.InnerRiccati()))
    assert inner[5]["status"] == "ok" and inner[5]["load"] == pytest.approx(
        _roots(egjax.critical_loads(sc, "P", [5], load_max=-5.0))[5]["load"], rel=1e-9)
    for mm in (6, 8):  # docs/load-paths.md: "blows up in the modes above 5"
        assert inner[mm]["status"] == "riccati_blowup" and inner[mm]["load"] is None


@pytest.fixture(scope="module")
def grown():
    """The default scene's critical growth of modes 4 and 8 at Vbar = 0.1 and at Pbar = 0.05."""
    sc = egjax.DEFAULT_SCENE.scene()
    out = {}
    for P in (0.0, 0.05):
        s = eqx.tree_at(lambda q: q.P, sc, P)
        c = egjax.critical_ratios(s, [4, 8]).critical
        assert np.all(np.asarray(c.result) == 0)
        out[P] = (s, np.asarray(c.gamma[0]), np.asarray(c.eta[0]), np.asarray(c.lam_i[0]))
    return out


def test_the_voltage_path_inverts_the_growth_path(grown):
    """At the critical growth of mode m at Vbar = 0.1 (the growth search), the voltage path from
    V = 0 at that fixed growth meets mode m's first root at Vbar = 0.1: the same state found by
    two searches along different paths (load to 1e-8, lambda_i to 1e-9)."""
    s, gam, eta, lam = grown[0.0]
    s0 = eqx.tree_at(lambda q: q.V, s, 0.0)
    for j, m in enumerate((4, 8)):
        r = _roots(egjax.critical_loads(s0, "V", [m], gamma=gam[j], eta=eta[j], check_start=False))[m]
        assert r["status"] == "ok"
        assert r["load"] == pytest.approx(0.1, rel=1e-8)
        assert r["lam_i"] == pytest.approx(lam[j], rel=1e-9)


def test_the_pressure_path_inverts_the_growth_path(grown):
    """The same along P: the critical growth at Pbar = 0.05 (Vbar = 0.1) is met along the pressure
    path from P = 0 at Pbar = 0.05."""
    s, gam, eta, lam = grown[0.05]
    for j, m in enumerate((4, 8)):
        r = _roots(egjax.critical_loads(s, "P", [m], gamma=gam[j], eta=eta[j], load_max=0.5, check_start=False))[m]
        assert r["status"] == "ok"
        assert r["load"] == pytest.approx(0.05, rel=1e-8)
        assert r["lam_i"] == pytest.approx(lam[j], rel=1e-9)


def test_roots_past_pull_in_are_roots_and_state_their_side_of_each_fold():
    """The default scene's shell, ungrown, charged from V = 0 (a thick dielectric balloon): the
    trace passes the pull-in fold and the snap-back, and modes wrinkle on every branch (m = 2 just
    before pull-in, m = 3 on the unstable branch, m = 6 beyond the snap-back). Each root is a root
    of `OuterOrthonormal` on the same path (brentq, 1e-9); its `side` and `folds_before` agree with
    the folds' lambda_i; events are in order along the path and the first is named."""
    sc = egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=0.0)
    gam = eta = 1.0
    modes = [2, 3, 6]
    path = egjax.critical_loads(sc, "V", modes)
    assert len(path.folds) == 2 and path.folds[0]["load"] > path.folds[1]["load"]  # pull-in, then snap-back
    meth = egjax.OuterOrthonormal()
    m = jnp.asarray(modes, jnp.float64)

    @jax.jit
    def residual(lam):
        V, st = egjax.load_at(sc, "V", lam, gam, eta)
        return meth.residual(eqx.tree_at(lambda s: s.V, sc, V), st, m).value

    for j, mm in enumerate(modes):
        r = _roots(path)[mm]
        assert r["status"] == "ok"
        lam = brentq(lambda x, j=j: float(residual(x)[j]), r["lam_i"] * (1 - 1e-5), r["lam_i"] * (1 + 1e-5),
                     xtol=1e-15, rtol=1e-15)
        assert lam == pytest.approx(r["lam_i"], rel=1e-9)
        assert r["side"] == ["after" if r["lam_i"] > f["lam_i"] else "before" for f in path.folds]
        assert r["folds_before"] == r["side"].count("after")
    assert [_roots(path)[mm]["folds_before"] for mm in modes] == [0, 1, 2]
    assert all(r["past_at_start"] is False for r in path.results)  # the ungrown shell starts stable
    lams = [e["lam_i"] for e in path.events]
    assert lams == sorted(lams) and path.first == path.events[0]
    assert path.events[-1]["kind"] == "gent_locking"
    assert {e["m"] for e in path.events if e["kind"] == "wrinkling"} == set(modes)


def test_a_path_that_starts_past_a_critical_growth_says_so(grown):
    """Grown to eta = 1.7 on its growth path at V = 0, the default shell is past the critical growth
    of modes 4 and 8 (the growth search at V = 0: 1.65, 1.56) and not of mode 3 (1.80): the
    voltage path from there starts wrinkled in those modes, and each mode says so."""
    sc = egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=0.0)
    eta = 1.7
    c = egjax.critical_ratios(sc, [3, 4, 8]).critical
    expect = [bool(float(c.eta[0, j]) < eta) for j in range(3)]
    assert expect == [False, True, True]
    path = egjax.critical_loads(sc, "V", [3, 4, 8], gamma=float(path_gamma(sc, eta)), eta=eta)
    assert [r["past_at_start"] for r in path.results] == expect
    assert path.stats["start"]["past"] == [4, 8]
    off = egjax.critical_loads(sc, "V", [3], gamma=1.0, eta=1.2)  # growth off the scene's path: not checked
    assert off.results[0]["past_at_start"] is None and off.stats["start"]["checked"] is False
    unasked = egjax.critical_loads(sc, "V", [4], gamma=float(path_gamma(sc, eta)), eta=eta, check_start=False)
    assert unasked.results[0]["past_at_start"] is None and unasked.stats["start"]["checked"] is False


def test_statuses_at_the_end_of_the_range_and_without_equilibrium():
    """Roots beyond the range are not reported (`no_bifurcation` with the end at load_max), and a
    path whose trace does not start is `no_equilibrium` in every mode."""
    sc = _mechanical(1.04)
    h, R = 0.04, 1.02
    near = egjax.critical_loads(sc, "P", [8, 12], load_max=-0.5 * 4.0 * (h / R) ** 2)
    assert [r["status"] for r in near.results] == ["no_bifurcation", "no_bifurcation"]
    assert near.first["kind"] == "end" and near.end["reason"] == "range_end"
    far = egjax.critical_loads(sc, "P", [8, 12], load_max=-3.0 * 4.0 * (h / R) ** 2)
    assert all(r["status"] == "ok" for r in far.results)
    # inflation of the neo-Hookean shell: past its pressure maximum to the stretch bound, met exactly
    up = egjax.critical_loads(sc, "P", [8, 12], stretch_max=3.0)
    assert up.end["reason"] == "stretch_bound" and up.end["lam_i"] == 3.0
    assert up.end["load"] == pytest.approx(float(egjax.pressure_voltage(sc, 3.0, 1.0, 1.0)), rel=1e-12)
    assert [e["kind"] for e in up.events] == ["fold", "end"] and up.first["kind"] == "fold"
    assert [r["status"] for r in up.results] == ["no_bifurcation", "no_bifurcation"]


def test_refusals():
    sc = _mechanical(1.1)
    with pytest.raises(ValueError, match="electric coupling"):
        egjax.critical_loads(sc, "V", [4])
    with pytest.raises(ValueError, match="along must be one of"):
        egjax.critical_loads(sc, "x", [4])
    with pytest.raises(ValueError, match="load_max along P"):
        egjax.critical_loads(sc, "P", [4], load_max=0.0)
    rc, out, err = run_cli(["critical", "--along", "V", "--V", "0.2"])
    assert rc == 2 and "--V does not apply with --along V" in err and "Traceback" not in err
    rc, out, err = run_cli(["critical", "--along", "P", "--max", "0"])
    assert rc == 2 and "--max must be" in err
    rc, out, err = run_cli(["critical", "--along", "V", "--max", "-1"])
    assert rc == 2 and "--max must be" in err


def test_cli_json_states_modes_events_and_first(tmp_path):
    """`egjax critical --along P --json --plot`: per mode m, status, load, lam_i, lam_o; the ordered
    events with kind, load, lam_i (m for wrinkling); the first; the same numbers as the API; the
    picture draws those loads per mode and the roots on the traced branch (its `.png.json`)."""
    png = tmp_path / "critical.png"
    argv = ["critical", "--along", "P", "--Ro", "1.04", "--material", "neo-hookean", "--V", "0", "--max", "-0.02",
            "--modes", "6-9", "--json", "-q", "--plot", str(png)]
    rc, out, err = run_cli(argv)
    assert rc == 0, err
    rec = json.loads(out)
    assert rec["kind"] == "critical" and rec["along"] == "P" and rec["scene"]["P"] == "traced"
    api = egjax.critical_loads(_mechanical(1.04), "P", range(6, 10), load_max=-0.02)
    for a, b in zip(rec["modes"], api.results, strict=True):
        assert {"m", "status", "load", "lam_i", "lam_o"} <= set(a)
        assert a["m"] == b["m"] and a["status"] == b["status"] == "ok"
        assert a["load"] == pytest.approx(b["load"], rel=1e-12) and a["lam_i"] == pytest.approx(b["lam_i"], rel=1e-12)
    assert [e["kind"] for e in rec["events"]][-1] == "end"
    assert all({"kind", "load", "lam_i"} <= set(e) for e in rec["events"])
    assert all("m" in e for e in rec["events"] if e["kind"] == "wrinkling")
    assert rec["first"] == rec["events"][0] and rec["first"]["kind"] == "wrinkling"
    drawn = json.loads((tmp_path / "critical.png.json").read_text())["panels"]
    per_mode, first = drawn[0]["lines"][:2]
    assert per_mode["x"] == [6, 7, 8, 9] and per_mode["y"] == pytest.approx([r["load"] for r in api.results], rel=1e-12)
    assert first["x"] == [rec["first"]["m"]]
    branch, folds, roots = drawn[1]["lines"]
    assert roots["y"] == pytest.approx([r["load"] for r in api.results], rel=1e-12) and folds["x"] == []
    assert branch["x"][0] == pytest.approx(1.0, abs=1e-12) and min(branch["y"]) == pytest.approx(-0.02, rel=1e-12)


def test_growth_along_the_load_path_api_is_the_growth_search():
    """`along="growth"` is the growth search: the same critical eta (the load) and ratio per mode."""
    sc = egjax.DEFAULT_SCENE.scene()
    path = egjax.critical_loads(sc, "growth", [4, 8])
    c = egjax.critical_ratios(sc, [4, 8]).critical
    for j, r in enumerate(path.results):
        assert r["load"] == pytest.approx(float(c.eta[0, j]), rel=1e-12)
        assert r["ratio"] == pytest.approx(float(c.ratio[0, j]), rel=1e-12)
    assert path.first["kind"] == "wrinkling" and path.first["load"] == min(r["load"] for r in path.results)


def test_derivative_of_a_critical_pressure_matches_finite_differences(grown):
    """d Pcr / d theta by the implicit function theorem at the root (forward and reverse mode)
    against central differences of the search, for J_m and beta of the default shell grown to
    mode 4's critical growth at Pbar = 0.05 (its critical pressure along P is 0.05)."""
    s, gam, eta, _ = grown[0.05]
    kw = dict(gamma=float(gam[0]), eta=float(eta[0]), load_max=0.5)

    def f(Jm, beta):
        return egjax.critical_load(eqx.tree_at(lambda q: (q.material.Jm, q.electric.beta), s, (Jm, beta)), 4, "P",
                                   **kw)[0]

    x = (jnp.asarray(20.0), jnp.asarray(0.5))
    assert float(f(*x)) == pytest.approx(0.05, rel=1e-8)
    g = jax.grad(f, argnums=(0, 1))(*x)
    jf = jax.jacfwd(f, argnums=(0, 1))(*x)
    h = (20.0 * 1e-5, 0.5 * 1e-5)
    fd = ((f(20.0 + h[0], 0.5) - f(20.0 - h[0], 0.5)) / (2 * h[0]),
          (f(20.0, 0.5 + h[1]) - f(20.0, 0.5 - h[1])) / (2 * h[1]))
    for a, b, c in zip(g, jf, fd, strict=True):
        assert float(a) == pytest.approx(float(c), rel=1e-5)
        assert float(b) == pytest.approx(float(a), rel=1e-12)


def test_first_events_map_along_a_load_path():
    """`first_events(..., along="P")`: per (eta, Ro) the first event of `critical_loads` there, as an
    index into EVENTS, with its load and mode; the end of the range is `nothing`."""
    sc = _mechanical(1.04)
    ev = egjax.first_events(sc, range(6, 14), along="P", eta=[1.0], Ro=[1.02, 1.04], load_max=-0.004)
    assert ev["event"].shape == (1, 2) and ev["along"] == "P"
    for j, Ro in enumerate((1.02, 1.04)):
        path = egjax.critical_loads(_mechanical(Ro), "P", range(6, 14), load_max=-0.004)
        kind = {"wrinkling": "wrinkling", "end": "nothing"}[path.first["kind"]]
        assert egjax.EVENTS[ev["event"][0, j]] == kind
        assert ev["load"][0, j] == pytest.approx(path.first["load"], rel=1e-12)
        assert ev["m_cr"][0, j] == path.first.get("m", -1)
    assert [egjax.EVENTS[k] for k in ev["event"][0]] == ["wrinkling", "nothing"]  # Ro = 1.04 buckles beyond -0.004


def test_sweep_along_a_load_path(tmp_path):
    """A sweep config with `[path] along = "P"`: the store holds each point's `critical_loads`
    (load, lambda_i, status per mode; the first event per point), says which path in its config,
    and the path's keys are checked before computing."""
    from egjax._sweep.config import ConfigError, load_sweep_config

    cfg = {"scene": dict(V=0.0, Jm=float("inf")), "grid": dict(Ro=[1.02, 1.04], m=[6, 8, 10, 12]),
           "path": dict(along="P", load_max=-0.004), "solver": dict(chunk=2),
           "output": dict(path=str(tmp_path / "ext.nc"))}
    ds = egjax.sweep(cfg, progress=False)
    assert set(ds.data_vars) == {"critical_load", "lambda_i", "lambda_o", "status", "folds_before", "first_load",
                                 "first_m", "first_event", "first_m_at_edge"}
    assert json.loads(ds.attrs["config"])["path"] == {"along": "P", "load_max": -0.004}
    from egjax import plot

    plot.sweep_figure(ds, str(tmp_path / "sweep.png"))
    drawn = json.loads((tmp_path / "sweep.png.json").read_text())["panels"]
    first_loads = [float(v) for v in ds.first_load.values]
    assert drawn[0]["lines"][0]["y"] == pytest.approx(first_loads, rel=1e-12)
    for Ro in (1.02, 1.04):
        path = egjax.critical_loads(_mechanical(Ro), "P", [6, 8, 10, 12], load_max=-0.004)
        e = ds.sel(Ro=Ro)
        for j, r in enumerate(path.results):
            assert egjax.status_name(int(e.status[j])) == r["status"]
            if r["load"] is not None:
                assert float(e.critical_load[j]) == pytest.approx(r["load"], rel=1e-12)
                assert float(e.lambda_i[j]) == pytest.approx(r["lam_i"], rel=1e-12)
        assert egjax.EVENTS[int(e.first_event)] == {"wrinkling": "wrinkling", "end": "nothing"}[path.first["kind"]]
        assert float(e.first_load) == pytest.approx(path.first["load"], rel=1e-12)
        first_m = path.first.get("m")  # an end of the modes searched (12; 6, the lowest above 2) is flagged
        assert int(e.first_m_at_edge) == int(first_m is not None and first_m in (6, 12))
    for bad, msg in ((dict(grid=dict(P=[0.1], m=[4])), "grid.P cannot be swept along P"),
                     (dict(path=dict(along="P", load_max=0.0)), "path.load_max must be"),
                     (dict(path=dict(along="V", load_max=-1.0)), "path.load_max must be a voltage > 0"),
                     (dict(path=dict(along="growth", eta=2.0)), "path.eta applies along V or P only"),
                     (dict(path=dict(along="x")), "path.along must be"),
                     (dict(executor=dict(workers=2)), "runs in process")):
        with pytest.raises(ConfigError, match=msg):
            load_sweep_config({**cfg, **bad, "path": {**cfg["path"], **bad.get("path", {})}} if "path" in bad
                              else {**cfg, **bad})
