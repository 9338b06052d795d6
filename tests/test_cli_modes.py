"""Command line (exit codes, JSON keys, one-line errors) and mode shapes (Eq. 60-62)."""

import json
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_cli
from scenes import SECTION_52

import egjax
from egjax import cli


def run(args):
    p = subprocess.run([sys.executable, "-m", "egjax.cli", *args], capture_output=True, text=True, timeout=600)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.parametrize(
    "args,name",
    [(["base", "--Ro", "1"], "--Ro"), (["base", "--Jm", "-3"], "--Jm"), (["base", "--beta", "-1"], "--beta"),
     (["base", "--gamma", "0"], "--gamma"), (["base", "--eta", "nan"], "--eta"), (["base", "--P", "abc"], "--P"),
     (["cgr", "--modes", "1-4"], "--modes"), (["cgr", "--V", "0.1,x"], "--V"), (["base", "--bogus", "1"], "bogus"),
     (["sensitivity", "--map", "--beta-grid", "0.1:0.2"], "--beta-grid"),
     (["sensitivity", "--map", "--Jm-grid", "5,-1"], "--Jm"),
     (["sensitivity", "--map", "--Jm", "inf"], "--Jm-grid"),
     (["cgr", "--gamma6", "0.1"], "--gamma6"), (["cgr", "--dielectric", "k6"], "--gamma6"),
     (["cgr", "--dielectric", "saturating", "--d-sat", "0"], "--d-sat"),
     (["cgr", "--dielectric", "saturating", "--d-sat", "1", "--alpha", "0.2"], "--alpha"),
     (["cgr", "--dielectric", "k6", "--gamma6", "0.1", "--convention", "paper"], "paper"),
     (["sensitivity", "--map", "--material", "mooney-rivlin", "--c2", "0.2"], "--map"),
     (["sensitivity", "--material", "ogden"], "--ogden")],
)
def test_bad_input_exits_2_with_one_line(args, name, capsys):
    """In process (the exit code and stderr of `python -m egjax.cli` are main's, tested below)."""
    try:
        rc = cli.main(args)
    except SystemExit as e:  # argparse's own errors
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2
    lines = [x for x in err.strip().splitlines() if x]
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in err


def test_dielectric_flags_reach_the_scene(capsys):
    """--dielectric k6 --gamma6 0 is the paper's coupling (same ratio to 1e-12); --gamma6 > 0 and the
    saturating dielectric change it; the numbers equal the API's."""
    common = ["cgr", "--modes", "8", "--Ro", "2", "--P", "0", "--V", "0.1", "--Gv", "0.2", "--beta", "0.4",
              "--json", "-q"]

    def ratio(*extra):
        assert cli.main([*common, *extra]) in (0, 1)
        return json.loads(capsys.readouterr().out)["results"][0]["modes"][0]["ratio"]

    paper, k0 = ratio(), ratio("--dielectric", "k6", "--gamma6", "0")
    k6, sat = ratio("--dielectric", "k6", "--gamma6", "0.3"), ratio("--dielectric", "saturating", "--d-sat", "0.5")
    assert abs(k0 - paper) <= 1e-12 * paper and abs(k6 - paper) > 1e-6 and abs(sat - paper) > 1e-6
    sc = egjax.Scene(Ro=2.0, P=0.0, V=0.1, Gv=0.2, material=egjax.Gent(20.0),
                     electric=egjax.SaturatingDielectric(0.4, 0.5))
    assert abs(float(egjax.critical_ratios(sc, [8]).critical.ratio[0, 0]) - sat) <= 1e-12 * sat


def test_bad_input_in_a_subprocess():
    rc, out, err = run(["base", "--Ro", "1"])
    assert rc == 2 and out == "" and err.strip().count("\n") == 0 and "--Ro" in err


