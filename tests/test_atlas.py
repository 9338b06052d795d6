"""Failure atlas: where each bifurcation method fails, and what it then reports.

Every method, in every regime, either returns the reference critical ratio (to 1e-9 relative) or a
non-ok status with a NaN ratio; never a wrong number. The reference is the lambda-form Riccati
(Eq. 54) with Dopri8 at rtol 1e-12 - a different coordinate and solver from the default - and,
where the lambda form is singular, the orthonormal frame. The expected statuses are the atlas
itself (README, "Methods and where they fail"); they were measured, and each has a reason:

- inner start (paper's route): a pole of Z inside thick, area-growing shells -> riccati_blowup;
- determinant shooting: the r^(m+1) and r^-m solutions make the shot columns parallel for thick
  shells or high m -> precision_loss (cond(Y) x rtol too large);
- lambda form: lambda is constant through the unloaded ungrown shell (the path's start at
  P = 0, V = 0) -> singular_coordinate;
- orthonormal frame: stiff at m = 60 (electric/mechanical rows ~ kappa^2), the step budget runs
  out -> ode_failed;
- J_m = 0.02 and 0.5: the base state reaches Gent locking before any bifurcation -> gent_locking.
"""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import egjax
from egjax._critical import critical_modes

METHODS = {
    "outer": egjax.OuterRiccati(),
    "inner": egjax.InnerRiccati(),
    "lambda": egjax.LambdaRiccati(),
    "shooting": egjax.DeterminantShooting(),
    "orthonormal": egjax.OuterOrthonormal(),
}
REF = egjax.LambdaRiccati(solver=diffrax.Dopri8(), rtol=1e-12, atol=1e-14)
_F = {}


def solve(method, scene, m):
    if method not in _F:
        _F[method] = jax.jit(lambda s, mm: critical_modes(s, mm, method=method, eta_max=20.0))
    c = _F[method](scene, jnp.asarray([m]))
    return float(c.ratio[0]), egjax.status_name(c.result[0])


OK, BLOW, LOSS, SING, ODE, LOCK, NOB = ("ok", "riccati_blowup", "precision_loss", "singular_coordinate", "ode_failed",
                                        "gent_locking", "no_bifurcation")
# regime -> (scene, m, expected status per method: outer, inner, lambda, shooting, orthonormal)
ATLAS = {
    "high_m_60": (dict(Ro=2.0, P=-0.001, Gv=0.2), 60, (OK, BLOW, OK, LOSS, ODE)),
    "thick_Ro3": (dict(Ro=3.0, P=-0.001, Gv=0.2), 8, (OK, BLOW, OK, LOSS, OK)),
    "near_homogeneous_start": (dict(Ro=2.0, P=0.0, Gv=0.2), 8, (OK, BLOW, SING, LOSS, OK)),
    "thin_Ro1.02": (dict(Ro=1.02, P=-0.001, Gv=0.2), 8, (NOB,) * 5),
    "stiff_Jm2": (dict(Ro=2.0, P=-0.001, Gv=0.2, Jm=2.0), 8, (OK, BLOW, OK, LOSS, OK)),
    "tiny_Jm0.02": (dict(Ro=2.0, P=-0.001, Gv=0.2, Jm=0.02), 8, (LOCK,) * 5),
}


def _scene(kw):
    return egjax.make_scene(**dict(dict(V=0.0, Jm=20.0), **kw))


@pytest.mark.parametrize("regime", list(ATLAS))
def test_atlas_mechanical(regime):
    kw, m, expected = ATLAS[regime]
    sc = _scene(kw)
    ref, ref_status = solve(REF, sc, m)
    if ref_status != OK:
        ref, ref_status = solve(egjax.OuterOrthonormal(rtol=1e-12, atol=1e-14), sc, m)
    got = {name: solve(meth, sc, m) for name, meth in METHODS.items()}
    for (name, (r, status)), want in zip(got.items(), expected):
        assert status == want, (regime, name, status, want)
        if status == OK:
            assert ref_status == OK and abs(r - ref) <= 1e-9 * abs(ref), (regime, name, r, ref)
        else:
            assert np.isnan(r)
    if ref_status == OK:  # the default never fails where a bifurcation exists
        assert got["outer"][1] == OK


