"""Following branches to their real end: adaptive continuation, located limit points, statuses.

References: the independent SciPy model (`reference.py`: the state continued from the unloaded
shell in small steps by brentq on a solve_ivp shooting of the radial equilibrium) and closed-form
thin-shell limits.
"""

import json
import subprocess
import sys

import jax
import numpy as np
import pytest
import scipy.optimize as so
from reference import Model

import egjax


def test_slowly_thickening_shell_far_along_its_path():
    """gamma = 41, eta = 5 (Ro = 1.2, Vbar = 0.1, Pbar = -0.001, J_m = 20, beta = 0.1, consistent):
    a large growth step moves lambda_i far from an eta-scaled prediction; the state exists on the
    branch from the unloaded shell: lambda_i = 3.40591, lambda_o = 7.68964."""
    kw = dict(Ro=1.2, V=0.1, P=-0.001, Jm=20.0, alpha=0.0, beta=0.1, convention="consistent")
    st = egjax.base_state(egjax.make_scene(**kw), 41.0, 5.0)
    assert egjax.status_name(st.result) == "ok"
    assert abs(float(st.lam_i) - 3.40591) < 5e-6 and abs(float(st.lam_o) - 7.68964) < 5e-6
    li = Model(Ro=1.2, V=0.1, P=-0.001, Jm=20.0, beta=0.1).follow(41.0, 5.0, steps=60)
    assert abs(float(st.lam_i) - li) < 1e-9 * li


PULL = dict(Ro=2.0, P=0.0, Jm=20.0, alpha=0.0, beta=0.5, convention="consistent")


def test_pull_in_is_located_and_the_branch_followed_to_it():
    """Ungrown Ro = 2, beta = 0.5 shell: the fold of V(lambda_i) at Pbar = 0 (the reference's:
    0.48419 at lambda_i = 1.7508); states up to 0.9999 of it are found (lambda_i = 1.605048 at
    Vbar = 0.48, as the reference), beyond it `no_equilibrium`."""
    pts = egjax.limit_points(egjax.make_scene(**PULL, V=1.0), "V")
    assert pts[0]["kind"] == "fold" and pts[0]["status"] == "ok"
    md = Model(**{k: v for k, v in PULL.items()}, V=1.0)
    p0 = lambda li: md.outer_traction(li, 1.0, 1.0, P=0.0, V=0.0)
    p1 = lambda li: md.outer_traction(li, 1.0, 1.0, P=0.0, V=1.0)
    ref = so.minimize_scalar(lambda li: -np.sqrt(p0(li) / (p0(li) - p1(li))), bounds=(1.3, 2.3), method="bounded",
                             options=dict(xatol=1e-10))
    V_pull, lam_pull = -ref.fun, ref.x
    assert abs(pts[0]["V"] - V_pull) < 1e-9 and abs(pts[0]["lambda_i"] - lam_pull) < 1e-4
    st = egjax.base_state(egjax.make_scene(**PULL, V=0.48))
    assert egjax.status_name(st.result) == "ok" and abs(float(st.lam_i) - 1.605048) < 5e-7
    below = egjax.base_state(egjax.make_scene(**PULL, V=0.9999 * V_pull))
    assert egjax.status_name(below.result) == "ok"
    li = Model(**PULL, V=0.9999 * V_pull).follow(1.0, 1.0, steps=60)
    assert abs(float(below.lam_i) - li) < 1e-8
    above = egjax.base_state(egjax.make_scene(**PULL, V=1.0001 * V_pull))
    assert egjax.status_name(above.result) == "no_equilibrium" and np.isnan(float(above.lam_i))