def test_base_json(capsys):
    rc = cli.main(["base", "--gamma", "1.1", "--eta", "1.05", "--Ro", "1.4", "--P", "0.03", "--V", "0.05",
                   "--beta", "0.5", "--json", "--points", "5"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("lambda_i", "lambda_o", "Pbar", "Vbar", "status", "profile"):
        assert k in d
    assert d["status"] == "ok"
    prof = d["profile"]
    assert set(prof) >= {"R", "lambda", "tau_rr", "tau_tt", "D_R"}
    assert abs(prof["tau_rr"][0] + 0.03) < 1e-12 and abs(prof["tau_rr"][-1]) < 1e-10
    assert prof["R"][0] == 1.0 and abs(prof["R"][-1] - 1.4) < 1e-14


def test_base_prescribed_stretch_gives_the_voltage(capsys):
    rc = cli.main(["base", "--lambda-i", "1.15", "--P", "0.0", "--beta", "1", "--Jm", "inf", "--Ro", "1.3", "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    sc = egjax.make_scene(Ro=1.3, Jm=None, V=d["Vbar"], P=0.0, beta=1.0)
    st = egjax.base_state(sc)
    assert abs(float(st.lam_i) - 1.15) < 1e-9


def test_cgr_json_paper_value(capsys):
    rc = cli.main(["cgr", "--scene", "section52", "--modes", "3-5", "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    r = d["results"][0]
    assert r["V"] == 0.8 and [m["m"] for m in r["modes"]] == [3, 4, 5]
    assert r["extreme"]["m"] == 4 and abs(r["extreme"]["ratio"] - 0.57396) < 5e-6 and r["extreme"]["status"] == "ok"
    assert {"compile_s", "run_s", "riccati_solves"} <= set(d["stats"])
    # the result states its full scene, solver and version (the Section 5.2 scene, first row)
    assert d["scene"] == dict(Ro=1.1, P=-0.001, V=[0.8], Gv=0.5, material=dict(name="gent", Jm=20.0),
                              dielectric=dict(name="paper", alpha=0.0, beta=0.1), convention="paper")
    assert d["egjax_version"] == egjax.__version__ and d["solver"] == egjax.SolverSettings().to_dict()
    assert d["solver"]["rtol"] == 1e-10 and d["solver"]["root_rtol"] == 1e-10 / 10  # --rtol's help: min(rtol, 1e-9)/10


def test_mode_shape_at_critical_state():
    sc = egjax.make_scene(**SECTION_52)
    sol = egjax.critical_ratios(sc, jnp.array([4]))
    eta = float(sol.critical.eta[0, 0])
    ms = egjax.mode_shape(sc, eta, 4)
    assert float(ms.smallest_singular_value) < 1e-7  # (Z_o(r_i) - Z_i) is singular at the root
    U, V = np.asarray(ms.U), np.asarray(ms.V)
    assert np.all(np.isfinite(U)) and np.all(np.isfinite(V)) and abs(np.max(np.abs(U)) - 1) < 1e-12
    assert abs(float(ms.K_uv) - U[-1] / V[-1]) < 1e-12
    off = egjax.mode_shape(sc, eta * 1.02, 4)  # away from the root the matrix is regular
    assert float(off.smallest_singular_value) > 1e2 * float(ms.smallest_singular_value)


def _run_json(args, env=None):
    """A subcommand's JSON: in this process (`env` None) or in a fresh one with the variables `env`."""
    rc, out, err = run_cli(args, env, process=env is not None)
    assert rc == 0, err[-2000:]
    assert all(line.startswith("egjax: ") for line in err.splitlines() if line.strip())  # progress only
    return json.loads(out.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def cache_env(tmp_path_factory):
    import os

    return dict(os.environ, EGJAX_CACHE=str(tmp_path_factory.mktemp("cache")))


def test_cgr_in_a_second_process_loads_instead_of_compiling(cache_env):
    args = ["cgr", "--scene", "section52", "--modes", "3-5", "--json", "-q"]
    first = _run_json(args, cache_env)
    second = _run_json(args, cache_env)
    # the first process traced and compiled its kernels; the second traced nothing (the exported
    # kernels from disk) and compiled nothing (every executable from XLA's cache)
    assert first["stats"]["compiled_from"] == "traced" and second["stats"]["compiled_from"] == "disk"
    assert first["stats"]["xla_compiled"] == first["stats"]["executables"] >= 3
    assert second["stats"]["xla_compiled"] == 0 and second["stats"]["xla_loaded"] == second["stats"]["executables"]
    assert second["results"] == first["results"]


def test_success_paths_agree_with_the_api(tmp_path):
    """Every subcommand's JSON against the same computation through the Python API. The API runs
    first; the subcommands run in this process (`egjax.cli.main`), on the kernels the API built - a
    fresh process is `test_cgr_in_a_second_process_loads_instead_of_compiling`'s and
    `test_bad_input_in_a_subprocess`'s."""
    import xarray as xr

    env = None
    sc = egjax.make_scene(**SECTION_52)
    api_sens = egjax.sensitivity(4, Gv=0.5, V=0.8, P=-0.001, beta=0.1, Jm=20.0, Ro=1.1, convention="paper")
    from egjax._api import solve_points
    from egjax._report import PAPER_TABLE

    demo_api = {conv: solve_points([egjax.make_scene(Ro=1.1, P=-0.001, V=V, Gv=Gv, Jm=20.0, beta=0.1, convention=conv)
                                    for Gv, V, _, _ in PAPER_TABLE], [3, 4, 5, 6],
                                   search=egjax.GrowthSearch(rtol=1e-11),
                                   share=True)  # the demo's own kernels and batches (`_report`)
                for conv in ("paper", "consistent")}
    sol = egjax.critical_ratios(sc, [4, 5], [0.7, 0.8])
    st = egjax.base_state(egjax.make_scene(Ro=1.5, P=0.05, V=0.05, Jm=20.0, beta=0.1), 1.2, 1.1)
    # sensitivity
    d = _run_json(["sensitivity", "--scene", "section52", "--m", "4", "--json", "-q"], env)
    assert d["status"] == "ok" and abs(d["ratio"] - float(api_sens["ratio"])) < 1e-13
    # the record's solver: the Riccati tolerance and the root's, refined to min(rtol, 1e-9)/10
    assert d["solver"]["root_rtol"] == min(d["solver"]["rtol"], 1e-9) / 10 < d["solver"]["rtol"]
    for k, v in api_sens["grad"].items():
        assert abs(d["grad"][k] - float(v)) <= 1e-10 * max(1.0, abs(float(v))), k
    # demo (modes 3-6), both columns
    d = _run_json(["demo", "--modes", "3-6", "--json", "-q"], env)
    assert len(d["table"]) == 6
    for i, row in enumerate(d["table"]):
        assert (row["Gv"], row["V"]) == PAPER_TABLE[i][:2]
        for conv in ("paper", "consistent"):
            api = demo_api[conv]
            assert row[conv]["status"] == egjax.status_name(api["extreme_result"][i])
            if conv == "paper":
                assert row[conv]["status"] == "ok" and abs(row[conv]["ratio"] - float(api["extreme_ratio"][i])) < 1e-12
                assert row[conv]["m"] == int(api["extreme_m"][i])
    # the consistent column is its own model (docs/conventions.md): beyond pull-in at Vbar = 0.8
    assert d["table"][0]["consistent"]["status"] == "no_equilibrium"
    assert {r["consistent"]["status"] for r in d["table"]} == {"no_equilibrium", "no_bifurcation"}
    # sweep
    cfg = tmp_path / "s.toml"
    cfg.write_text('[scene]\nGv = 0.5\nP = -0.001\nbeta = 0.1\nJm = 20.0\nRo = 1.1\nconvention = "paper"\n'
                   '[grid]\nV = [0.7, 0.8]\nm = [4, 5]\n[output]\npath = "s.nc"\n')
    d = _run_json(["sweep", str(cfg), "--json", "--no-progress"], env)
    assert d["dims"] == {"V": 2, "m": 2} and d["points_ok"] == 4
    with xr.open_dataset(tmp_path / "s.nc", engine="h5netcdf") as ds:
        # other batches of points than the API's: the shared step size of a batch moves results at
        # the solver's tolerance, not bitwise (`TabulatedRiccati`)
        np.testing.assert_allclose(ds.ratio.values, np.asarray(sol.critical.ratio), rtol=1e-10)
    # base
    d = _run_json(["base", "--gamma", "1.2", "--eta", "1.1", "--Ro", "1.5", "--P", "0.05", "--V", "0.05", "--beta",
                   "0.1", "--json", "-q"], env)
    assert d["status"] == "ok" and abs(d["lambda_i"] - float(st.lam_i)) < 1e-13


def test_an_extreme_at_an_end_of_the_modes_is_said_to_be_one(capsys):
    """The default shell's extreme over modes 2-20 is at m = 8, inside the range; over 2-5 the
    largest ratio is m = 5's, the last mode searched: the JSON marks it `at_edge`, the text says it
    may lie beyond, and the ratio is indeed below the extreme over 2-20."""
    out = {}
    for modes in ("2-20", "2-5"):
        assert cli.main(["cgr", "--modes", modes, "--json", "-q"]) == 0
        out[modes] = json.loads(capsys.readouterr().out)["results"][0]["extreme"]
    wide, narrow = out["2-20"], out["2-5"]
    assert wide["m"] == 8 and not wide["at_edge"] and abs(wide["ratio"] - 0.41028) < 5e-6
    assert narrow["m"] == 5 and narrow["at_edge"] and abs(narrow["ratio"] - 0.40199) < 5e-6
    assert narrow["ratio"] < wide["ratio"]
    assert cli.main(["cgr", "--modes", "2-5", "-q"]) == 0
    text = capsys.readouterr().out
    assert "at m = 5 (m = 5 is an end of the modes searched" in text and "widen --modes" in text
    # m = 2 is the lowest mode there is: an extreme there is not at an open end
    from egjax._results import at_edge

    assert at_edge(2, [2, 3, 4]) is False and at_edge(3, [3, 4, 5]) and at_edge(5, [3, 4, 5])


def _read_csv(path):
    import csv

    lines = path.read_text().splitlines()
    comments = [ln for ln in lines if ln.startswith("# ")]
    return comments, list(csv.DictReader([ln for ln in lines if not ln.startswith("#")]))


@pytest.mark.parametrize("argv, rows_of", [
    (["cgr", "--modes", "7-8", "--V", "0,0.1"], lambda rec: [dict(V=r["V"], **m) for r in rec["results"]
                                                            for m in r["modes"]]),
    (["base", "--eta", "1.4", "--gamma", "3"], lambda rec: [dict(zip(rec["profile"], v, strict=True))
                                                          for v in zip(*rec["profile"].values(), strict=True)]),
], ids=["cgr", "base"])
def test_csv_holds_the_json_records_numbers_and_says_what_it_is(argv, rows_of, tmp_path, capsys):
    """`--csv FILE.csv`: one row per mode (cgr) or radius (base) whose fields are the JSON
    record's numbers to the last digit (empty where the JSON has null), under `# ` lines that
    state the version, the full scene, the solver and the growth; refused before computing when
    the path is not a .csv or exists."""
    import egjax

    out = tmp_path / "t.csv"
    assert cli.main([*argv, "--json", "-q", "--csv", str(out)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["csv"] == str(out)
    comments, rows = _read_csv(out)
    assert comments[0] == f"# egjax {egjax.__version__}: {rec['kind']}"
    assert comments[1] == f"# scene: {egjax.records.describe_record(rec['scene'])}"
    assert comments[2].startswith("# solver: ")
    want = rows_of(rec)
    assert len(rows) == len(want) > 1
    for got, exp in zip(rows, want, strict=True):
        for k, v in exp.items():
            if isinstance(v, float):
                assert float(got[k]) == v, (k, got[k], v)
            elif v is None:
                assert got[k] == "", k
            elif isinstance(v, (str, int)) and not isinstance(v, bool):
                assert got[k] == str(v), k
    if rec["kind"] == "base":
        assert "gamma = 3.0" in comments[3] and "eta = 1.4" in comments[3]
    assert cli.main([*argv, "--csv", str(out)]) == 2 and "--csv" in capsys.readouterr().err  # exists
    assert cli.main([*argv, "--csv", str(tmp_path / "t.txt")]) == 2 and ".csv" in capsys.readouterr().err