def test_unloaded_critical_ratio_does_not_depend_on_the_path():
    """P = V = 0: the state depends on gamma/eta only (scale invariance), so the critical ratio
    eta/gamma is the same for every growth path Gv below it (found on the consistent-model figure)."""
    a = solve(METHODS["outer"], _scene(dict(Ro=2.0, P=0.0, Gv=0.2)), 8)
    b = solve(METHODS["outer"], _scene(dict(Ro=2.0, P=0.0, Gv=0.35)), 8)
    assert a[1] == b[1] == OK and abs(a[0] - b[0]) <= 1e-9 * a[0]
    c = solve(METHODS["outer"], _scene(dict(Ro=2.0, P=0.0, Gv=0.45)), 8)  # Gv above the CGR: never reached
    assert c[1] == NOB and a[0] < 0.45


def test_isotropic_growth_is_refused_by_every_method():
    sc = _scene(dict(Ro=2.0, P=-0.001, Gv=1.0))
    for meth in METHODS.values():
        r, status = solve(meth, sc, 8)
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
    assert not bool(jnp.any(r.ok)) and {egjax.status_name(c) for c in np.asarray(r.code)} == {SING}


ELECTRIC = {
    # paper convention, Section 5.2 settings
    "thin_Ro1.02_paper": (dict(Ro=1.02, P=-0.001, Gv=0.5, V=0.8, convention="paper"), 4, (OK, OK, OK, OK, OK)),
    "high_m_40_paper": (dict(Ro=1.1, P=-0.001, Gv=0.5, V=0.8, convention="paper"), 40,
                        (OK, BLOW, OK, "root_failed", ODE)),
    "Jm0.02_paper": (dict(Ro=1.1, P=-0.001, Gv=1.1, V=0.1, Jm=0.02, convention="paper"), 6, (OK,) * 5),
    # consistent model, Ro = 2, beta = 0.5: the ungrown shell's pull-in voltage is 0.46215
    "near_pull_in": (dict(Ro=2.0, P=0.0, Gv=0.2, V=0.999 * 0.46215, beta=0.5, convention="consistent"), 8,
                     (OK, BLOW, OK, LOSS, OK)),
}


@pytest.mark.slow
@pytest.mark.parametrize("regime", list(ELECTRIC))
def test_atlas_electric(regime):
    kw, m, expected = ELECTRIC[regime]
    sc = egjax.make_scene(**dict(dict(Jm=20.0, beta=0.1), **kw))
    ref, ref_status = solve(REF, sc, m)
    assert ref_status == OK
    for (name, meth), want in zip(METHODS.items(), expected):
        r, status = solve(meth, sc, m)
        assert status == want, (regime, name, status, want)
        if status == OK:
            assert abs(r - ref) <= 1e-9 * abs(ref), (regime, name, r, ref)


def test_default_near_pull_in_reports_ok_or_no_equilibrium():
    """Just below / above the ungrown shell's pull-in voltage (consistent, Ro = 1.1, beta = 0.1):
    below, the default gives the reference number; above, `no_equilibrium` - never a number."""
    for V, want in ((0.16, None), (0.4, "no_equilibrium")):
        sc = egjax.make_scene(Ro=1.1, P=-0.001, V=V, Gv=0.5, Jm=20.0, beta=0.1, convention="consistent")
        r, status = solve(METHODS["outer"], sc, 4)
        if want is not None:
            assert status == want and np.isnan(r)
        else:
            assert status in (OK, NOB)
            if status == OK:
                ref, rs = solve(REF, sc, 4)
                assert rs == OK and abs(r - ref) <= 1e-9 * ref
