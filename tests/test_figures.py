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


def test_a_command_figure_keeps_its_whole_title_and_integer_mode_ticks(monkeypatch, tmp_path):
    """`egjax cgr --plot`'s figure (`plot.cgr_figure`) with a long scene title: drawn, the title lies
    inside the figure (it is wrapped, not cut at the edges) and says all of its text; the mode
    axis has integer ticks only, also over four modes (it once ticked 2.5, 7.5)."""
    from egjax import plot

    drawn = {}

    def keep(fig, path, dpi=150):
        drawn["fig"] = fig
        return path

    monkeypatch.setattr(plot, "save_figure", keep)
    title = ("egjax 0.1.0: Ro = 2, Pbar = 0, Vbar = 0.05, 0.1, Gv = 0.2; Gent (Jm = 20); the paper's coupling "
             "(alpha = 0, beta = 0.5); consistent convention; auto rtol 1e-10")
    modes = [dict(m=m, ratio=0.4 - 0.001 * (m - 3) ** 2) for m in (2, 3, 4, 5)]
    plot.cgr_figure([dict(V=0.1, modes=modes, extreme=dict(status="ok", m=3, ratio=0.4))], str(tmp_path / "c.png"),
                    title)
    fig = drawn["fig"]
    fig.canvas.draw()
    ax = fig.axes[0]
    box, page = ax.title.get_window_extent(), fig.bbox
    assert page.x0 <= box.x0 and box.x1 <= page.x1 and box.y1 <= page.y1, (box, page)
    assert " ".join(ax.get_title().split()) == title
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks


def test_the_sweep_figure_says_its_axes_and_draws_m_cr_on_whole_modes(monkeypatch, tmp_path):
    """`egjax sweep --plot` (`plot.sweep_figure`) of a sweep over V whose m_cr stays 8: the map's
    title names its axis (V, not x), the m_cr panel spans whole modes with integer ticks (a
    constant m_cr once showed ticks 7.6-8.4), and the title states egjax's version and the fixed
    scene."""
    import numpy as np
    import xarray as xr

    from egjax import plot

    drawn = {}
    monkeypatch.setattr(plot, "save_figure", lambda fig, path, dpi=150: drawn.setdefault("fig", fig) and path)
    V, m = np.array([0.0, 0.05, 0.1]), np.array([6, 7, 8, 9])
    ratio = 0.41 - 0.001 * (m[None, :] - 8.0) ** 2 + 0.001 * V[:, None]
    ds = xr.Dataset(dict(ratio=(("V", "m"), ratio), status=(("V", "m"), np.zeros((3, 4), np.int8)),
                         extreme_ratio=("V", ratio.max(1)), extreme_status=("V", np.zeros(3, np.int8)),
                         m_cr=("V", np.full(3, 8, np.int32))), coords=dict(V=V, m=m),
                    attrs=dict(egjax_version="9.9.9", fixed='{"Ro": 2.0}'))
    plot.sweep_figure(ds, str(tmp_path / "s.png"))
    fig = drawn["fig"]
    fig.canvas.draw()
    assert fig.axes[0].get_title().startswith("critical ratio per (V, m)")
    mcr = next(a for a in fig.axes if a.get_ylabel() == "m_cr")
    lo, hi = mcr.get_ylim()
    assert (lo, hi) == (7, 9) and all(float(t).is_integer() for t in mcr.get_yticks() if lo <= t <= hi)
    assert "egjax 9.9.9" in fig._suptitle.get_text() and '"Ro": 2.0' in fig._suptitle.get_text()
    assert not any(ln.get_label().startswith("m_cr at an end") for ln in mcr.lines)  # m_cr_at_edge absent: none
    # an m_cr at the last mode searched (9) is circled on the m_cr panel, at its V
    drawn.clear()
    plot.sweep_figure(ds.assign(m_cr=("V", np.array([8, 9, 9], np.int32)),
                                m_cr_at_edge=("V", np.array([0, 1, 1], np.int8))), str(tmp_path / "e.png"))
    mcr = next(a for a in drawn["fig"].axes if a.get_ylabel() == "m_cr")
    circled = [ln for ln in mcr.lines if ln.get_label() == "m_cr at an end of the modes searched"]
    assert len(circled) == 1 and list(circled[0].get_xdata()) == [0.05, 0.1] and list(circled[0].get_ydata()) == [9, 9]


