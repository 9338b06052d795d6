"""The notebooks (jupytext percent scripts) execute, at their small size (EGJAX_NB_SMALL=1)."""

import os
import pathlib
import subprocess
import sys

import pytest

NOTEBOOKS = sorted(pathlib.Path(__file__).resolve().parent.parent.joinpath("notebooks").glob("*.py"))


def test_there_are_notebooks():
    assert {p.stem for p in NOTEBOOKS} >= {"quickstart", "phase_diagram", "sensitivity_inverse_design"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path):
    env = dict(os.environ, EGJAX_NB_SMALL="1", MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
