"""Fault and exit paths: a sweep task retried exactly `retries` times, and the exit code of every
subcommand when some point fails and when all succeed.

Exit codes (README, "Command line"): 0 success; 2 bad input (`test_cli_modes.py`); 1 when the
computation did not answer - `base` and `sensitivity` at a non-ok status, `sensitivity --map`
with a point not ok, `cgr` when an extreme is a method failure, `sweep` with tasks that failed
after their retries. Physics outcomes (no_bifurcation, no_equilibrium, gent_locking) are answers
for `cgr`, and `limits` and `events` report what they found (folds, first events) with 0.

The subcommands run in process (`egjax.cli.main`, whose return value is the command's exit code:
`python -m egjax.cli` is `sys.exit(main())`, checked once in a subprocess), so that they share
the programs this process compiled. Failures are provoked through public settings or a user's
energy; the one monkeypatch (of `egjax.GrowthSearch`, the public class `egjax cgr` builds its
search from) is documented where it is made.
"""

import concurrent.futures as cf
import functools
import json
import os
import subprocess
import sys
from collections import Counter

import faults
import numpy as np
import pytest
import xarray as xr

import egjax
from egjax import cli

THICK = ["--Gv", "0.2", "--Ro", "2", "--P", "0", "--Jm", "inf"]


def main(args, capsys):
    rc = cli.main([*args, "--json", "-q"] if args[0] != "sweep" else [*args, "--json", "--no-progress"])
    out = capsys.readouterr()
    return rc, json.loads(out.out.strip().splitlines()[-1]) if out.out.strip() else None, out.err


# ------------------------------------------------------------------------------ retries
class FlakyPool(cf.Executor):
    """A `concurrent.futures` pool on one thread whose first `fails[i]` submissions of the i-th
    distinct task (by its arguments, in order of first submission) fail, like a worker lost
    mid-task; `calls` counts the submissions of each."""

    def __init__(self, fails):
        self.pool = cf.ThreadPoolExecutor(1)
        self.fails = list(fails)
        self.calls = Counter()
        self.order = []

    def submit(self, fn, /, *args, **kwargs):
        key = repr(args)
        if key not in self.calls:
            self.order.append(key)
        self.calls[key] += 1
        i = self.order.index(key)
        if self.calls[key] <= (self.fails[i] if i < len(self.fails) else 0):
            fut = cf.Future()
            fut.set_exception(RuntimeError(f"planted failure {self.calls[key]} of task {i}"))
            return fut
        return self.pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, **kw):
        self.pool.shutdown(wait)


def _config(path, **extra):
    """Two tasks (Ro = 1.9, 2.0; chunk 1) of the thick neo-Hookean shell, modes 3 and 8."""
    return dict({"scene": {"Gv": 0.2, "P": 0.0, "Jm": "inf", "V": 0.0}, "grid": {"Ro": [1.9, 2.0], "m": [3, 8]},
                 "output": {"path": str(path)}, "solver": {"chunk": 1}}, **extra)


@pytest.mark.parametrize("retries", [0, 2])
def test_a_pool_task_that_fails_exactly_retries_times_then_succeeds(tmp_path, retries):
    """Each task fails `retries` times on the pool and then succeeds: the sweep completes, every
    task submitted exactly retries + 1 times, and the store holds every point. One failure more
    for the first task: that task, and only it, is reported failed after its retries."""
    pool = FlakyPool([retries, retries])
    ds = egjax.sweep(_config(tmp_path / "a.nc"), executor=pool, retries=retries, progress=False)
    assert sorted(pool.calls.values()) == [retries + 1, retries + 1]
    assert ds.status.shape == (2, 2) and np.all(ds.status.values == 0) and np.all(np.isfinite(ds.ratio.values))
    pool = FlakyPool([retries + 1, 0])
    with pytest.raises(egjax.SweepIncomplete) as e:
        egjax.sweep(_config(tmp_path / "b.nc"), executor=pool, retries=retries, progress=False)
    assert [f["task"] for f in e.value.failures] == [0] and "planted failure" in e.value.failures[0]["error"]
    assert sorted(pool.calls.values()) == [1, retries + 1]  # the failing task: its first try and every retry


