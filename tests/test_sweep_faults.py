"""Sweeps that lose nothing: killed with SIGKILL mid-run, damaged parts, two writers, bad outputs.

Each fault runs `egjax sweep` in a subprocess with a real signal; the programs come from one
cache shared by the processes (as on a user's machine), so only the first compiles.
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from helpers import interruptible

import egjax
from egjax._sweep import ConfigError

CONFIG = """[scene]
Gv = 0.5
P = -0.001
beta = 0.1
Jm = 20.0
Ro = 1.1
convention = "paper"
[grid]
V = [0.6, 0.65, 0.7, 0.75, 0.8, 0.85]
m = [3, 4, 5]
[output]
path = "{name}"
[solver]
chunk = 1
"""


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    return dict(os.environ, EGJAX_CACHE=os.environ.get("EGJAX_CACHE") or str(tmp_path_factory.mktemp("cache")))


def _write(tmp_path, name):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(CONFIG.format(name=f"{name}.nc"))
    return cfg


def _sweep(cfg, env, **kw):
    return subprocess.run([sys.executable, "-m", "egjax.cli", "sweep", str(cfg), "--no-progress", "--json"],
                          capture_output=True, text=True, env=env, timeout=900, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, env):
    d = tmp_path_factory.mktemp("ref")
    p = _sweep(_write(d, "ref"), env)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(d / "ref.nc", engine="h5netcdf") as ds:
        return ds.load()


def _same(path, ref):
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        for v in ref.data_vars:
            np.testing.assert_array_equal(ds[v].values, ref[v].values)


def _parts(path):
    d = str(path) + ".parts"
    return sorted(f for f in os.listdir(d) if f.endswith(".npz")) if os.path.isdir(d) else []


def _kill_after_two_chunks(cfg, out, env):
    """Start `egjax sweep` and SIGKILL it once two chunks are saved (mid-run, no clean-up)."""
    proc = subprocess.Popen([sys.executable, "-m", "egjax.cli", "sweep", str(cfg), "--no-progress"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while len(_parts(out)) < 2 and time.time() - t0 < 600 and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def test_sigkill_mid_sweep_then_resume(tmp_path, env, reference):
    cfg = _write(tmp_path, "k")
    out = tmp_path / "k.nc"
    _kill_after_two_chunks(cfg, out, env)
    done = _parts(out)
    assert 2 <= len(done) < 6 and not out.exists()  # killed in the middle: some chunks, no store
    assert os.path.exists(str(out) + ".lock")  # the dead process' lock is left behind ...
    p = _sweep(cfg, env)  # ... recognised as stale, and the sweep resumes
    assert p.returncode == 0, p.stderr
    _same(out, reference)
    assert not os.path.exists(str(out) + ".lock") and not os.path.exists(str(out) + ".parts")


def test_ctrl_c_then_a_damaged_part_is_recomputed_not_merged(tmp_path, env, reference):
    """Ctrl-C (SIGINT) once two chunks are kept: exit 130, one line that says what is kept and how
    to resume, no traceback, no half-written file, the lock released; then a truncated part (as a
    full disk leaves one) is recomputed, not merged, and the resumed store equals the reference."""
    cfg = _write(tmp_path, "d")
    out = tmp_path / "d.nc"
    proc = subprocess.Popen(interruptible(["sweep", str(cfg), "--no-progress"]), env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while len(_parts(out)) < 2 and time.time() - t0 < 600 and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1]
    lines = [x for x in err.splitlines() if x.strip() and not x.startswith(("egjax: loading", "egjax: tracing",
                                                                             "egjax: compiling"))]
    assert proc.returncode == 130 and "Traceback" not in err, err[-2000:]
    assert len(lines) == 1 and "interrupted" in lines[0] and f"{out}.parts" in lines[0] and "resumes" in lines[0], lines
    assert 2 <= len(_parts(out)) < 6 and not out.exists() and not os.path.exists(str(out) + ".lock")
    assert not [f for f in os.listdir(str(out) + ".parts") if ".tmp" in f]  # nothing half-written
    first = os.path.join(str(out) + ".parts", _parts(out)[0])
    with open(first, "r+b") as f:  # truncate, as a full disk would
        f.truncate(os.path.getsize(first) // 2)
    p = _sweep(cfg, env)
    assert p.returncode == 0, p.stderr
    _same(out, reference)


def test_ctrl_c_in_the_middle_of_a_write_leaves_no_file_and_no_temporary_one(tmp_path):
    """The Ctrl-C handler ends the process at once (no `finally` runs): a file being written at
    that moment (a sweep's part, a figure, a cached program) has its temporary name removed and
    its target untouched. Deterministic: the signal is sent from inside the write."""
    code = ("import os, signal, sys; from egjax import cli; from egjax._files import replacing; "
            "signal.signal(signal.SIGINT, cli._on_interrupt); old = sys.argv[1] + '/old.txt'; "
            "open(old, 'w').write('whole'); "
            "w = replacing(old); tmp = w.__enter__(); f = open(tmp, 'w'); f.write('half'); f.flush(); "
            "os.kill(os.getpid(), signal.SIGINT); print('not reached')")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 130 and "not reached" not in p.stdout and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.strip() == "egjax: error: interrupted"
    assert sorted(os.listdir(tmp_path)) == ["old.txt"] and (tmp_path / "old.txt").read_text() == "whole"


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary_one(tmp_path):
    from egjax._files import WRITING, replacing

    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(ZeroDivisionError), replacing(target) as tmp:
        with open(tmp, "w") as f:
            f.write("new, half")
        raise ZeroDivisionError("the writer failed")
    assert sorted(os.listdir(tmp_path)) == ["out.json"] and target.read_text() == "old" and not WRITING
    with replacing(target) as tmp, open(tmp, "w") as f:
        f.write("new")
    assert sorted(os.listdir(tmp_path)) == ["out.json"] and target.read_text() == "new" and not WRITING


def test_a_second_writer_is_refused_while_the_first_runs(tmp_path, env):
    cfg = _write(tmp_path, "l")
    out = tmp_path / "l.nc"
    with open(str(out) + ".lock", "w") as f:  # a live holder: this test process
        import socket

        f.write(f"{socket.gethostname()} {os.getpid()}")
    p = _sweep(cfg, env)
    lines = [x for x in p.stderr.splitlines() if x.strip() and not x.startswith("egjax: loading")]
    assert p.returncode == 2 and len(lines) == 1 and "another egjax sweep" in lines[0] and str(os.getpid()) in lines[0]
    assert not out.exists() and "Traceback" not in p.stderr


def test_unwritable_or_missing_output_fails_before_computing(tmp_path, monkeypatch):
    base = dict(scene=dict(Gv=0.5, P=-0.001, Ro=1.1, convention="paper"), grid=dict(V=[0.8], m=[4]))
    with pytest.raises(ConfigError, match="does not exist"):
        egjax.sweep(dict(base, output=dict(path=str(tmp_path / "no" / "such" / "x.nc"))), progress=False)
    with pytest.raises(ConfigError, match="cannot write"):
        egjax.sweep(dict(base, output=dict(path="/proc/egjax-sweep.nc")), progress=False)
    import shutil

    from egjax._sweep import store

    monkeypatch.setattr(store.shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(10, 10, 10))
    with pytest.raises(ConfigError, match="bytes free"):
        egjax.sweep(dict(base, output=dict(path=str(tmp_path / "x.nc"))), progress=False)
    assert not os.path.exists(tmp_path / "x.nc") and not os.path.exists(str(tmp_path / "x.nc") + ".parts")
