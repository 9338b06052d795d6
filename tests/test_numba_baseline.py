"""The Numba peer of the benchmarks (`benchmarks/numba_baseline.py`) against the SciPy one.

Runs only where numba is installed (`pip install -e ".[bench]"`); the default suite does not need
it. The two scripts are written independently (a hand-written DOP853, Gauss-Legendre quadrature and
brentq against `solve_ivp`, `quad` and `brentq`), so agreement checks the port, which the
benchmark's speed ratios rely on.
"""

import math
import os
import sys
import tempfile

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))

import scipy_baseline as sb


@pytest.fixture(scope="module")
def nb():
    """The Numba script, or a skip (inside the tests, so that the file still collects its tests and a
    run without numba exits 0, not pytest's 5 for "nothing collected")."""
    os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(tempfile.gettempdir(), "egjax-test-numba-cache"))
    pytest.importorskip("numba")
    import numba_baseline

    return numba_baseline


def test_dop853_tableau_is_scipys(nb):
    from scipy.integrate._ivp import dop853_coefficients as dc

    n = dc.N_STAGES
    np.testing.assert_array_equal(nb.DOP_A[:n], dc.A[:n, :n])
    np.testing.assert_array_equal(nb.DOP_B, dc.B)
    np.testing.assert_array_equal(nb.DOP_C, dc.C[:n])
    np.testing.assert_array_equal(nb.DOP_E3, dc.E3)
    np.testing.assert_array_equal(nb.DOP_E5, dc.E5)


@pytest.mark.parametrize("convention, V", [("paper", 0.8), ("consistent", 0.1)])
def test_stroh_matrix_and_rhs_match_scipy(nb, convention, V):
    """The Stroh coefficients and the written-out Riccati right-hand side (all modes, tau_rr) against
    scipy_baseline's matrices and its dense products dZ = G21 + G22 Z - Z G11 - Z G12 Z."""
    Gv, e, R, tau = 0.5, 3.0, 1.04, -0.02
    sh = sb.Shell(Gv=Gv, V=V, convention=convention)
    par = nb.make_par(Gv, convention)
    g = sh.gamma(e)
    li = sh.follow(g, e, V)
    c = sh.c_of(li, g, e, V)
    C_sp, dl_sp = sh.coefficients(R, li, g, e, c, tau)
    np.testing.assert_allclose(nb.stroh_matrices(R, li, g, e, c, tau, par), C_sp, rtol=1e-13, atol=1e-13)
    modes = np.array([2.0, 5.0, 11.0])
    kap = np.sqrt(modes * (modes + 1))
    rng = np.random.default_rng(0)
    Z = rng.normal(size=(3, 3, 3))
    y = np.append(Z.ravel(), tau)
    dy = np.empty_like(y)
    nb.riccati_rhs(np.log(R), y, dy, li, g, e, c, kap, np.full(3, 1e9), par)
    G = C_sp[0] + kap[:, None, None] * (C_sp[1] + kap[:, None, None] * C_sp[2])
    G11, G12, G21, G22 = G[:, :3, :3], G[:, :3, 3:], G[:, 3:, :3], G[:, 3:, 3:]
    ref = dl_sp * (G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z)
    np.testing.assert_allclose(dy[:-1].reshape(3, 3, 3), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert dy[-1] == pytest.approx(dl_sp * 2 * sh.hoop(R, li, g, e, c)[0], rel=1e-13)


@pytest.mark.parametrize("convention, V", [("paper", 0.8), ("consistent", 0.1)])
def test_base_state_and_residual_match_scipy(nb, convention, V):
    """The continuation's lambda_i (Gauss-Legendre + Brent against quad + brentq) and the all-mode
    Riccati residual (the hand-written DOP853 against solve_ivp, same tolerances) at one state
    (the consistent model holds no state at V = 0.8 there: both scripts say so, NaN)."""
    Gv, e = 0.5, 3.0
    sh = sb.Shell(Gv=Gv, V=V, convention=convention)
    par = nb.make_par(Gv, convention)
    g = sh.gamma(e)
    li_sp, li_nb = sh.follow(g, e, V), nb.follow(g, e, V, par)
    assert math.isfinite(li_sp) and li_nb == pytest.approx(li_sp, rel=1e-12)
    modes = [2, 4, 8, 12]
    stats = np.zeros(4, np.int64)
    r_nb = nb.riccati_residual(li_sp, g, e, V, np.asarray(modes, float), 1e-8, par, stats)
    r_sp = sh.residual(li_sp, g, e, V, modes, 1e-8)
    # the same steps of the same method: agreement far below the tolerance
    np.testing.assert_allclose(r_nb, r_sp, rtol=1e-9)
    assert stats[nb.N_SOLVES] == 1 and stats[nb.N_STEPS] > 0


def test_critical_matches_scipy_one_point(nb):
    """One point of the search (modes 2 and 4, rtol 1e-8): same statuses, ratios to the root tolerance."""
    sh = sb.Shell(Gv=0.5, V=0.8, convention="paper")
    ref = sh.critical(0.8, [2, 4], rtol=1e-8)
    st, ra = nb.critical(0.8, np.array([2.0, 4.0]), 1e-8, 1e-6, nb.make_par(0.5, "paper"), np.zeros(4, np.int64))
    assert [nb.STATUS[s] for s in st] == [s for s, _ in ref]
    for r, (_, r_sp) in zip(ra, ref, strict=True):
        assert math.isfinite(r) and r == pytest.approx(r_sp, rel=1e-9)


def test_no_equilibrium_agrees(nb):
    """Where the consistent model holds no state (Gv = 0.5, V = 0.8, eta = 3) both scripts say so."""
    sh = sb.Shell(Gv=0.5, V=0.8, convention="consistent")
    assert math.isnan(sh.follow(sh.gamma(3.0), 3.0, 0.8))
    assert math.isnan(nb.follow(sh.gamma(3.0), 3.0, 0.8, nb.make_par(0.5, "consistent")))


@pytest.mark.parametrize("Gv", [0.05, 0.3, 0.5, 0.5778, 0.8, 1.3, 2.0])
def test_both_peers_scan_egjax_s_grid(Gv):
    """The peers search the same growth path as egjax: the same grid points up to the same end
    (`GrowthSearch.grid`; for Gv < 1/2 the end lies within rho_margin Gv of the asymptote, not
    rho_margin (1 - Gv): a peer with the latter stopped at eta = 30.7 where egjax searches to 70.7
    at Gv = 0.3 and reported `no_bifurcation` for roots beyond)."""
    import types

    from egjax._search import GrowthSearch

    ref = GrowthSearch().grid(types.SimpleNamespace(Gv=np.float64(Gv)))
    np.testing.assert_allclose(sb.Shell(Gv=Gv).grid(), ref, rtol=1e-13)
    try:
        import numba_baseline as nbl
    except ImportError:  # numba not installed: the SciPy script's grid is checked
        return
    np.testing.assert_allclose(nbl.grid(Gv), ref, rtol=1e-13)