def _energy_config(tmp_path, name, retries):
    """The same sweep with a user's energy (`faults.py`) as a zarr store, in process."""
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text('[scene]\nGv = 0.2\nP = 0.0\nV = 0.0\n[grid]\nRo = [1.9, 2.0]\nm = [3, 8]\n'
                   f'[material]\nenergy = "faults:{name}"\nparams = {{k = 0.05}}\n'
                   f'[output]\npath = "{name}.zarr"\n[solver]\nchunk = 1\n[executor]\nretries = {retries}\n')
    return cfg


def test_in_process_retries_and_the_sweep_exit_code(tmp_path, capsys):
    """`egjax sweep` on a zarr store in process, `[executor] retries = 1`, the energy failing while
    its program is traced: once - the first task's retry succeeds, every task is done, exit 0;
    twice - the first task fails after its retry (exactly two attempts), the second task (whose
    trace no longer fails) is written, exit 1 with the failed task named on stderr."""
    faults.LEFT["flaky_once"], faults.CALLS["flaky_once"] = 1, 0
    rc, summary, err = main(["sweep", str(_energy_config(tmp_path, "flaky_once", 1))], capsys)
    assert rc == 0, err
    assert faults.LEFT["flaky_once"] == 0 and summary["points_ok"] == summary["points"] == 4
    ds = xr.open_zarr(tmp_path / "flaky_once.zarr", consolidated=False).load()
    assert np.all(ds.task_done.values == 1) and np.all(ds.status.values == 0)

    faults.LEFT["flaky_twice"] = 2
    rc, summary, err = main(["sweep", str(_energy_config(tmp_path, "flaky_twice", 1))], capsys)
    assert rc == 1 and summary is None
    assert faults.LEFT["flaky_twice"] == 0  # two attempts of the first task: the try and one retry
    assert "1 task(s) failed after their retries" in err and "task 0" in err and "planted failure" in err
    ds = xr.open_zarr(tmp_path / "flaky_twice.zarr", consolidated=False).load()
    assert list(ds.task_done.values.ravel()) == [0, 1]
    assert np.all(ds.status.values[0] == -1) and np.all(ds.status.values[1] == 0)  # task 0 left at the fill value


# ---------------------------------------------------------------------------- exit codes
def test_base_exit_codes(capsys):
    """The ungrown Ro = 2, beta = 0.5 shell: below pull-in (Vbar = 0.48419) a state, exit 0;
    above it no equilibrium, exit 1."""
    common = ["base", "--Ro", "2", "--P", "0", "--beta", "0.5", "--Jm", "20"]
    rc, d, _ = main([*common, "--V", "0.3"], capsys)
    assert rc == 0 and d["status"] == "ok"
    rc, d, _ = main([*common, "--V", "0.6"], capsys)
    assert rc == 1 and d["status"] == "no_equilibrium" and d["lambda_i"] is None


def test_cgr_exit_codes(capsys, monkeypatch):
    """ok, and a physics outcome (no bifurcation up to eta = 1.3: the roots are at 1.57 and 1.82),
    exit 0; a method failure of the extreme exit 1. The failure: `egjax cgr` builds its search
    from `egjax._search.GrowthSearch`, replaced here by one whose pole test no root can pass
    (pole_factor 1e-30), so each bracketed mode is `root_failed`."""
    args = ["cgr", *THICK, "--V", "0", "--modes", "3,8"]
    rc, d, _ = main(args, capsys)
    assert rc == 0 and d["results"][0]["extreme"]["status"] == "ok" and d["results"][0]["extreme"]["m"] == 8
    rc, d, _ = main([*args, "--eta-max", "1.3"], capsys)
    assert rc == 0 and d["results"][0]["extreme"]["status"] == "no_bifurcation"
    # each mode says where the search ended: at the user's end, and the ratio of the growth path there
    for md in d["results"][0]["modes"]:
        assert md["status"] == "no_bifurcation" and md["eta_end"] == 1.3, md
        assert abs(md["ratio_end"] - 1.3 / ((1.3 - 1) / 0.2 + 1)) < 1e-15, md
    import egjax._search

    # the command line's search comes from `SolverSettings.growth_search`, which builds
    # `egjax._search.GrowthSearch`
    monkeypatch.setattr(egjax._search, "GrowthSearch", functools.partial(egjax.GrowthSearch, pole_factor=1e-30))
    rc, d, err = main(args, capsys)
    assert rc == 1 and d["results"][0]["extreme"]["status"] == "root_failed" and "root_failed" in err


