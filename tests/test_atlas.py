"""Failure atlas: where each bifurcation method fails, and what it then reports.

Every method, in every regime, either returns the reference critical ratio or a non-ok status
with a NaN ratio; never a wrong number. The reference is the independent NumPy/SciPy model of
`reference.py` (closed-form moduli, Stroh matrix typed from Appendix B, Riccati in r with DOP853,
base state by shooting, brentq), good to ~1e-10; methods are checked against it to 2e-9 (the
methods' own tolerance is rtol 1e-10 on the ODE). Where every method reports `no_bifurcation`,
the reference residual is checked to keep its sign along the path (so a model that never
bifurcates could not pass). The expected statuses are the atlas itself (README, "Methods and
where they fail"); they were measured, and each has a reason:

- inner start (paper's route): a pole of Z inside thick, area-growing shells -> riccati_blowup;
- determinant shooting: the r^(m+1) and r^-m solutions make the shot columns parallel for thick
  shells or high m -> precision_loss (cond(Y) x rtol too large);
- lambda form: lambda is constant through the unloaded ungrown shell (the path's start at
  P = 0, V = 0) -> singular_coordinate;
- orthonormal frame: stiff at m = 60 (electric/mechanical rows ~ kappa^2), the step budget runs
  out -> ode_failed;
- J_m = 0.02: the growth path reaches Gent locking (the admissible interval of lambda_i closes
  at eta = 1.04364) before any bifurcation -> gent_locking, at the end of the path; shooting and
  the orthonormal frame may fail first on the stiff state (precision_loss, ode_failed).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference import Model

import egjax
from egjax._api import critical_modes

METHODS = {
    "outer": egjax.OuterRiccati(),
    "inner": egjax.InnerRiccati(),
    "lambda": egjax.LambdaRiccati(),
    "shooting": egjax.DeterminantShooting(),
    "orthonormal": egjax.OuterOrthonormal(),
}
_F = {}


def solve(method, scene, m):
    """(ratio, status, eta, lambda_i) of mode m."""
    if method not in _F:
        _F[method] = jax.jit(lambda s, mm: critical_modes(s, mm, method=method, eta_max=20.0))
    c = _F[method](scene, jnp.asarray([m]))
    return float(c.ratio[0]), egjax.status_name(c.result[0]), float(c.eta[0]), float(c.lam_i[0])


def model(kw) -> Model:
    kw = dict(kw)
    electric = kw.get("V", 0.0) != 0.0
    return Model(**{k: v for k, v in kw.items()}, electric=electric)


def reference(kw, m, eta, li):
    """The independent model's root in [eta (1 - 2e-3), eta (1 + 2e-3)] (brentq: raises without a
    sign change there, so it also confirms the bracket)."""
    return model(kw).critical_ratio(m, eta * (1 - 2e-3), eta * (1 + 2e-3), li * (1 - 2e-3))


def reference_never_changes_sign(kw, m, eta_max=20.0, n=16):
    """The reference residual of mode m on n points of the growth path up to eta_max, one sign."""
    md = model(kw)
    li, e_prev, signs = md.follow(1.0, 1.0, steps=8), 1.0, set()
    rho_end = eta_max / md.gamma_of(eta_max)
    for rho in 1 + (rho_end - 1) * np.linspace(0, 1, n):
        e = rho * (1 - md.Gv) / (rho - md.Gv) if rho < 1 else 1.0
        li = md.base_state(md.gamma_of(e), e, li * e / e_prev, width=0.01)
        e_prev = e
        signs.add(np.sign(md.residual(li, md.gamma_of(e), e, m, rtol=1e-8)))
    return len(signs) == 1


OK, BLOW, LOSS, SING, ODE, LOCK, NOB = ("ok", "riccati_blowup", "precision_loss", "singular_coordinate", "ode_failed",
                                        "gent_locking", "no_bifurcation")
# regime -> (scene, m, expected status per method: outer, inner, lambda, shooting, orthonormal)
ATLAS = {
    "high_m_60": (dict(Ro=2.0, P=-0.001, Gv=0.2), 60, (OK, BLOW, OK, LOSS, ODE)),
    "thick_Ro3": (dict(Ro=3.0, P=-0.001, Gv=0.2), 8, (OK, BLOW, OK, LOSS, OK)),
    "near_homogeneous_start": (dict(Ro=2.0, P=0.0, Gv=0.2), 8, (OK, BLOW, SING, LOSS, OK)),
    "thin_Ro1.02": (dict(Ro=1.02, P=-0.001, Gv=0.2), 8, (NOB,) * 5),
    "stiff_Jm2": (dict(Ro=2.0, P=-0.001, Gv=0.2, Jm=2.0), 8, (OK, BLOW, OK, LOSS, OK)),
    # shooting: precision_loss where a scan point falls on the stiff state before the locking end,
    # gent_locking where none does (the grid of the growth search decides; both are true statements)
    "tiny_Jm0.02": (dict(Ro=2.0, P=-0.001, Gv=0.2, Jm=0.02), 8, (LOCK, LOCK, LOCK, (LOSS, LOCK), (LOCK, ODE))),
}


def _kw(kw):
    return dict(dict(V=0.0, Jm=20.0), **kw)


def _scene(kw):
    return egjax.make_scene(**_kw(kw))


# slow (suite budget): m = 60 (108 s: the reference's DOP853 at m = 60 and every method's stiff
# solve) and J_m = 0.02 (59 s: the failing methods run to their budgets); the default suite keeps
# the four other regimes, and the default method's check below keeps J_m = 0.02 with its
# independent locking closure
SLOW_ATLAS = ("high_m_60", "tiny_Jm0.02")


@pytest.mark.parametrize("regime", [pytest.param(k, marks=pytest.mark.slow) if k in SLOW_ATLAS else k
                                    for k in ATLAS])
def test_atlas_mechanical(regime):
    kw, m, expected = ATLAS[regime]
    sc = _scene(kw)
    got = {name: solve(meth, sc, m) for name, meth in METHODS.items()}
    default = got["outer"]
    ref = None
    if default[1] == OK:
        ref = reference(_kw(kw), m, default[2], default[3])
    elif set(expected) == {NOB}:
        assert reference_never_changes_sign(_kw(kw), m)
    for (name, (r, status, _, _)), want in zip(got.items(), expected, strict=True):
        # a tuple: either status is right (the stiff frame may or may not exhaust its step budget
        # before the path reaches the locking limit, depending on where the grid puts its points)
        assert status in (want if isinstance(want, tuple) else (want,)), (regime, name, status, want)
        if status == OK:
            assert ref is not None and abs(r - ref) <= 2e-9 * abs(ref), (regime, name, r, ref)
        else:
            assert np.isnan(r)
    if default[1] == LOCK:
        end = float(egjax.critical_ratios(sc, [m]).critical.eta_end[0, 0])
        close = locking_closure(_kw(kw))
        assert close * (1 - 1e-3) <= end <= close, (end, close)


def locking_closure(kw):
    """The growth eta at which no lambda_i keeps both faces below the Gent locking stretch: with
    a = lambda/eta, a_o^3 = (a_i^3 - rho)/Ro^3 + rho (rho = gamma/eta), and a^-4 + 2 a^2 - 3 = J_m at
    the limits a_min < 1 < a_max (typed here with NumPy, independently of egjax)."""
    import scipy.optimize as so

    Jm, Ro, Gv = kw["Jm"], kw["Ro"], kw["Gv"]
    r = np.roots([2.0, -(3.0 + Jm), 0.0, 1.0])
    amin, amax = np.sqrt(np.sort(r[(abs(r.imag) < 1e-12) & (r.real > 0)].real))

    def width(eta):
        rho = ((eta - 1) / Gv + 1) / eta
        inv = lambda ao: np.cbrt(max(Ro**3 * (ao**3 - rho) + rho, 0.0))
        return min(amax, inv(amax)) - max(amin, inv(amin))

    return so.brentq(width, 1.0 + 1e-12, 100.0)


def test_unloaded_critical_ratio_does_not_depend_on_the_path():
    """P = V = 0: the state depends on gamma/eta only (scale invariance), so the critical ratio
    eta/gamma is the same for every growth path Gv below it (found on the consistent-model figure)."""
    a = solve(METHODS["outer"], _scene(dict(Ro=2.0, P=0.0, Gv=0.2)), 8)[:2]
    b = solve(METHODS["outer"], _scene(dict(Ro=2.0, P=0.0, Gv=0.35)), 8)[:2]
    assert a[1] == b[1] == OK and abs(a[0] - b[0]) <= 1e-9 * a[0]
    c = solve(METHODS["outer"], _scene(dict(Ro=2.0, P=0.0, Gv=0.45)), 8)[:2]  # Gv above the CGR: never reached
    assert c[1] == NOB and a[0] < 0.45


def test_isotropic_growth_is_refused_by_every_method():
    sc = _scene(dict(Ro=2.0, P=-0.001, Gv=1.0))
    for meth in METHODS.values():
        r, status, _, _ = solve(meth, sc, 8)
        assert status == "no_differential_growth" and np.isnan(r)


def test_lambda_form_equals_outer_riccati_residual_where_regular():
    """Same function in another coordinate: det(Z(r_i) - Z_i) agrees (not just its root)."""
    sc = _scene(dict(Ro=2.0, P=-0.001, Gv=0.2))
    st = egjax.base_state(sc, 3.0, 1.4)
    m = jnp.arange(2.0, 12.0)
    a = egjax.OuterRiccati(rtol=1e-12).residual(sc, st, m)
    b = egjax.LambdaRiccati(rtol=1e-12).residual(sc, st, m)
    assert bool(jnp.all(a.ok)) and bool(jnp.all(b.ok))
    np.testing.assert_allclose(b.value, a.value, rtol=1e-8)
    homog = egjax.base_state(_scene(dict(Ro=2.0, P=0.0, Gv=0.2)), 1.3, 1.3)  # isotropic: lambda = 1.3 throughout
    r = egjax.LambdaRiccati().residual(sc, homog, m)
    assert not bool(jnp.any(r.ok)) and {egjax.status_name(c) for c in np.asarray(r.result)} == {SING}


def pull_in_voltage(kw):
    """Vbar at the fold of the ungrown shell's V(lambda_i) curve at P = 0, from the reference model:
    P(lambda_i, V) = p0 - (p0 - p1) V^2 (E linear in D), maximised over lambda_i."""
    import scipy.optimize as so

    md = model(dict(kw, V=1.0))

    def V_of(li):
        p0 = md.outer_traction(li, 1.0, 1.0, P=0.0, V=0.0)
        p1 = md.outer_traction(li, 1.0, 1.0, P=0.0, V=1.0)
        return np.sqrt(p0 / (p0 - p1))

    res = so.minimize_scalar(lambda li: -V_of(li), bounds=(1.05, 3.0), method="bounded", options=dict(xatol=1e-9))
    return -res.fun


PULL_IN = dict(Ro=2.0, P=0.0, Gv=0.2, beta=0.5, convention="consistent")
ELECTRIC = {
    # paper convention, Section 5.2 settings, thin shell
    # (slow: 80 s; every method ok; the thin mechanical case and the paper's Ro = 1.1 values stay
    # in the default suite)
    "thin_Ro1.02_paper": (dict(Ro=1.02, P=-0.001, Gv=0.5, V=0.8, convention="paper"), 4, (OK, OK, OK, OK, OK), True),
    # consistent model, Ro = 2, beta = 0.5, at 0.95 of the ungrown shell's pull-in voltage (the
    # reference's fold: 0.48419), a thick shell with the field
    # (slow: 123 s, five programs of the electric structure; the default method's check below
    # keeps this regime against the reference method and the independent reference)
    "near_pull_in": (dict(PULL_IN, V="0.95 pull-in"), 8, (OK, BLOW, OK, LOSS, OK), True),
    # shooting reported root_failed here with an earlier search; its root is now accepted, so
    # the number must equal the reference's (2e-9) like every ok result
    "high_m_40_paper": (dict(Ro=1.1, P=-0.001, Gv=0.5, V=0.8, convention="paper"), 40,
                        (OK, BLOW, OK, OK, ODE), True),
    "Jm0.02_paper": (dict(Ro=1.1, P=-0.001, Gv=1.1, V=0.1, Jm=0.02, convention="paper"), 6, (OK,) * 5, True),
}


def test_pull_in_voltage_of_the_reference():
    """The fold the near-pull-in case is placed against (lambda_i = 1.7508 at Vbar = 0.48419)."""
    assert abs(pull_in_voltage(dict(PULL_IN, Jm=20.0, alpha=0.0)) - 0.48419) < 5e-5


@pytest.mark.parametrize("regime", [pytest.param(k, marks=pytest.mark.slow) if v[3] else k
                                    for k, v in ELECTRIC.items()])
def test_atlas_electric(regime):
    kw, m, expected, _ = ELECTRIC[regime]
    kw = dict(dict(Jm=20.0, beta=0.1, alpha=0.0), **kw)
    if kw["V"] == "0.95 pull-in":
        kw["V"] = 0.95 * pull_in_voltage(kw)
    sc = egjax.make_scene(**kw)
    got = {name: solve(meth, sc, m) for name, meth in METHODS.items()}
    assert got["outer"][1] == OK
    ref = reference(kw, m, got["outer"][2], got["outer"][3])
    for (name, (r, status, _, _)), want in zip(got.items(), expected, strict=True):
        assert status == want, (regime, name, status, want)
        if status == OK:
            assert abs(r - ref) <= 2e-9 * abs(ref), (regime, name, r, ref)
        else:
            assert np.isnan(r)


def test_default_near_pull_in_reports_ok_or_no_equilibrium():
    """Just below / above the ungrown shell's pull-in voltage (consistent, Ro = 1.1, beta = 0.1):
    below, the default gives the reference number; above, `no_equilibrium` - never a number."""
    for V, want in ((0.16, None), (0.4, "no_equilibrium")):
        kw = dict(Ro=1.1, P=-0.001, V=V, Gv=0.5, Jm=20.0, beta=0.1, convention="consistent")
        r, status, eta, li = solve(METHODS["outer"], egjax.make_scene(**kw), 4)
        if want is not None:
            assert status == want and np.isnan(r)
        else:
            assert status in (OK, NOB)
            if status == OK:
                assert abs(r - reference(kw, 4, eta, li)) <= 2e-9 * r


def _default(scene, m):
    """(ratio, status, eta_end) of mode m from the API's default method (`TabulatedRiccati`, finer tables
    and `OuterRiccati` where a table is coarse)."""
    out = egjax.solve_point(scene, [m], search=egjax.GrowthSearch(eta_max=20.0))
    return float(out["ratio"][0]), egjax.status_name(out["result"][0]), float(out["eta_end"][0])


@pytest.mark.parametrize("regime", [k if k in ("thick_Ro3", "tiny_Jm0.02", "near_pull_in") else
                                    pytest.param(k, marks=pytest.mark.slow)
                                    for k in [k for k in ATLAS if k != "thin_Ro1.02"] + ["near_pull_in"]])
def test_atlas_default_method_is_the_reference_methods_equal(regime):
    """The fast default gives the reference method's status in every regime of the atlas, and
    where that is ok the independent reference's number to 2e-9 (the thin no-bifurcation row is
    `test_tabulated`'s)."""
    if regime in ATLAS:
        kw = _kw(ATLAS[regime][0])
        m = ATLAS[regime][1]
    else:
        kw = dict(dict(Jm=20.0, beta=0.1, alpha=0.0), **ELECTRIC[regime][0])
        kw["V"] = 0.95 * pull_in_voltage(kw)
        m = ELECTRIC[regime][1]
    sc = egjax.make_scene(**kw)
    r_out, s_out, eta, li = solve(METHODS["outer"], sc, m)
    r, status, end = _default(sc, m)
    assert status == s_out, (regime, status, s_out)
    if status == OK:
        assert abs(r - reference(kw, m, eta, li)) <= 2e-9 * abs(r), (regime, r)
    else:
        assert np.isnan(r)
    if status == LOCK:  # the end of the path is where the admissible interval closes (typed here)
        close = locking_closure(kw)
        assert close * (1 - 1e-3) <= end <= close, (end, close)
