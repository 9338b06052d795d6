"""The committed figure gallery (docs/figures, written by `egjax figures --quick`) holds what the
code draws now, and every figure carries information: each panel of each figure has data, no
curve is identically zero, every axis is labelled, the PNG is at 150 dpi; the plotted numbers
(the JSON beside each PNG, `FILE.png.json`, `egjax.plot.figure_data`) are checked against the API
at a few points (an extreme CGR recomputed, the extreme CGR equal to the max over the modes of
the map beside it, the folds where the caption says, the boundary conditions of the stresses),
not by pixels."""

import json
import pathlib
import struct

import numpy as np
import pytest

from egjax import _figures, plot
from egjax._sweep import solve_points

ROOT = pathlib.Path(__file__).resolve().parent.parent
FIG = ROOT / "docs" / "figures"
QUICK_MODES = range(2, 10)
QUICK_SOLVER = dict(rtol=1e-8, eta_max=20.0, n_scan=32, chunk=8)  # perturbation_figures(quick=True)
NAMES = sorted(plot.figure_files())


def _data(name: str) -> dict:
    return json.loads((FIG / f"{name}.json").read_text())


def _y(line) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in line["y"]], float)


def _panel(name: str, prefix: str) -> dict:
    return next(p for p in _data(name)["panels"] if p["title"].startswith(prefix))