@pytest.mark.slow  # 70 s; the default suite keeps the membrane limit and the pull-in against the reference
def test_thin_dielectric_pull_in_tends_to_the_thin_film_limit():
    """A thin ideal dielectric (neo-Hookean, alpha = 0, Pbar = 0): with the energy beta |D|^2 / 2 the
    permittivity is 1/beta, so the thin-film pull-in V/H sqrt(eps/mu) = 0.68736 at the stretch
    2^(1/3) reads Vbar = 0.68736 sqrt(beta) in the units of Eq. 31 (consistent convention) and
    0.68736/sqrt(beta) with the paper's voltage (Eq. 29, V_paper = V/beta). The error falls like the
    thickness (H/R = 1e-2, 1e-3, 1e-4)."""
    errs = []
    for h in (1e-2, 1e-3, 1e-4):
        p = egjax.limit_points(egjax.make_scene(Ro=1 + h, V=1.0, P=0.0, Jm=None, beta=0.5), "V")[0]
        errs.append(abs(p["V"] - 0.687364818 * np.sqrt(0.5)))
        assert abs(p["lambda_i"] - 2 ** (1 / 3)) < 3 * h
    assert errs[0] > 5 * errs[1] > 25 * errs[2] and errs[2] < 1e-4
    paper = egjax.limit_points(egjax.make_scene(Ro=1 + 1e-4, V=1.0, P=0.0, Jm=None, beta=0.5, convention="paper"), "V")
    assert abs(paper[0]["V"] - 0.687364818 / np.sqrt(0.5)) < 2e-4


def test_thin_shell_pressure_maximum_tends_to_the_membrane_value():
    """Ungrown thin neo-Hookean shell: P R/(mu H) has its maximum 1.23946 at lambda = 7^(1/6)
    (the membrane theory); the located maximum converges to it as H/R -> 0."""
    errs = []
    for h in (1e-2, 1e-3, 1e-4):
        p = egjax.limit_points(egjax.make_scene(Ro=1 + h, V=0.0, P=0.0, Jm=None), "P")[0]
        errs.append(abs(p["P"] / h - 1.239461))
        assert abs(p["lambda_i"] - 7 ** (1 / 6)) < 3 * h
    assert errs[0] > 5 * errs[1] > 25 * errs[2] and errs[2] < 1e-4


def test_pull_in_voltage_derivative_in_beta_is_its_scaling():
    """Forward mode through the fold's implicit-function rule (`fold_value`) against a closed form:
    with alpha = 0 (consistent) E_r = beta D_r, so the state depends on c sqrt(beta) (the stress
    term beta D_r^2) and V = beta c (1/r_i - 1/r_o) = sqrt(beta) (c sqrt(beta)) (...): V_pull is
    sqrt(beta) V_pull(beta = 1) and dV_pull/dbeta = V_pull/(2 beta) (+0.484 at beta = 0.5; a flipped
    sign of the rule's solve gives -0.484). The reverse mode and the R_o derivative: the slow test
    below."""
    p = egjax.limit_points(egjax.make_scene(**PULL, V=1.0), "V")[0]

    def V_pull(beta):
        sc = egjax.make_scene(**dict(PULL, beta=beta, V=1.0))
        return egjax.fold_value(sc, "V", p["lambda_i"], p["V"])[1]

    V, dV = jax.jvp(V_pull, (0.5,), (1.0,))
    assert abs(float(V) - p["V"]) < 1e-10
    assert abs(float(dV) - float(V) / (2 * 0.5)) <= 1e-9 * float(V), float(dV)


@pytest.mark.slow  # 93 s (a reverse-mode program of the fold); the fold itself is in the default suite
def test_gradient_of_the_pull_in_voltage():
    """d V_pull / d(beta, Ro) by the implicit function theorem on the fold's extended system,
    against central differences (h = 1e-5 |x|: truncation ~1e-10, fold noise ~1e-13/h ~ 1e-8)."""
    base = dict(Ro=2.0, P=0.0, Jm=20.0, beta=0.5, V=1.0)
    p = egjax.limit_points(egjax.make_scene(**base), "V")[0]

    def V_pull(beta, Ro):
        sc = egjax.make_scene(**dict(base, beta=beta, Ro=Ro))
        return egjax.fold_value(sc, "V", p["lambda_i"], p["V"])[1]

    g = jax.grad(V_pull, argnums=(0, 1))(0.5, 2.0)
    for i, (x, k) in enumerate(((0.5, "beta"), (2.0, "Ro"))):
        h = 1e-5 * x
        args_p = [0.5, 2.0]
        args_m = [0.5, 2.0]
        args_p[i] += h
        args_m[i] -= h
        fd = (float(V_pull(*args_p)) - float(V_pull(*args_m))) / (2 * h)
        assert abs(float(g[i]) - fd) <= 1e-6 * abs(fd), (k, float(g[i]), fd)