def test_sensitivity_exit_codes(capsys):
    """The consistent model at the paper's settings (Vbar = 0.08 as a potential, beta = 0.1) does
    not bifurcate: exit 1. (Section 5.2's first row, paper convention, m = 4: ok, exit 0, in a
    subprocess: `test_cli_modes.py::test_success_paths_agree_with_the_api`, the same program.)"""
    rc, d, _ = main(["sensitivity", "--m", "4", "--Gv", "0.5", "--V", "0.08", "--convention", "consistent"], capsys)
    assert rc == 1 and d["status"] == "no_bifurcation" and d["ratio"] is None


def test_sensitivity_map_exit_codes(capsys):
    """A (beta, J_m) map at the Section 5.2 setting (J_m = 2: ok), exit 0; with a second point at
    J_m = 0.02, where the growth path runs into Gent locking before any bifurcation, exit 1."""
    common = ["sensitivity", "--map", "--beta-grid", "0.08", "--modes", "3-6", "--Gv", "0.5", "--V", "0.8",
              "--P", "-0.001", "--Ro", "1.1", "--convention", "paper"]
    rc, d, _ = main([*common, "--Jm-grid", "2"], capsys)
    assert rc == 0 and [p["status"] for p in d["map"]] == ["ok"]
    rc, d, _ = main([*common, "--Jm-grid", "2,0.02"], capsys)
    assert rc == 1 and [p["status"] for p in d["map"]] == ["ok", "gent_locking"]


def test_events_reports_what_it_found_with_exit_0(capsys):
    """`events`: wrinkling at Vbar = 0.05 and pull-in during the load ramp at 0.6 (a fold at
    eta = 1) - physics outcomes, not failures. (`limits` always answers with its folds, or none:
    exit 0, `test_continuation.py::test_cli_limits_json`.)"""
    rc, d, _ = main(["events", "--V-grid", "0.05,0.6", "--Ro-grid", "2", "--Gv", "0.2", "--P", "0", "--beta", "0.5",
                     "--Jm", "20", "--modes", "3,5,8,12"], capsys)
    assert rc == 0 and [p["event"] for p in d["points"]] == ["wrinkling", "fold"]


def test_the_command_exits_with_mains_code():
    """`python -m egjax.cli base` above pull-in: exit 1 in a real process, the JSON still printed."""
    p = subprocess.run([sys.executable, "-m", "egjax.cli", "base", "--Ro", "2", "--P", "0", "--beta", "0.5",
                        "--Jm", "20", "--V", "0.6", "--json", "-q"], capture_output=True, text=True, timeout=600,
                       env=dict(os.environ))
    assert p.returncode == 1, p.stderr[-2000:]
    assert json.loads(p.stdout)["status"] == "no_equilibrium"


def test_repeated_voltages_and_a_sweep_without_output_are_refused(capsys):
    """`cgr --V 0.1,0.1` is refused as sweeps refuse repeats (one line, exit 2); a config without
    [output] says that output.path is required (not `got None`)."""
    from egjax._sweep.config import ConfigError, load_sweep_config

    assert cli.main(["cgr", "--V", "0.1,0.1", "-q"]) == 2
    err = capsys.readouterr().err
    assert "--V has repeated values" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(ConfigError, match="output.path is required"):
        load_sweep_config({"grid": {"m": [4]}})