def test_the_gallery_is_the_list_the_code_writes():
    assert sorted(p.name for p in FIG.glob("fig_*.png")) == NAMES
    assert sorted(p.name for p in FIG.glob("fig_*.png.json")) == [f"{n}.json" for n in NAMES]
    gallery = (ROOT / "docs" / "gallery.md").read_text()
    assert all(f"figures/{n}" in gallery for n in NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_every_panel_carries_data_and_labels(name):
    data = _data(name)
    assert data["dpi"] >= 150
    width, height = struct.unpack(">II", (FIG / name).read_bytes()[16:24])  # the PNG's IHDR
    assert (width, height) == tuple(round(s * data["dpi"]) for s in data["size_inches"])
    assert data["title"] and data["panels"], f"{name}: no data"
    for p in data["panels"]:
        where = f"{name}, panel {p['title'][:40]!r}"
        assert p["xlabel"] and p["ylabel"], f"{where}: an axis without a label"
        values = [_y(ln) for ln in p["lines"]] + [np.array([np.nan if v is None else v for v in m["values"]], float)
                                                  for m in p["meshes"]]
        assert any(np.isfinite(v).any() for v in values), f"{where}: an empty panel"
        for ln in p["lines"]:
            y = _y(ln)
            y = y[np.isfinite(y)]
            assert not (y.size >= 2 and np.all(y == 0)), f"{where}: {ln['label']!r} is identically zero"


@pytest.mark.parametrize("conv", ["paper", "consistent"])
def test_the_extreme_cgr_is_the_max_over_the_modes_of_its_map(conv):
    """Fig. Perturbation-1: the extreme CGR of (h) at each Vbar is the largest critical ratio of
    the (a) map's column (Gv < 1: the max over m, Eq. 63), and the stepped m_cr curve sits on it."""
    name = f"fig_perturbation1_{conv}.png"
    gv = _figures._spec(conv, True)["gv6"][0]
    amap = _panel(name, "(a)")
    h = next(ln for ln in _panel(name, "(h)")["lines"] if ln["label"].split(" (")[0] == f"Gv={gv}")
    R = np.array([np.nan if v is None else v for v in amap["meshes"][0]["values"]]).reshape(amap["meshes"][0]["shape"])
    ext = _y(h)
    assert np.isfinite(ext).sum() >= 2
    best = np.array([np.max(c[np.isfinite(c)]) if np.isfinite(c).any() else np.nan for c in R.T])  # R is (m, Vbar)
    ok = np.isfinite(ext)
    np.testing.assert_allclose(best[ok], ext[ok], rtol=1e-12)
    modes = np.arange(2, 2 + R.shape[0])
    mcr = np.array(next(ln for ln in amap["lines"] if "m_{cr}" in ln["label"])["y"], dtype=float)
    np.testing.assert_array_equal(modes[np.nanargmax(np.where(np.isfinite(R), R, -np.inf)[:, ok], axis=0)], mcr[ok])


# the consistent panel is slow (68 s: the thick shell's programs); its committed data is checked
# for content by test_every_panel_carries_data_and_labels, its extreme by the map test above
@pytest.mark.parametrize("conv", ["paper", pytest.param("consistent", marks=pytest.mark.slow)])
def test_perturbation_1h_panel_is_what_the_code_computes(conv):
    """Fig. Perturbation-1 (h): the extreme CGR of its first Gv against Vbar, recomputed at the
    quick settings and compared with the committed JSON (paper: Gv = 0.5 as printed in Section 5.2
    at Vbar = 0.8, 0.57396; consistent: the thick shell where that model wrinkles)."""
    s = _figures._spec(conv, True)
    gv = s["gv6"][0]
    line = next(ln for ln in _panel(f"fig_perturbation1_{conv}.png", "(h)")["lines"]
                if ln["label"].split(" (")[0] == f"Gv={gv}")
    Vs = np.array(line["x"])
    expect = np.unique(np.round(np.concatenate([s["Vs"], list(s["star"].values())]), 12))
    np.testing.assert_allclose(Vs, expect, rtol=0, atol=1e-12)
    points = [dict(s["base"], Gv=gv, V=float(V), convention=conv) for V in Vs]
    import jax

    # one device, as `egjax figures` ran (the tests simulate two CPU devices)
    _, ext = solve_points(points, QUICK_MODES, QUICK_SOLVER, progress=False, devices=jax.devices()[:1])
    fresh = np.where(ext["extreme_status"] == 0, ext["extreme_ratio"], np.nan)
    committed = _y(line)
    assert np.array_equal(np.isnan(fresh), np.isnan(committed))
    # the quick settings refine roots to 1e-9 (rtol 1e-8): a point solved in another batch agrees to that
    np.testing.assert_allclose(fresh[~np.isnan(fresh)], committed[~np.isnan(committed)], rtol=2e-9)
    assert np.isfinite(committed).sum() >= 3  # the panel draws a curve, not only blanks
    if conv == "paper":
        assert abs(committed[np.argmin(np.abs(Vs - 0.8))] - 0.57396) < 5e-6  # Section 5.2, as printed


def test_mode_shapes_are_at_the_extreme_of_perturbation_1():
    """Each mode-shape panel's m_cr is the m_cr of the (a-f) map at the same point; in the paper
    convention those of Section 5.2 as printed (4, 5, 5, 6, 6, 6)."""
    for conv in ("paper", "consistent"):
        titles = [p["title"] for p in _data(f"fig_modes_{conv}.png")["panels"]]
        assert len(titles) == 6
        m_modes = [int(t.split("m_cr=")[1].split(",")[0]) for t in titles]
        m_maps = [int(p["title"].split("(m=")[1].split(")")[0])
                  for p in _data(f"fig_perturbation1_{conv}.png")["panels"][:6]]
        assert m_modes == m_maps
        if conv == "paper":
            assert m_modes == [row[3] for row in _figures.PAPER_TABLE]


def test_fig_pv_marks_the_folds_it_draws():
    """Fig. P&V: every panel has its located folds (single-point lines), each on its curve, and
    the fold of (d) J_m = 20 is `limit_points`'s."""
    import egjax

    data = _data("fig_PV.png")
    for p in data["panels"]:
        dots = [ln for ln in p["lines"] if len(ln["x"]) == 1]
        assert dots, f"{p['title']}: no fold marked"
    d = _panel("fig_PV.png", "(d)")
    i = next(k for k, ln in enumerate(d["lines"]) if ln["label"] == "J_m=20")
    dot = next(ln for ln in d["lines"][i + 1:] if len(ln["x"]) == 1)
    fold = egjax.limit_points(egjax.make_scene(Ro=1.2, Jm=20.0, V=0.1, P=-0.02, beta=1.0, convention="paper"), "V",
                              1.1, 1.1)[0]
    assert abs(dot["x"][0] - fold["lambda_i"]) < 1e-9 and abs(dot["y"][0] - fold["V"]) < 1e-9


def test_fig_cauchy_meets_the_boundary_conditions():
    """tau_rr = -Pbar at the inner face (the first point) and 0 at the traction-free outer face
    (the last; Eq. 27-28), on every drawn curve; lambda decreases outward on all but the one
    curve the title names (fibre growth at the lowest voltage)."""
    data = _data("fig_cauchy.png")
    curves = [ln for p in data["panels"] if p["title"].startswith(("(a)", "(b)", "(c)")) for ln in p["lines"]]
    assert len(curves) >= 6
    rising = []
    for ln in curves:
        lam, tau = np.array(ln["x"]), _y(ln)
        assert abs(tau[0] + 0.05) < 1e-8 and abs(tau[-1]) < 1e-8
        if lam[-1] > lam[0]:
            rising.append(ln["label"])
    assert rising == ["Vbar=0.4"], rising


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


@pytest.mark.parametrize("conv", ["paper", "consistent"])
def test_the_panel_table_is_the_gallery(conv):
    """`_figures.perturbation_table` (what each panel of Fig. Perturbation-1..4 plots, from which
    points) is what the committed gallery draws: one panel per place of each figure's grid, the
    gallery's panel titles in order (a title that quotes a result, Fig. Perturbation-1 (a)-(f),
    by its fixed part), and the points the table names are those the batch solves, each once."""
    table = _figures.perturbation_table(conv, quick=True)
    for fig in table:
        places = [p.at for p in fig.panels]
        assert sorted(places) == [divmod(k, fig.shape[1]) for k in range(fig.shape[0] * fig.shape[1])], fig.stem
        drawn = [p["title"] for p in _data(f"{fig.stem}.png")["panels"]]
        assert len(drawn) == len(fig.panels), fig.stem
        gv6 = _figures._spec(conv, True)["gv6"]
        for want, got in zip(sorted(fig.panels, key=lambda p: p.at), drawn, strict=True):
            j = want.at[0] * fig.shape[1] + want.at[1]
            fixed = f"({'abcdef'[j]}) Gv={gv6[j]};" if callable(want.title) else want.title
            assert got.startswith(fixed), (fig.stem, fixed, got)
    b = _figures._Batch(conv, _figures._spec(conv, True)["base"])
    _figures._add_points(b, table)
    heads = {sr.head for fig in table for p in fig.panels for sr in p.series}
    assert len(b.tags) == len(set(b.tags)) and {t[: len(h)] for t in b.tags for h in heads if t[: len(h)] == h} == heads
