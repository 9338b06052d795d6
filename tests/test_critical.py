"""Critical growth per mode and the extreme CGR (Eq. 59, 63)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from scenes import THICK

import egjax
from egjax import InnerRiccati, OuterRiccati, critical_ratios, make_scene, status_name

MODES = jnp.arange(2, 9)
# Section 5.2 (after Eq. 64): (Gv, Vbar, printed CGR, printed m_cr, 10-digit values of an independent re-derivation).
PAPER = [
    (0.5, 0.8, 0.57396, 4, 0.5739578344),
    (0.7, 0.9, 0.81605, 5, 0.8160495518),
    (0.9, 0.9, 0.95574, 5, 0.9557356668),
    (1.1, 0.1, 1.09105, 6, 1.0910534564),
    (1.3, 0.2, 1.22764, 6, 1.2276351352),
    (1.5, 0.3, 1.29414, 6, 1.2941435649),
]


def paper_scene(Gv, V, convention="paper"):
    return make_scene(Ro=1.1, P=-0.001, V=V, Gv=Gv, Jm=20.0, beta=0.1, alpha=0.0, convention=convention)


@pytest.mark.parametrize("Gv,V,cgr,mcr,ten", PAPER)
def test_paper_convention_reproduces_section_5_2(Gv, V, cgr, mcr, ten):
    sol = critical_ratios(paper_scene(Gv, V), MODES)
    assert status_name(sol.extreme.result[0]) == "ok"
    assert {status_name(c) for c in np.asarray(sol.critical.result).ravel()} <= {"ok", "no_bifurcation"}
    r = float(sol.extreme.ratio[0])
    assert abs(r - cgr) <= 5e-6  # the five printed digits
    assert abs(r - ten) <= 1e-9  # an independent re-derivation's 10 digits
    assert int(sol.extreme.m[0]) == mcr


@pytest.mark.parametrize("Gv,V", [(0.5, 0.8), (1.5, 0.3), (0.9, 0.9)])  # one structure: the same kernels
def test_consistent_model_does_not_bifurcate_at_paper_settings(Gv, V):
    """With the consistent moduli none of the six settings bifurcates up to eta = 100, for
    either voltage definition. In the consistent convention the paper's field (Eq. 29 voltage V) is
    the potential beta V (alpha = 0)."""
    sol = critical_ratios(paper_scene(Gv, 0.1 * V, "consistent"), MODES, eta_max=100.0)
    names = {status_name(c) for c in np.asarray(sol.critical.result).ravel()}
    assert names == {"no_bifurcation"}
    assert status_name(sol.extreme.result[0]) == "no_bifurcation" and np.isnan(float(sol.extreme.ratio[0]))


def test_consistent_voltage_beyond_pull_in_is_reported():
    """Vbar = 0.8 read as a potential difference with beta = 0.1 is far beyond pull-in of the ungrown
    shell (about 0.687 sqrt(beta) for a thin ideal dielectric): no equilibrium, explicitly."""
    sol = critical_ratios(paper_scene(0.5, 0.8, "consistent"), MODES)
    assert {status_name(c) for c in np.asarray(sol.critical.result).ravel()} == {"no_equilibrium"}




def test_thick_shell_bifurcates_and_inner_start_reports_its_poles():
    modes = jnp.arange(2, 13)
    out = critical_ratios(make_scene(**THICK), modes)
    assert np.all(np.asarray(out.critical.result) == 0)
    assert int(out.extreme.m[0]) == 8  # the value itself: test_reference (independent model, 1e-8)
    inn = critical_ratios(make_scene(**THICK), modes, method=InnerRiccati())
    res = np.asarray(inn.critical.result[0])
    ok = res == 0
    # Where the inner start works it agrees; where the impedance has a pole it says so.
    np.testing.assert_allclose(np.asarray(inn.critical.ratio[0])[ok], np.asarray(out.critical.ratio[0])[ok], rtol=1e-8)
    assert {status_name(c) for c in res[~ok]} == {"riccati_blowup"} and (~ok).sum() >= 5
    assert status_name(inn.extreme.result[0]) == "riccati_blowup" and np.isnan(float(inn.extreme.ratio[0]))


def test_isotropic_growth_never_bifurcates():
    sc = make_scene(Ro=1.5, Jm=20.0, V=0.0, P=0.0, Gv=1.0)
    sol = critical_ratios(sc, MODES)
    assert {status_name(c) for c in np.asarray(sol.critical.result).ravel()} == {"no_differential_growth"}
    # The free isotropically grown shell is stress free at every eta (lambda = eta): the residual is the
    # same non-zero number all along the path, for every mode, so it has no root.
    meth = OuterRiccati()
    vals = []
    for eta in (1.0, 1.5, 3.0):
        st = egjax.base_state(sc, eta, eta)
        vals.append(np.asarray(meth.residual(sc, st, MODES.astype(float)).value))
    vals = np.array(vals)
    np.testing.assert_allclose(vals, np.broadcast_to(vals[0], vals.shape), rtol=1e-7)
    assert np.all(np.abs(vals) > 1e-3)


def test_mechanical_4x4_agrees_with_6x6_at_zero_voltage():
    e4 = critical_ratios(make_scene(**THICK), jnp.array([6, 8]))
    e6 = critical_ratios(make_scene(**THICK, electric=True), jnp.array([6, 8]))
    np.testing.assert_allclose(e4.critical.eta, e6.critical.eta, rtol=1e-10)


def test_biot_surface_instability_limit():
    """Neo-Hookean, traction-free faces, strong area growth: the critical elastic hoop stretch at the
    inner (buckling) face tends to 0.666142 (a^3 = z, z^3 + z^2 + 3z - 1 = 0) like c/m. We check the
    root z, the monotone approach, the deviations ~2e-2 at m = 20 and ~1e-2 at m = 60, and a three-term
    extrapolation a(m) = a_inf + B/m + C/m^2 through m = 20, 40, 60 to 3e-3."""
    z = np.roots([1, 1, 3, -1])
    z = float(np.real(z[np.abs(np.imag(z)) < 1e-12][0]))
    a_biot = z ** (1 / 3)
    assert abs(a_biot - 0.666142) < 1e-6
    sc = make_scene(Ro=2.0, Jm=None, V=0.0, P=0.0, Gv=0.2)
    ms = [10, 20, 40, 60]
    a = []
    for m in ms:
        c = critical_ratios(sc, jnp.array([m])).critical
        assert int(c.result[0, 0]) == 0
        a.append(float(c.lam_i[0, 0] / c.eta[0, 0]))
    a = np.array(a)
    assert np.all(np.diff(a) < 0) and np.all(a > a_biot)
    assert 1.5e-2 < a[1] - a_biot < 3e-2 and 0.5e-2 < a[3] - a_biot < 1.5e-2
    M = np.array([[1, 1 / m, 1 / m**2] for m in ms[1:]])
    a_inf = np.linalg.solve(M, a[1:])[0]
    assert abs(a_inf - a_biot) < 3e-3


def test_default_tolerance_gives_eight_digits():
    sc = make_scene(**THICK)
    ref = critical_ratios(sc, jnp.array([8]), method=OuterRiccati(rtol=1e-13), rtol=1e-13)
    dflt = critical_ratios(sc, jnp.array([8]))
    r0, r1 = float(ref.critical.ratio[0, 0]), float(dflt.critical.ratio[0, 0])
    assert abs(r1 - r0) < 1e-9 * r0


@pytest.mark.slow
def test_tolerance_convergence():
    """Error of eta_cr against rtol: Tsit5 with a PID controller keeps the global error roughly
    proportional to rtol (local error per unit step ~ rtol), so each factor 100 in rtol buys about
    a factor 100 in eta_cr (we accept 10 to 1e4)."""
    sc = make_scene(**THICK)
    ref = float(critical_ratios(sc, jnp.array([8]), method=OuterRiccati(rtol=1e-13), rtol=1e-13).critical.eta[0, 0])
    errs = []
    for rtol in (1e-5, 1e-7, 1e-9):
        eta = float(critical_ratios(sc, jnp.array([8]), method=OuterRiccati(rtol=rtol), rtol=1e-13).critical.eta[0, 0])
        errs.append(abs(eta - ref) / ref)
    assert errs[0] > errs[1] > errs[2]
    for e0, e1 in zip(errs[:-1], errs[1:], strict=True):
        assert 10 < e0 / max(e1, 1e-16) < 1e4


def test_vmap_over_modes_and_voltages_equals_loop_and_does_not_recompile():
    from egjax import _programs

    sc = paper_scene(0.5, 0.8)
    Vs = jnp.array([0.6, 0.8])
    ms = jnp.array([3, 4])
    batched = critical_ratios(sc, ms, Vs)
    for i, V in enumerate(Vs):
        for j, m in enumerate(ms):
            one = critical_ratios(eqx.tree_at(lambda s: s.V, sc, V), jnp.array([m]), jnp.array([V]))
            # The batch's points share the Riccati solve's step size (`TabulatedRiccati`, each point at
            # least as accurate as alone): a point alone and in a batch agree to the solver's
            # tolerance (rtol 1e-10 for the Riccati equation, 1e-11 for the root), not bitwise.
            np.testing.assert_allclose(one.critical.eta[0, 0], batched.critical.eta[i, j], rtol=1e-10)
            ref = critical_ratios(eqx.tree_at(lambda s: s.V, sc, V), jnp.array([m]), jnp.array([V]),
                                  method=egjax.OuterRiccati())
            np.testing.assert_allclose(ref.critical.eta[0, 0], batched.critical.eta[i, j], rtol=1e-10)
    n = dict(_programs.TRACES)
    critical_ratios(sc, ms, jnp.array([0.7, 0.9]))  # new voltages
    critical_ratios(eqx.tree_at(lambda s: (s.P, s.electric.beta), sc, (jnp.asarray(-0.002), jnp.asarray(0.12))),
                    ms, jnp.array([0.7, 0.9]))  # new parameter values
    critical_ratios(sc, jnp.arange(2, 6), jnp.array([0.8]))  # another mode count in the same bucket (4)
    critical_ratios(eqx.tree_at(lambda s: s.Gv, sc, 1.3), ms, jnp.array([0.2]))  # a Python float for Gv
    assert _programs.TRACES == n
    # both conventions of one structure in one program (`share=True`, as the demo runs them), each
    # with its own numbers (the consistent model at Vbar = 0.1 against the paper's)
    scs = [eqx.tree_at(lambda s: (s.convention, s.V), sc, (c, jnp.asarray(0.1)))
           for c in (egjax.Paper(), egjax.Consistent())]
    both = egjax.solve_points(scs, ms, share=True)
    n = dict(_programs.TRACES)
    again = egjax.solve_points(scs[::-1], ms, share=True)
    assert _programs.TRACES == n
    assert not np.allclose(both["eta"][0], both["eta"][1], equal_nan=True)
    np.testing.assert_allclose(again["eta"][::-1], both["eta"], rtol=1e-10)
    np.testing.assert_allclose(both["eta"][0], critical_ratios(sc, ms, jnp.array([0.1])).critical.eta[0], rtol=1e-10)


def test_bad_modes_are_refused():
    with pytest.raises(ValueError, match="modes"):
        critical_ratios(paper_scene(0.5, 0.8), jnp.array([1, 2]))
