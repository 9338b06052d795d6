"""Base state (Eq. 16-34): closed forms, an independent ODE integration, limits, conventions, transforms."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate as si
from helpers import gent_derivatives

import egjax
from egjax import base_state, make_scene, pressure_voltage, profile, voltage_for_stretch


def test_neo_hookean_ungrown_closed_form():
    sc = make_scene(Ro=1.7, Jm=None, V=0.0)
    for li in (0.8, 1.1, 1.6, 2.4):
        lo = np.cbrt(li**3 + 1.7**3 - 1) / 1.7
        exact = 2 / lo + 1 / (2 * lo**4) - 2 / li - 1 / (2 * li**4)
        assert abs(float(pressure_voltage(sc, jnp.asarray(li), 1.0, 1.0)) - exact) < 1e-13


@pytest.mark.parametrize("conv,alpha", [("consistent", 0.0), ("consistent", 0.4), ("paper", 0.0)])
@pytest.mark.parametrize("Jm", [None, 8.0])
def test_profile_matches_direct_ode_integration(conv, alpha, Jm):
    """d tau_rr/dr = 2 (tau_tt - tau_rr)/r with D_r = c/r^2, integrated by SciPy in r (closed-form stresses)."""
    sc = make_scene(Ro=1.6, Jm=Jm, V=0.15, P=0.04, alpha=alpha, beta=0.5, convention=conv)
    g, e = 1.15, 1.05
    st = base_state(sc, g, e)
    assert int(st.result) == 0
    Jg = g * e**2
    li, c = float(st.lam_i), float(st.c)

    def hoop(r):
        R = np.cbrt((r**3 - li**3) / Jg + 1)
        a = r / R / e
        W1, _ = gent_derivatives(a**-4 + 2 * a**2, Jm)
        return 2 * W1 * (a**2 - a**-4) - 0.5 * (c / r**2) ** 2

    r_o = np.cbrt(li**3 + Jg * (1.6**3 - 1))
    prof = profile(sc, st, n=9)
    r = np.asarray(prof["r"])
    assert abs(r[0] - li) < 1e-14 and abs(r[-1] - r_o) < 1e-12
    sol = si.solve_ivp(lambda rr, y: [2 * hoop(rr) / rr], (r[0], r[-1]), [-0.04], t_eval=r, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(np.asarray(prof["tau_rr"]), sol.y[0], atol=1e-10)
    assert abs(sol.y[0][-1]) < 1e-10  # traction-free outer face
    np.testing.assert_allclose(np.asarray(prof["tau_tt"]) - np.asarray(prof["tau_rr"]), hoop(r), atol=1e-12)
    # Eq. 34: D_R = lambda^2 D_r = c/R^2
    np.testing.assert_allclose(np.asarray(prof["D_R"]), np.asarray(prof["lambda"]) ** 2 * np.asarray(prof["D_r"]),
                               rtol=1e-13)
    if conv == "paper":  # Eq. 29: V (Ro - 1) = c (1/r_i - 1/r_o)
        assert abs(c * (1 / li - 1 / r_o) - 0.15 * 0.6) < 1e-12
    else:  # constitutive: V (Ro - 1) = int (alpha a^4 + beta) c / r^2 dr
        def e_r(rr):
            R = np.cbrt((rr**3 - li**3) / Jg + 1)
            a = rr / R / e
            return (alpha * a**4 + 0.5) * c / rr**2
        assert abs(si.quad(e_r, li, r_o, epsabs=1e-14, epsrel=1e-13)[0] - 0.15 * 0.6) < 1e-11


def test_eq32_voltage_closed_form():
    """Paper convention: Eq. 32 with the lambda-integral of Eq. 27 evaluated independently (SciPy quad)."""
    beta, Ro, g, e, P = 0.3, 1.4, 1.1, 1.2, 0.02
    sc = make_scene(Ro=Ro, Jm=12.0, V=0.2, P=P, beta=beta, convention="paper")
    st = base_state(sc, g, e)
    li, lo = float(st.lam_i), float(st.lam_o)
    Jg = g * e**2

    def w_lam(lam):  # d omega / d lambda for Gent at a = lam/eta
        a = lam / e
        W1, _ = gent_derivatives(a**-4 + 2 * a**2, 12.0)
        return W1 * (4 * a - 4 * a**-5) / e

    Pm = si.quad(lambda lam: w_lam(lam) * Jg / (Jg - lam**3), li, lo, epsabs=1e-14, epsrel=1e-13)[0]
    rbar = lo * Ro / li
    V = li * rbar / (Ro - 1) * np.sqrt(2 / beta * (rbar - 1) / (rbar**3 + rbar**2 + rbar + 1) * (Pm - P))
    assert abs(V - 0.2) < 1e-10


def test_isotropic_growth_is_stress_free():
    sc = make_scene(Ro=1.8, Jm=5.0, V=0.0, P=0.0)
    st = base_state(sc, 1.3, 1.3)
    prof = profile(sc, st, n=7)
    np.testing.assert_allclose(prof["lambda"], 1.3, atol=1e-12)
    np.testing.assert_allclose(prof["tau_rr"], 0.0, atol=1e-12)
    np.testing.assert_allclose(prof["tau_tt"], 0.0, atol=1e-12)


def test_thin_shell_membrane_pressure_maximum():
    h = 1e-4
    sc = make_scene(Ro=1 + h, Jm=None, V=0.0)
    lam = jnp.linspace(1.30, 1.46, 801)
    P = jax.vmap(lambda l: pressure_voltage(sc, l, 1.0, 1.0))(lam) / h
    k = int(jnp.argmax(P))
    assert abs(float(P[k]) - 1.23946) < 5e-4
    assert abs(float(lam[k]) - 7 ** (1 / 6)) < 2e-3


def test_thin_ideal_dielectric_pull_in_peak():
    """beta = 1, alpha = 0, neo-Hookean, Pbar = 0 (consistent convention): peak 0.68736 at 2^(1/3)."""
    sc = make_scene(Ro=1 + 1e-4, Jm=None, V=0.5, P=0.0, alpha=0.0, beta=1.0)
    lam = jnp.linspace(1.2, 1.32, 601)
    V = jax.vmap(lambda l: voltage_for_stretch(sc, l))(lam)
    k = int(jnp.nanargmax(V))
    assert abs(float(V[k]) - 0.68736) < 3e-4
    assert abs(float(lam[k]) - 2 ** (1 / 3)) < 2e-3
    # Above the peak there is no equilibrium on the branch from the unloaded state: explicit status.
    st = base_state(eqx.tree_at(lambda s: s.V, sc, jnp.asarray(0.70)))
    assert egjax.status_name(st.result) == "no_equilibrium" and np.isnan(float(st.lam_i))


def _extrema(P):
    s = np.sign(np.diff(np.asarray(P)))
    return ["max" if s[c] > 0 else "min" for c in np.where(s[1:] != s[:-1])[0]]


@pytest.mark.parametrize("beta", [0.1, 5.1])
def test_snap_through_gent_not_neo_hookean(beta):
    """Fig. P&V a: gamma = eta = 1.1, Ro = 1.2, Vbar = 0.1, consistent convention; Gent J_m = 20 has a local
    maximum followed by a local minimum of Pbar(lambda_i) (inflation jump); neo-Hookean only a maximum."""
    lam = jnp.linspace(1.0, 3.0, 401)
    curves = {}
    for Jm in (None, 20.0):
        sc = make_scene(Ro=1.2, Jm=Jm, V=0.1, P=0.0, beta=beta)
        curves[Jm] = jax.vmap(lambda l, sc=sc: pressure_voltage(sc, l, 1.1, 1.1))(lam)
    assert _extrema(curves[20.0]) == ["max", "min"]
    assert _extrema(curves[None]) == ["max"]


def test_conventions_differ_by_beta_for_alpha_zero():
    beta = 0.25
    pap = base_state(make_scene(Ro=1.3, Jm=20.0, V=0.1, P=0.01, beta=beta, convention="paper"), 1.1, 1.05)
    con = base_state(make_scene(Ro=1.3, Jm=20.0, V=0.1 * beta, P=0.01, beta=beta), 1.1, 1.05)
    assert abs(float(pap.lam_i) - float(con.lam_i)) < 1e-12
    assert abs(float(pap.c) - float(con.c)) < 1e-12


def test_quadrature_near_gent_locking():
    """Near locking the integrand peaks at the inner face; tanh-sinh against adaptive SciPy quad."""
    Jm = 3.0
    sc = make_scene(Ro=2.0, Jm=Jm, V=0.0)
    li = 1.7025  # (I1 - 3)/J_m = 0.972 at the inner face
    a = li
    assert 0.97 < (a**-4 + 2 * a**2 - 3) / Jm < 1
    P = float(pressure_voltage(sc, jnp.asarray(li), 1.0, 1.0))

    def integrand(r):
        R = np.cbrt(r**3 - li**3 + 1)
        a = r / R
        W1, _ = gent_derivatives(a**-4 + 2 * a**2, Jm)
        return 4 * W1 * (a**2 - a**-4) / r

    r_o = np.cbrt(li**3 + 7)
    ref = si.quad(integrand, li, r_o, epsabs=1e-14, epsrel=1e-14, limit=500, points=[li * 1.0001, li * 1.01])[0]
    assert abs(P - ref) < 1e-10 * abs(ref)


def test_jit_and_vmap_equal_loop():
    sc = make_scene(Ro=1.5, Jm=20.0, V=0.1, P=0.02, alpha=0.1, beta=0.4)
    lam = jnp.array([1.05, 1.2, 1.4])
    f = jax.jit(lambda s, l: pressure_voltage(s, l, 1.1, 1.2))
    loop = np.array([float(pressure_voltage(sc, l, 1.1, 1.2)) for l in lam])
    np.testing.assert_allclose(jax.vmap(lambda l: f(sc, l))(lam), loop, rtol=1e-13)
    Vs = jnp.array([0.0, 0.05, 0.1])
    solve = jax.jit(lambda s: base_state(s, 1.1, 1.2).lam_i)
    loop = [float(solve(eqx.tree_at(lambda s: s.V, sc, V))) for V in Vs]
    batched = jax.vmap(lambda V: solve(eqx.tree_at(lambda s: s.V, sc, V)))(Vs)
    np.testing.assert_allclose(batched, loop, rtol=1e-13)


@pytest.mark.parametrize(
    "kw,name",
    [(dict(Ro=1.0), "Ro"), (dict(Jm=-1.0), "Jm"), (dict(beta=-0.1), "beta"), (dict(alpha=-1.0), "alpha"),
     (dict(V=-0.2), "V"), (dict(Gv=0.0), "Gv"), (dict(convention="x"), "convention")],
)
def test_bad_input_names_the_parameter(kw, name):
    base = dict(Ro=1.2, V=0.1)
    base.update(kw)
    with pytest.raises(ValueError, match=name):
        make_scene(**base)


def test_mechanical_scene_carries_no_field():
    sc = make_scene(Ro=1.2, V=0.0)
    assert sc.electric is None
    with pytest.raises(ValueError, match="V must be 0"):
        egjax.Scene(Ro=1.2, P=0.0, V=0.1, Gv=0.5)


def test_pressure_beyond_the_limit_point_ends_the_branch():
    """Gent J_m = 20, Ro = 1.2, no field: the pressure-stretch curve has a maximum (then a minimum
    and the stiffened branch). Below the maximum the state on the branch from the unloaded shell
    is the reference's; above it that branch has ended (snap-through): `no_equilibrium`, even though
    a state on the stiffened branch exists at that pressure (which Newton could jump to)."""
    import scipy.optimize as so
    from reference import Model

    md = Model(Ro=1.2, P=0.0, V=0.0, Jm=20.0, electric=False)
    need = lambda li: md.outer_traction(li, 1.0, 1.0, P=0.0)  # pressure holding li
    peak = so.minimize_scalar(lambda li: -need(li), bounds=(1.05, 2.0), method="bounded", options=dict(xatol=1e-10))
    Pmax, lmax = -peak.fun, peak.x
    below = egjax.base_state(make_scene(Ro=1.2, Jm=20.0, V=0.0, P=0.98 * Pmax))
    li_ref = so.brentq(lambda li: need(li) - 0.98 * Pmax, 1.0, lmax, xtol=1e-15)
    assert egjax.status_name(below.result) == "ok" and abs(float(below.lam_i) - li_ref) < 1e-10
    llock = so.brentq(lambda a: a**-4 + 2 * a * a - 3 - 20.0, 1.0, 10.0)  # inner face at the locking stretch
    lmin = so.minimize_scalar(need, bounds=(lmax, 0.999 * llock), method="bounded").x
    stiff = so.brentq(lambda li: need(li) - 1.02 * Pmax, lmin, llock * (1 - 1e-4))  # the stiffened branch
    assert stiff > 1.3 * lmax
    above = egjax.base_state(make_scene(Ro=1.2, Jm=20.0, V=0.0, P=1.02 * Pmax))
    assert egjax.status_name(above.result) == "no_equilibrium" and np.isnan(float(above.lam_i))