def test_stiff_shell_bifurcates_next_to_locking():
    """J_m = 0.5, Gv = 0.2, Ro = 2, no load (consistent): the branch continues to 99.95 % of the
    locking limit at the inner face, and mode 3 bifurcates there: eta = 1.32166, eta/gamma =
    0.506714, lambda_i = 1.094139, lambda_o = 1.607042."""
    sc = egjax.make_scene(Ro=2.0, V=0.0, P=0.0, Jm=0.5, Gv=0.2)
    c = egjax.critical_ratios(sc, [3]).critical
    assert egjax.status_name(c.result[0, 0]) == "ok"
    for k, want in (("eta", 1.32166), ("ratio", 0.506714), ("lam_i", 1.094139), ("lam_o", 1.607042)):
        assert abs(float(getattr(c, k)[0, 0]) - want) < 5e-6, k
    st = egjax.base_state(sc, float(c.gamma[0, 0]), float(c.eta[0, 0]))
    assert 0.999 < float(st.locking) < 1.0


# two of the four (structure, convention) pairs by default (24 s each); all four with -m slow
@pytest.mark.parametrize("Jm,conv", [(20.0, "consistent"), (None, "paper"),
                                     pytest.param(20.0, "paper", marks=pytest.mark.slow),
                                     pytest.param(None, "consistent", marks=pytest.mark.slow)])
def test_extreme_growth_states_agree_with_the_reference(Jm, conv):
    """gamma up to 50, eta up to 6, with a field and a pressure: egjax's state equals the SciPy
    reference (continued from the unloaded shell in small steps) wherever the reference finds one."""
    checked = 0
    for g, e in ((50.0, 2.0), (10.0, 6.0), (1.0, 6.0), (30.0, 4.0)):
        md = Model(Ro=1.3, P=0.01, V=0.05, Jm=Jm, alpha=0.1, beta=0.2, convention=conv)
        try:
            li = md.follow(g, e, steps=80)
        except RuntimeError:
            continue
        sc = egjax.make_scene(Ro=1.3, P=0.01, V=0.05, Jm=Jm, alpha=0.1, beta=0.2, convention=conv)
        st = egjax.base_state(sc, g, e)
        assert egjax.status_name(st.result) == "ok", (g, e)
        assert abs(float(st.lam_i) - li) < 1e-9 * li, (g, e, float(st.lam_i), li)
        checked += 1
    assert checked >= 3


def test_growth_path_meets_a_fold_and_the_search_says_where():
    """A Gent shell (Ro = 1.2, J_m = 20) inflated to 0.97 of its pressure maximum; area growth
    (Gv = 3: eta grows faster than gamma, the shell thins relative to its radius) lowers the
    maximum below the applied pressure, so the growth path ends at a fold; the search reports
    `no_equilibrium` for every mode with the eta of that fold, the fold that
    `limit_points(along="growth")` locates by Newton on the extended system."""
    top = egjax.limit_points(egjax.make_scene(Ro=1.2, V=0.0, P=0.0, Jm=20.0), "P")[0]
    sc = egjax.make_scene(Ro=1.2, V=0.0, P=0.97 * top["P"], Jm=20.0, Gv=3.0)
    pts = egjax.limit_points(sc, "growth")
    assert pts and pts[0]["status"] == "ok" and pts[0]["eta"] > 1.0
    c = egjax.critical_ratios(sc, [3, 4, 5]).critical
    assert {egjax.status_name(r) for r in np.asarray(c.result[0])} == {"no_equilibrium"}
    np.testing.assert_allclose(np.asarray(c.eta_end[0]), pts[0]["eta"], rtol=1e-6)


