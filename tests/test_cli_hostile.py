"""Bad input and hostile environments at the command line: each ends with exit code 2, exactly one
line on stderr that names the flag, config key or path, nothing on stdout, and no traceback.

Each case runs `python -m egjax.cli` in its own process (as a user would), a few at a time. The
cases cover bad values and names, reversed ranges, conflicting flags, flags an energy does not
take, a directory / binary / missing / invalid file as a sweep config, outputs that cannot be
written (a missing or unwritable folder, a folder in place of the file, a wrong suffix, an
existing file without --force), an unusable program cache, and a reader that closes the pipe.
(The machine's tests run as root, so "unwritable" means /proc or a file in place of a folder,
not a permission bit.)
"""

from concurrent.futures import ThreadPoolExecutor

import pytest
from helpers import run_cli


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    (d / "folder.toml").mkdir()
    (d / "binary.toml").write_bytes(b"\xff\xfe\x00\x81 not text")
    (d / "broken.toml").write_text("[scene\nGv = ")
    (d / "taken.png").write_bytes(b"a user's picture")
    (d / "picture.png").mkdir()
    (d / "afile").write_text("a file where a folder should be")
    (d / "good.toml").write_text('[grid]\nm = [8]\n[output]\npath = "good.nc"\n')
    (d / "notastore.nc").write_text("a user's text, not a netCDF store")
    (d / "clobber.toml").write_text('[grid]\nm = [8]\n[output]\npath = "notastore.nc"\n')
    return d


def cases(d):
    """(argv, words the one line must contain, extra environment)."""
    return [
        (["base", "--Ro", "1"], ["--Ro", "> 1"], {}),
        (["cgr", "--modes", "5-2"], ["--modes", "5-2", "2-5"], {}),
        (["sensitivity", "--m", "1"], ["--m", ">= 2"], {}),
        (["cgr", "--V", "0.1,x"], ["--V"], {}),
        (["base", "--Jm", "inf", "--material", "gent"], ["--Jm", "neo-hookean"], {}),
        (["cgr", "--c2", "0.2"], ["--c2", "does not apply", "--material gent"], {}),
        (["base", "--material", "mooney-rivlin"], ["--c2", "mooney-rivlin"], {}),
        (["cgr", "--dielectric", "k6", "--gamma6", "0.1", "--convention", "paper"], ["--dielectric k6", "paper"], {}),
        (["events", "--V-grid", "0.4:0:3"], ["--V-grid", "0:0.4:3"], {}),
        (["events", "--Ro-grid", "1.5,2", "--Gv-grid", "0.2,0.3"], ["--Ro-grid", "--Gv-grid"], {}),
        (["base", "--lambda-i", "1.1", "--V", "0.2"], ["--lambda-i", "--V"], {}),
        (["limits", "--along", "V", "--V", "0.3"], ["--V", "--along V"], {}),
        # refused, never computed and never silently ignored (each was a planted bug that passed)
        (["limits", "--along", "P", "--Gv", "0.3"], ["--Gv", "--along P"], {}),
        (["limits", "--gamma", "inf"], ["--gamma", "> 0"], {}),
        (["sensitivity", "--m", "8", "--Gv", "inf"], ["--Gv", "> 0"], {}),
        (["events", "--V-grid", ","], ["--V-grid"], {}),
        (["events", "--V-grid", "0:0.4:0"], ["--V-grid", "N >= 1"], {}),
        (["cgr", "--eta-max", "0.5"], ["--eta-max", "> 1"], {}),
        (["sensitivity", "--map", "--m", "4"], ["--m", "--map"], {}),
        (["sweep", str(d / "good.toml"), "--workers", "2", "--scheduler", "tcp://localhost:1"],
         ["--workers", "--scheduler"], {}),
        (["base", "--bogus", "1"], ["--bogus"], {}),
        ([], ["SUBCOMMAND"], {}),
        (["sweep", str(d / "folder.toml")], ["folder.toml", "directory"], {}),
        (["sweep", str(d / "binary.toml")], ["binary.toml", "not a text file"], {}),
        (["sweep", str(d / "missing.toml")], ["missing.toml", "no such file"], {}),
        (["sweep", str(d / "broken.toml")], ["broken.toml", "TOML"], {}),
        (["sweep", str(d / "clobber.toml")], ["notastore.nc", "--force"], {}),
        (["cgr", "--plot", "/proc/egjax-cgr.png"], ["--plot", "/proc"], {}),
        (["cgr", "--plot", str(d / "nowhere" / "x.png")], ["--plot", "does not exist"], {}),
        (["cgr", "--plot", str(d / "taken.png")], ["--plot", "taken.png", "--force"], {}),
        (["cgr", "--plot", str(d / "picture.png")], ["--plot", "folder"], {}),
        (["cgr", "--plot", str(d / "x.pdf")], ["--plot", ".png"], {}),
        (["report", "--out", "/proc/egjax-report.md"], ["--out", "/proc"], {}),
        (["figures", "--out", str(d / "afile")], ["--out", "afile"], {}),
        (["figures", "--out", str(d / "nowhere" / "figs")], ["--out", "nowhere", "does not exist"], {}),
        (["sweep", str(d / "good.toml"), "--export", str(d / "taken.png")], ["--export", ".nc"], {}),
        (["base", "-q"], ["EGJAX_CACHE", "afile"], {"EGJAX_CACHE": str(d / "afile")}),
        (["cgr", "-q"], ["EGJAX_CACHE", "/proc"], {"EGJAX_CACHE": "/proc/egjax-cache"}),
    ]