def test_the_events_map_keeps_every_label_clear_and_stars_an_m_cr_at_the_modes_end(monkeypatch, tmp_path):
    """`egjax events --out` (`plot.events_figure`) on a map whose top-right cell wrinkles at the
    last mode searched: the legend stands outside the map (it once hid that cell's label), every
    label lies inside the axes (Vbar = 0's once sat on the axis), and the last-mode cell reads
    "12*"; the record and the text say the same (`at_edge`)."""
    import numpy as np

    import egjax
    from egjax import plot, records

    drawn = {}
    monkeypatch.setattr(plot, "save_figure", lambda fig, path, dpi=150: drawn.setdefault("fig", fig) and path)
    V, Ro = np.array([0.0, 0.2, 0.4]), np.array([1.5, 2.0, 3.0])
    m_cr = np.array([[8, 8, 8], [8, 8, 9], [8, 9, 12]])
    ev = dict(V=V, x=Ro, x_name="Ro", event=np.zeros((3, 3), int), m_cr=m_cr, eta=np.full((3, 3), 1.5),
              ratio=np.full((3, 3), 0.41))
    plot.events_figure(ev, str(tmp_path / "e.png"), "egjax: first events", modes=range(2, 13))
    fig = drawn["fig"]
    fig.canvas.draw()
    ax = fig.axes[0]
    frame = ax.get_window_extent()
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 >= frame.x1, (legend, frame)  # beside the map, not over it
    labels = {t.get_text(): t for t in ax.texts}
    assert sorted(labels) == ["12*", "8", "9"] and len(ax.texts) == 9
    for t in ax.texts:
        box = t.get_window_extent()
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1, t.get_text()
    scene = egjax.make_scene(V=0.1)
    rec = records.events_record(scene, ev, list(range(2, 13)))
    assert [p["at_edge"] for p in rec["points"]] == [False] * 8 + [True]
    text = records.render(rec)
    assert "m_cr = 12*," in text and "*: m_cr is an end of the modes searched" in text


def test_the_limits_figure_draws_what_limit_points_returns(tmp_path, capsys):
    """`egjax limits --plot` (pull-in of the default shell along V): the figure's numbers (its
    JSON) are the branch and folds that `egjax.limit_points` returns; the first fold is the
    stable branch's highest voltage (pull-in), and the title names egjax's version and the scene
    without the growth path's Gv (fixed growth along V)."""
    import numpy as np

    import egjax
    from egjax import cli

    png = tmp_path / "limits.png"
    assert cli.main(["limits", "--plot", str(png), "--json", "-q"]) == 0
    rec = json.loads(capsys.readouterr().out)
    data = json.loads((tmp_path / "limits.png.json").read_text())
    lines = {ln["label"]: ln for ln in data["panels"][0]["lines"]}
    api = egjax.limit_points(egjax.DEFAULT_SCENE.scene(electric=True), "V")
    folds = lines["folds (2)"]
    np.testing.assert_allclose(folds["x"], [f["lambda_i"] for f in api], rtol=1e-12)
    np.testing.assert_allclose(folds["y"], [f["V"] for f in api], rtol=1e-12)
    assert [p["V"] for p in rec["points"]] == [f["V"] for f in api]
    stable = np.array([np.nan if v is None else v for v in lines["traced branch (stable)"]["y"]], float)
    mu, lam = np.asarray(api.branch["mu"]), np.asarray(api.branch["lam_i"])
    np.testing.assert_array_equal(stable, np.where(api.branch["stable"], mu, np.nan))
    before = lam < api[0]["lambda_i"]  # up to pull-in the branch is stable and its voltage rises to the fold's
    assert np.isfinite(stable[before]).all() and 0 < api[0]["V"] - stable[before].max() < 2e-3
    assert lines[f"end: {api.end['reason']}"]["x"] == [api.end["lambda_i"]]
    title = " ".join(data["title"].split())
    assert title.startswith(f"egjax {egjax.__version__}: limit points along V") and "Gv" not in title
