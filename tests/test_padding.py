"""Shapes and padding: the mode axis is padded to a bucket (4, 24, 64, ... lanes: one program
serves every mode list up to that length), and the padding lanes, copies of the last listed
mode, must never be searched as modes nor enter the extreme CGR. And mode numbers of any size are
stored exactly in a sweep.

Scene: the thick neo-Hookean shell Ro = 2, Gv = 0.2, no load, whose critical ratios rise with m
up to m = 9: 0.279009 (m = 2), 0.384451 (4), 0.402922 (6), 0.405843 (7), 0.407090 (8), 0.407384 (9),
so every prefix of [2, 4, 6, 7, 8, 9] has its m_cr last - the mode the padding lanes copy, where
a padding lane counted as a mode would tie with it (gap 0) without changing the ratio.
"""

import numpy as np
import pytest
import xarray as xr
from scenes import THICK_NH

import egjax

THICK = THICK_NH
RISING = [2, 4, 6, 7, 8, 9]


def _single(sc, m):
    sol = egjax.critical_ratios(sc, [m])
    return {k: np.asarray(getattr(sol.critical, k))[0, 0] for k in ("ratio", "eta", "result", "lam_i", "eta_end")}


@pytest.fixture(scope="module")
def singles():
    sc = egjax.make_scene(**THICK)
    return {m: _single(sc, m) for m in RISING}


def expected_extreme(singles, modes):
    """Eq. 63 over a loop of single-mode calls (Gv < 1: the max), the gap to the runner-up."""
    r = np.array([singles[m]["ratio"] for m in modes])
    order = np.argsort(r)[::-1]
    gap = r[order[0]] - r[order[1]] if len(modes) > 1 else np.inf
    return r[order[0]], modes[order[0]], gap


@pytest.mark.parametrize("n", range(1, 7))
def test_extreme_over_every_list_length_across_the_first_bucket_boundary(singles, n):
    """Mode lists of 1 ... 6 modes (bucket 4 up to 4 modes, 24 beyond), m_cr the last listed:
    per-mode results, the extreme ratio, m_cr and the gap equal a loop of single-mode calls (to the
    solver's tolerance: a point's brackets are refined side by side and share the Riccati solve's
    steps, so a mode's root moves at 1e-11 with the other modes listed)."""
    modes = RISING[:n]
    sol = egjax.critical_ratios(egjax.make_scene(**THICK), modes)
    assert np.asarray(sol.critical.ratio).shape == (1, n)
    for j, m in enumerate(modes):
        for k in ("ratio", "eta", "lam_i"):
            got, want = float(np.asarray(getattr(sol.critical, k))[0, j]), float(singles[m][k])
            assert abs(got - want) <= 1e-10 * abs(want), (m, k, got, want)
        assert int(sol.critical.result[0, j]) == int(singles[m]["result"]) == 0
    ratio, m_cr, gap = expected_extreme(singles, modes)
    assert m_cr == modes[-1]
    assert egjax.status_name(sol.extreme.result[0]) == "ok" and int(sol.extreme.m[0]) == m_cr
    assert abs(float(sol.extreme.ratio[0]) - ratio) <= 1e-10 * ratio
    if n == 1:
        assert not np.isfinite(float(sol.extreme.gap[0]))  # no runner-up
    else:
        assert gap > 1e-5 and abs(float(sol.extreme.gap[0]) - gap) <= 1e-9 * ratio, (float(sol.extreme.gap[0]), gap)


def test_the_order_of_the_listed_modes_does_not_matter(singles):
    """The same five modes reversed (m_cr listed first, the padding copies the smallest ratio)."""
    modes = RISING[:5][::-1]
    sol = egjax.critical_ratios(egjax.make_scene(**THICK), modes)
    ratio, m_cr, gap = expected_extreme(singles, modes)
    assert int(sol.extreme.m[0]) == m_cr == 8
    assert abs(float(sol.extreme.ratio[0]) - ratio) <= 1e-10 * ratio
    assert abs(float(sol.extreme.gap[0]) - gap) <= 1e-9 * ratio
    # (to the solver's tolerance: the modes of a list share their Riccati solves)
    np.testing.assert_allclose(np.asarray(sol.critical.ratio[0]), [singles[m]["ratio"] for m in modes], rtol=1e-10)


@pytest.mark.parametrize("store", ["nc", "zarr"])
def test_a_sweep_stores_modes_above_127_exactly(tmp_path, store):
    """m = 130, 131 on the thick shell: at such m the critical ratio falls with m (towards the
    surface-instability limit), so m_cr = 130, a number an 8-bit integer cannot hold (it would
    read -126). The stored m_cr is the mode of the largest stored ratio, for the netCDF engine and
    the zarr store written by region."""
    cfg = {"scene": {"Gv": 0.2, "P": 0.0, "Jm": "inf", "Ro": 2.0, "V": 0.0},
           "grid": {"m": [131, 130]}, "output": {"path": str(tmp_path / f"big.{store}")}}
    ds = egjax.sweep(cfg, progress=False)
    if store == "zarr":
        ds = xr.open_zarr(tmp_path / "big.zarr", consolidated=False).load()
    assert list(ds.m.values) == [130, 131]
    assert np.all(ds.status.values == 0) and int(ds.extreme_status) == 0
    r = ds.ratio.values
    assert r[0] > r[1]
    assert int(ds.m_cr) == 130 == int(ds.m.values[np.argmax(r)])
    assert abs(float(ds.extreme_ratio) - r.max()) <= 1e-15
