"""The committed figure gallery (docs/figures, written by `egjax figures --quick --dpi 60`) holds
what the code draws now: one panel is recomputed and compared by numbers (the JSON beside each
PNG, `FILE.png.json`, `egjax.plot.figure_data`), not by pixels; every PNG has its data and its caption."""

import json
import pathlib

import numpy as np

from egjax import _figures
from egjax._sweep import solve_points

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIG = ROOT / "docs" / "figures"
QUICK_MODES = range(2, 10)
QUICK_SOLVER = dict(rtol=1e-8, eta_max=20.0, n_scan=32, chunk=8)  # perturbation_figures(quick=True)


def test_every_gallery_figure_has_its_data_and_caption():
    pngs = sorted(p.stem for p in FIG.glob("fig_*.png"))
    assert len(pngs) == 13  # Fig. P&V, Cauchy; Perturbation-1..4 and modes per convention; the consistent set
    assert pngs == sorted(p.name[: -len(".png.json")] for p in FIG.glob("fig_*.png.json"))
    gallery = (ROOT / "docs" / "gallery.md").read_text()
    assert all(f"figures/{p}.png" in gallery for p in pngs)


def test_perturbation_1h_panel_is_what_the_code_computes():
    """Fig. Perturbation-1 (h), paper convention: the extreme CGR of Gv = 0.5 against Vbar,
    recomputed at the quick settings and compared with the committed JSON."""
    data = json.loads((FIG / "fig_perturbation1_paper.png.json").read_text())
    panel = next(p for p in data["panels"] if p["title"].startswith("(h)"))
    line = next(ln for ln in panel["lines"] if ln["label"].startswith("Gv=0.5"))
    Vs = np.array(line["x"])
    n = 4
    expect = np.unique(np.round(np.concatenate([np.linspace(0.05, 1.0, n), list(_figures.PAPER_V.values())]), 12))
    np.testing.assert_allclose(Vs, expect, rtol=0, atol=1e-12)
    points = [dict(_figures.BASE, Gv=0.5, V=float(V), convention="paper") for V in Vs]
    _, ext = solve_points(points, QUICK_MODES, QUICK_SOLVER, progress=False)
    fresh = np.where(ext["extreme_status"] == 0, ext["extreme_ratio"], np.nan)
    committed = np.array([np.nan if y is None else y for y in line["y"]])
    assert np.array_equal(np.isnan(fresh), np.isnan(committed))
    np.testing.assert_allclose(fresh[~np.isnan(fresh)], committed[~np.isnan(committed)], rtol=1e-10)
    assert np.isfinite(committed).sum() >= 5  # the panel draws a curve, not only blanks


def test_cgr_plot_draws_what_cgr_computed(tmp_path, capsys):
    """`egjax cgr --plot`: the drawn lines (the JSON beside the PNG, `cgr.png.json`) are the ratios
    `--json` prints, m_cr starred at the extreme; a non-png path is refused before computing."""
    from egjax import cli

    png = tmp_path / "cgr.png"
    argv = ["cgr", "--scene", "section52", "--V", "0.6,0.8", "--modes", "3-5", "--rtol", "1e-8",
            "--plot", str(png), "--json", "-q"]
    assert cli.main(argv) == 0
    results = json.loads(capsys.readouterr().out)["results"]
    drawn = json.loads((tmp_path / "cgr.png.json").read_text())["panels"][0]["lines"]
    assert png.stat().st_size > 1000
    per_voltage = [ln for ln in drawn if ln["label"].startswith("Vbar")]
    stars = [ln for ln in drawn if not ln["label"].startswith("Vbar")]
    assert len(per_voltage) == len(stars) == 2
    for r, ln, star in zip(results, per_voltage, stars, strict=True):
        assert ln["x"] == [mm["m"] for mm in r["modes"]]
        np.testing.assert_allclose(ln["y"], [mm["ratio"] for mm in r["modes"]], rtol=1e-15)
        assert star["x"] == [r["extreme"]["m"]] and star["y"] == [r["extreme"]["ratio"]]
    assert cli.main(["cgr", "--plot", str(tmp_path / "x.pdf")]) == 2