def test_no_bifurcation_reports_the_end_of_the_searched_path():
    """The default path runs to eta/gamma within 1 % (of 1 - Gv) of its asymptote, on a grid that
    refines towards it: for the paper's Fig. Perturbation-1a setting (Gv = 0.5, Vbar = 0.25) modes
    2 and 9-20 bifurcate between eta = 20 and 30 (eta/gamma 0.5087-0.5126; eta/gamma at eta = 20 is
    0.5128), with an end at eta = 20 they report `no_bifurcation` and that end; a mode without a
    root reports the default end, eta = 50.5 (eta/gamma = 0.505)."""
    sc = egjax.make_scene(Ro=1.1, P=-0.001, V=0.25, Gv=0.5, Jm=20.0, beta=0.1, convention="paper")
    c = egjax.critical_ratios(sc, [2, 9, 12, 20]).critical
    res = [egjax.status_name(r) for r in np.asarray(c.result[0])]
    assert res == ["ok"] * 4 and np.all((np.asarray(c.eta[0]) > 20) & (np.asarray(c.eta[0]) < 30))
    assert np.all((np.asarray(c.ratio[0]) > 0.5087) & (np.asarray(c.ratio[0]) < 0.5126))
    short = egjax.critical_ratios(sc, [2], eta_max=20.0).critical
    assert egjax.status_name(short.result[0, 0]) == "no_bifurcation" and float(short.eta_end[0, 0]) == 20.0
    free = egjax.critical_ratios(egjax.make_scene(Ro=1.1, P=0.0, V=0.0, Gv=0.5), [4]).critical
    assert egjax.status_name(free.result[0, 0]) == "no_bifurcation"
    assert abs(float(free.eta_end[0, 0]) - 50.5) < 1e-12


