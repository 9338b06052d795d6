"""The root-pair safeguard of the growth search (`_search.dip_rule`, the pair phase): a residual
that goes through zero and back between two grid points keeps its sign at the grid points, so a
sign test cannot see it; the safeguard looks for a pair where |residual| has a local minimum at
three consecutive grid points of one sign (golden section on |residual| until the sign changes)."""

import jax.numpy as jnp
import numpy as np
from reference import Model

import egjax
from egjax._search import dip_rule


def test_dip_rule_on_synthetic_residuals():
    """A parabola with two roots between grid points (0.42, 0.44 on a grid of step 0.1) dips at
    0.4 without a sign change: flagged; a monotone residual, a shallow minimum with pair_factor
    0.5 and a sign change are not (the sign test takes the last)."""
    x = np.array([0.3, 0.4, 0.5])
    def flag(f, factor=1.0):
        v = jnp.asarray(f(x))
        return bool(dip_rule(v[0], True, v[1], True, v[2], True, True, factor))

    pair = lambda t: (t - 0.43) ** 2 - 1e-4
    assert flag(pair) and flag(pair, 0.5)
    assert not flag(lambda t: 1.0 + t)  # monotone
    shallow = lambda t: 1.0 + (t - 0.4) ** 2
    assert flag(shallow) and not flag(shallow, 0.5)
    assert not flag(lambda t: t - 0.45)  # a sign change: a bracket, not a dip
    assert not flag(pair, 0.0)  # off
    v = jnp.asarray(pair(x))
    assert not bool(dip_rule(v[0], False, v[1], True, v[2], True, True, 1.0))  # an invalid point: no claim


def test_a_pair_between_coarse_grid_points_is_found():
    """The paper's Section 5.2 shell at Gv = 0.5, Vbar = 0.25 (paper convention): modes 9-11
    bifurcate twice within one interval of a 12-point grid. Without the safeguard that grid
    reports `no_bifurcation`; with it, the first roots of the default 48-point grid, to 1e-10,
    and mode 10's root is a root of the SciPy reference residual (brentq, to 1e-8)."""
    sc = egjax.make_scene(**dict(egjax.SECTION_52.params, Gv=0.5, V=0.25))
    modes = [9, 10, 11]
    fine = egjax.critical_ratios(sc, modes).critical
    off = egjax.critical_ratios(sc, modes, search=egjax.GrowthSearch(n_scan=12, pair_factor=0.0)).critical
    on = egjax.critical_ratios(sc, modes, search=egjax.GrowthSearch(n_scan=12)).critical
    assert [egjax.status_name(r) for r in off.result[0]] == ["no_bifurcation"] * 3
    assert [egjax.status_name(r) for r in on.result[0]] == ["ok"] * 3
    np.testing.assert_allclose(np.asarray(on.eta[0]), np.asarray(fine.eta[0]), rtol=1e-10, atol=0)
    p = egjax.SECTION_52.params
    md = Model(Ro=p["Ro"], P=p["P"], V=0.25, Gv=0.5, Jm=p["Jm"], alpha=p["alpha"], beta=p["beta"],
               convention="paper")
    eta = float(on.eta[0, 1])
    lo, hi = eta * (1 - 1e-6), eta * (1 + 1e-6)
    ref = md.critical_eta(10, lo, hi, md.follow(md.gamma_of(lo), lo, steps=60))
    assert abs(ref - eta) < 1e-8 * eta


def test_the_methods_without_a_normalised_residual_miss_the_pair_on_a_coarse_grid():
    """What docs/methods.md and the methods' docstrings state for the pair above on 12 scan points:
    `DeterminantShooting` and `OuterOrthonormal` carry a residual whose size falls along the path
    (no local minimum of |residual| at the grid points: `no_bifurcation`, a claim the default's
    roots refute), `InnerRiccati` meets a pole at the grid's last point (`riccati_blowup`);
    shooting finds the pair on the default grid. (Mode 10 of the three.)"""
    sc = egjax.make_scene(**dict(egjax.SECTION_52.params, Gv=0.5, V=0.25))
    coarse = egjax.GrowthSearch(n_scan=12)
    fine = egjax.critical_ratios(sc, [10]).critical
    expect = {egjax.DeterminantShooting(): "no_bifurcation", egjax.OuterOrthonormal(): "no_bifurcation",
              egjax.InnerRiccati(): "riccati_blowup"}
    for method, status in expect.items():
        c = egjax.critical_ratios(sc, [10], method=method, search=coarse).critical
        assert egjax.status_name(c.result[0, 0]) == status, type(method).__name__
    shot = egjax.critical_ratios(sc, [10], method=egjax.DeterminantShooting()).critical
    assert egjax.status_name(shot.result[0, 0]) == "ok"
    np.testing.assert_allclose(float(shot.eta[0, 0]), float(fine.eta[0, 0]), rtol=1e-8)