def _run(argv, env, close_stdout=False):
    return run_cli(argv, env, close_stdout=close_stdout)


def _check(argv, words, rc, out, err):
    lines = [x for x in err.splitlines() if x.strip()]
    assert rc == 2, (argv, rc, err[-2000:])
    assert "Traceback" not in err, (argv, err[-2000:])
    assert len(lines) == 1, (argv, lines)
    assert out == "", (argv, out[:500])
    assert all(w in lines[0] for w in words), (argv, lines[0], words)


def test_bad_input_and_hostile_environments_end_in_one_line_and_exit_2(files):
    """Each case in this process (`egjax.cli.main`), the hostile environments and every fifth case
    also as a fresh process (the entry point a shell runs)."""
    todo = cases(files)
    assert len(todo) >= 20
    with ThreadPoolExecutor(2) as pool:
        fresh = [c for i, c in enumerate(todo) if c[2] or i % 5 == 0]
        futures = [pool.submit(run_cli, c[0], c[2], process=True) for c in fresh]
        results = [_run(c[0], {}) for c in todo if not c[2]]
        processes = [f.result() for f in futures]
    for (argv, words, _), (rc, out, err) in zip([c for c in todo if not c[2]], results, strict=True):
        _check(argv, words, rc, out, err)
    for (argv, words, _), (rc, out, err) in zip(fresh, processes, strict=True):
        _check(argv, words, rc, out, err)
    # refused before anything was written
    assert not (files / "good.nc").exists() and (files / "taken.png").read_bytes() == b"a user's picture"
    assert (files / "notastore.nc").read_text().startswith("a user's text")
    assert not (files / "nowhere").exists()  # no folder made for an output that was refused


def test_a_closed_pipe_stops_quietly_as_unix_tools_do():
    """`egjax base --json | head -c 0`: the computation runs, the write to the closed pipe fails,
    and egjax stops as `yes | head` does: nothing on stderr (no BrokenPipeError traceback, no noise
    at exit) and the status of a write to a closed pipe, 128 + SIGPIPE = 141."""
    rc, _, err = _run(["base", "--json", "-q", "--Ro", "1.5"], {}, close_stdout=True)
    assert rc == 141 and err.strip() == "", err[-2000:]