@pytest.mark.slow  # 51 s; `egjax limits` text/JSON and its ends are in test_ranges.py
def test_cli_limits_json():
    p = subprocess.run([sys.executable, "-m", "egjax.cli", "limits", "--along", "P", "--Ro", "1.2", "--Jm", "20",
                        "--json", "-q"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    kinds = [q["kind"] for q in d["points"]]
    assert kinds == ["fold", "fold"]  # the pressure maximum, then the minimum of the Gent snap-through
    assert d["points"][0]["P"] > d["points"][1]["P"] and all(q["status"] == "ok" for q in d["points"])
    assert set(d["points"][0]) >= {"kind", "V", "P", "lambda_i", "lambda_o", "gamma", "eta", "status"}


@pytest.mark.parametrize("kw, gamma, eta, guess", [
    (dict(Ro=1.5, P=0.05, V=0.05, Jm=20.0, beta=0.1, convention="consistent"), 1.2, 1.1, 1.0),
    (dict(Ro=1.1, P=-0.001, V=0.8, Jm=20.0, beta=0.1, convention="paper"), 5.0, 3.0, 2.7),
    (dict(Ro=2.0, P=0.0, V=0.0, Jm=2.0), 5.0, 3.0, 3.5),
    # inflated to 0.997 and 0.999999 of Gent locking: |F_lambda| = 310 and 1.2e6, the residual
    # never falls below atol = 1e-14 and both iterations run to their 64-step limit
    (dict(Ro=1.2, P=2.0, V=0.0, Jm=2.0), 1.0, 1.0, 1.5),
    (dict(Ro=1.2, P=5.0, V=0.0, Jm=2.0), 1.0, 1.0, 1.55),
])
def test_newton_is_optimistix_newton(kw, gamma, eta, guess):
    """The written-out Newton of the corrector (`_base_state.newton`, which lets its last
    iteration double as the convergence check and the tangent) against `optimistix.Newton` with
    the same tolerances and bounds on the same residual: the same root to round-off."""
    import jax.numpy as jnp
    import optimistix as optx

    from egjax._base_state import _residual, bounded_guess, newton

    sc = egjax.make_scene(**kw)
    g, e = jnp.asarray(gamma), jnp.asarray(eta)
    lo, hi, x0 = bounded_guess(sc, g, e, jnp.asarray(guess))
    sol = optx.root_find(_residual, optx.Newton(rtol=1e-13, atol=1e-14), x0, args=(sc, g, e),
                         options=dict(lower=lo, upper=hi), max_steps=64, throw=False)

    def fn(lam):
        f, df = jax.jvp(lambda l: _residual(l, (sc, g, e)), (lam,), (jnp.ones_like(lam),))
        return f, df, None

    x, f, df, _, _ = newton(fn, x0, lo, hi)
    assert np.isfinite(float(x))
    assert abs(float(x) - float(sol.value)) <= 1e-13 * abs(float(sol.value))
    # f and df are those of the last iterate before the final step: the next step is f / df
    assert abs(float(f / df)) <= 1e-10 * abs(float(x))


@pytest.mark.parametrize("on_path, kinks", [(True, (1.0,)), (False, (1.0, 2.0))])
def test_path_derivatives_are_one_sided_at_the_kinks(on_path, kinks):
    """At the kinks of the path (the end of the load ramp, s = 1; the end of the linear growth,
    s = 2) forward-mode derivatives of `Path.at` are those of the piece above: a continuation
    step that ends exactly on a kink continues with the next piece's tangent. Checked against
    one-sided differences from above and from below."""
    import jax.numpy as jnp

    from egjax._continuation import Path

    sc = egjax.make_scene(Ro=1.5, P=0.05, V=0.05, Gv=0.5)
    path = Path(gamma_t=jnp.asarray(1.6), eta_t=jnp.asarray(1.3), on_path=on_path)
    f = lambda s: jnp.stack(path.at(sc, s))
    h = 1e-7
    for s in kinks:
        d = np.asarray(jax.jacfwd(f)(jnp.asarray(s)))
        above = (np.asarray(f(jnp.asarray(s + h))) - np.asarray(f(jnp.asarray(s)))) / h
        below = (np.asarray(f(jnp.asarray(s))) - np.asarray(f(jnp.asarray(s - h)))) / h
        assert np.allclose(d, above, atol=1e-6), (s, d, above)
        assert not np.allclose(d, below, atol=1e-3)  # the kink is real: the pieces differ


@pytest.mark.slow  # 29 s; the same implicit rule is differentiated end to end in test_sensitivity
def test_base_state_at_is_differentiable_by_the_implicit_function_theorem():
    """d lambda_i / d(P, eta) of `base_state_at` (forward and reverse mode) against central
    differences of the solved state: the derivative of the root, not of the iterations."""
    import jax.numpy as jnp

    def lam(P, eta):
        sc = egjax.make_scene(Ro=1.5, P=P, V=0.05, Jm=20.0, beta=0.1)
        return egjax.base_state_at(sc, 1.2, eta, jnp.asarray(1.05)).lam_i

    P0, e0 = jnp.asarray(0.05), jnp.asarray(1.1)
    fwd = np.asarray(jax.jacfwd(lam, argnums=(0, 1))(P0, e0))
    rev = np.asarray(jax.grad(lam, argnums=(0, 1))(P0, e0))
    h = 1e-5
    fd = np.array([(lam(P0 + h, e0) - lam(P0 - h, e0)) / (2 * h), (lam(P0, e0 + h) - lam(P0, e0 - h)) / (2 * h)])
    assert np.allclose(fwd, fd, rtol=1e-7) and np.allclose(rev, fwd, rtol=1e-12)
    assert abs(fd[0]) > 0.1 and abs(fd[1]) > 0.1  # both derivatives are substantial


def test_corrector_state_carries_its_own_field_constant():
    """`advance` takes the field constant c of the corrected state from the corrector's own
    pass (carried across the last Newton step by dc/dlambda): it equals c recomputed at the
    state's lambda_i (consistent convention: c from the potential integral, Eq. 13) to round-off,
    along a path through the load ramp and into the growth."""
    import jax.numpy as jnp

    from egjax._base_state import _field_constant
    from egjax._continuation import Path, _loaded, advance, start

    sc = egjax.make_scene(Ro=1.5, P=0.05, V=0.1, Gv=0.5, Jm=20.0, beta=0.1, convention="consistent")
    path = Path(gamma_t=jnp.ones(()), eta_t=jnp.ones(()), on_path=True)
    tr = start(sc, path)
    seen = 0
    for _ in range(80):
        s_before = float(tr.s)
        tr, st, _ = advance(sc, path, tr, jnp.asarray(1.6), ds_max=0.2)
        if float(tr.s) == s_before:  # a rejected step: `st` is the trial state elsewhere
            continue
        load, gamma, eta = path.at(sc, tr.s)
        c = float(_field_constant(_loaded(sc, load), st.lam_i, st.gamma, st.eta))
        assert abs(float(st.c) - c) <= 1e-13 * abs(c), (float(tr.s), float(st.c), c)
        seen += 1
        if float(tr.s) >= 1.6:
            break
    assert seen > 5 and float(tr.s) >= 1.6