def test_cgr_says_why_no_mode_has_an_equilibrium(capsys):
    """`cgr --V 0.6` on the default shell: every mode `no_equilibrium` at eta = 1, and the text and
    JSON say why - the ungrown shell pulls in at Vbar = 0.484 (its fold, `limit_points`)."""
    assert cli.main(["cgr", "--V", "0.6", "--modes", "2-4", "--json", "-q"]) == 0
    rec = json.loads(capsys.readouterr().out)["results"][0]
    assert {m["status"] for m in rec["modes"]} == {"no_equilibrium"}
    fold = egjax.limit_points(egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=0.0), "V")[0]
    assert f"pulls in at Vbar = {fold['V']:.6g}" in rec["note"] and 0.48 < fold["V"] < 0.49


def test_sensitivity_text_without_a_root_says_so_not_none():
    """The text of a sensitivity whose mode has no critical state names the status instead of
    printing Python's None for the ratio and each derivative."""
    from egjax import records

    rec = dict(kind="sensitivity", egjax_version=egjax.__version__, scene=records.scene_record(
        egjax.DEFAULT_SCENE.scene()), solver=egjax.SolverSettings().to_dict(), status="no_equilibrium", ratio=None,
        m=8, grad=dict(beta=None, Jm=None))
    text = records.render(rec)
    assert "None" not in text and "no derivatives: mode 8 has no critical state here (no_equilibrium)" in text


def test_ctrl_c_while_a_program_is_built_ends_with_130_and_one_line(tmp_path):
    """SIGINT to `egjax cgr` once it has started building its programs (its first 'tracing' line,
    an empty program cache): exit 130, one line `interrupted`, no traceback, no crash (a Ctrl-C
    raised as KeyboardInterrupt during XLA's compilation once ended in a segmentation fault)."""
    import signal
    import time

    from helpers import interruptible

    p = subprocess.Popen(interruptible(["cgr", "--modes", "2-4", "--Ro", "1.3"]),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, EGJAX_CACHE=str(tmp_path / "cache")))
    seen = []
    for line in p.stderr:  # progress lines until the first program is being built
        seen.append(line)
        if "tracing" in line or "compiling" in line:
            break
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    rest = p.communicate(timeout=120)[1]
    err = "".join(seen) + rest
    assert p.returncode == 130 and "Traceback" not in err, (p.returncode, err[-2000:])
    assert err.strip().splitlines()[-1] == "egjax: error: interrupted", err[-500:]


def test_ctrl_c_at_any_moment_of_the_commands_start_ends_with_130_and_one_line(tmp_path):
    """SIGINT to the `egjax` console script 0.25-2 s after it starts, while Python imports JAX and
    egjax (before the command's own handler is installed) and then while it computes: exit 130
    and the one line, never a KeyboardInterrupt traceback. (Earlier than egjax's first line, in
    the interpreter's own start-up, Python answers Ctrl-C as for any script.)"""
    import shutil
    import signal
    import time

    script = shutil.which("egjax", path=os.path.dirname(sys.executable)) or shutil.which("egjax")
    if script is None:
        pytest.skip("the egjax console script is not installed")
    # (a child started with SIGINT ignored, as in a background job, would ignore it: restore the default)
    launch = [sys.executable, "-c", "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
              "os.execv(sys.argv[1], sys.argv[1:])", script, "cgr", "--modes", "2-3", "--Ro", "1.3"]
    for delay in (0.25, 0.6, 2.0):
        p = subprocess.Popen(launch, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             env=dict(os.environ, EGJAX_CACHE=str(tmp_path / "cache")))
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=120)[1]
        assert p.returncode == 130 and "Traceback" not in err, (delay, p.returncode, err[-2000:])
        assert err.strip().splitlines()[-1] == "egjax: error: interrupted", (delay, err[-500:])
