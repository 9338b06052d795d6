"""`egjax figures --quick` writes every PNG (slow: several minutes of solves; run with -m slow)."""

import json
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_quick_figures_write_all_pngs(tmp_path):
    p = subprocess.run([sys.executable, "-m", "egjax.cli", "figures", "--quick", "--no-progress", "--json",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=3600)
    assert p.returncode == 0, p.stderr[-2000:]
    files = json.loads(p.stdout.strip().splitlines()[-1])["files"]
    names = {f.rsplit("/", 1)[-1] for f in files}
    for conv in ("paper", "consistent"):
        for k in (1, 2, 3, 4):
            assert f"fig_perturbation{k}_{conv}.png" in names
        assert f"fig_modes_{conv}.png" in names
    assert {"fig_PV.png", "fig_cauchy.png", "fig_consistent_set.png"} <= names
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)


def test_figures_flag_errors_exit_2():
    p = subprocess.run([sys.executable, "-m", "egjax.cli", "figures", "--conventions", "paper,published"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--conventions" in p.stderr and "Traceback" not in p.stderr
