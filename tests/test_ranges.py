"""Where traces and searches end: `limit_points` over a range set by the scene (the stretch bound,
`mu_max`), its end and its `no_fold` status, against closed forms and an independent SciPy
integration of the base state (`reference.py`).

- The neo-Hookean thick sphere (no field, gamma = eta = 1): integrating d tau_rr / dr =
  2 (tau_tt - tau_rr)/r with tau_tt - tau_rr = lambda^2 - lambda^-4 and dr/r = -d lambda /
  (lambda (lambda^3 - 1)) (from r^3 - R^3 = lambda_i^3 - 1) gives the one-line closed form
  P(lambda_i) = [2/lambda + 1/(2 lambda^4)] from lambda_i to lambda_o, lambda_o^3 = 1 +
  (lambda_i^3 - 1)/Ro^3; its maximum exceeds 2 mu for Ro > 11 (2.0917 at Ro = 15, lambda_i = 6.66).
- The pull-in voltage: tau_rr(r_o) at fixed lambda_i is -P + A(lambda_i) - Vbar^2 B(lambda_i)
  (the field enters the hoop stress as beta D_r^2, D_r = c/r^2, c proportional to Vbar in both
  conventions), so Vbar(lambda_i)^2 = p0/(p0 - p1) with p0, p1 the reference's outer traction at
  Vbar = 0 and 1; the fold is its maximum (SciPy's bounded minimiser). The paper convention's
  Vbar (Eq. 29) is of the scale V / beta: for the Section 5.2 shell it is 2.2, beyond the old
  fixed range V <= 2.
"""

import numpy as np
import pytest
import scipy.optimize as so
from reference import Model

import egjax
from egjax import cli
from egjax._limits import STRETCH_MAX, TRACE_ENDS


def neo_hookean_pressure(li, Ro):
    lo = np.cbrt(1.0 + (li**3 - 1.0) / Ro**3)
    return 2.0 / lo + 0.5 / lo**4 - 2.0 / li - 0.5 / li**4


def reference_pull_in(md: Model, bounds):
    """(Vbar, lambda_i) of the maximum of Vbar(lambda_i) on the branch, from the SciPy base state."""
    p0 = lambda li: md.outer_traction(li, 1.0, 1.0, P=md.P, V=0.0)
    p1 = lambda li: md.outer_traction(li, 1.0, 1.0, P=md.P, V=1.0)
    r = so.minimize_scalar(lambda li: -np.sqrt(p0(li) / (p0(li) - p1(li))), bounds=bounds, method="bounded",
                           options=dict(xatol=1e-10))
    return -r.fun, r.x


def test_thick_neo_hookean_pressure_maximum_beyond_two():
    """Ro = 15: the pressure maximum 2.0917 (closed form) is found at default settings, to 1e-8;
    the trace ends at the stretch bound, and says so. Over P <= 2 the same trace reports `no_fold`
    and its end (P reached 2), and the folds of the longer trace all lie beyond 2."""
    Ro = 15.0
    ref = so.minimize_scalar(lambda li: -neo_hookean_pressure(li, Ro), bounds=(2.0, 12.0), method="bounded",
                             options=dict(xatol=1e-12))
    P_max, lam_max = -ref.fun, ref.x
    assert P_max > 2.0
    sc = egjax.make_scene(Ro=Ro, V=0.0, P=0.0, Jm=None)
    lim = egjax.limit_points(sc, "P")
    assert lim.status == "ok" and len(lim) == 1 and lim[0]["status"] == "ok"
    assert abs(lim[0]["P"] - P_max) < 1e-8 and abs(lim[0]["lambda_i"] - lam_max) < 1e-5
    assert lim.end["reason"] == "stretch_bound" and lim.end["lambda_i"] >= STRETCH_MAX
    # the closed form at the end the trace reports: it stopped on the branch
    assert abs(lim.end["P"] - neo_hookean_pressure(lim.end["lambda_i"], Ro)) < 1e-9
    short = egjax.limit_points(sc, "P", mu_max=2.0)
    assert short.status == "no_fold" and len(short) == 0
    assert short.end["reason"] == "range_end" and short.end["P"] >= 2.0 and short.end["mu_max"] == 2.0
    assert all(p["P"] > 2.0 for p in lim)


@pytest.mark.parametrize("conv", ["paper", "consistent"])
def test_pull_in_of_both_conventions_against_the_reference(conv):
    """The Section 5.2 shell (Ro = 1.1, Pbar = -0.001, Gent J_m = 20, beta = 0.1): the pull-in
    voltage against the SciPy base state to 1e-8, 2.2158 in the paper convention (beyond the old
    V <= 2), 0.22158 in the consistent one (Eq. 29 reads the potential difference times 1/beta
    here, alpha = 0); the Gent branch stiffens again after it, and the trace ends at locking."""
    p = dict(egjax.SECTION_52.params, convention=conv)
    md = Model(Ro=p["Ro"], P=p["P"], V=1.0, Jm=p["Jm"], alpha=p["alpha"], beta=p["beta"], convention=conv)
    V_ref, lam_ref = reference_pull_in(md, (1.1, 1.6))
    lim = egjax.limit_points(egjax.make_scene(**p), "V")
    assert lim.status == "ok" and lim[0]["status"] == "ok"
    assert abs(lim[0]["V"] - V_ref) < 1e-8 * max(1.0, V_ref), (lim[0]["V"], V_ref)
    assert abs(lim[0]["lambda_i"] - lam_ref) < 1e-4
    assert lim.end["reason"] == "gent_locking"
    if conv == "paper":
        assert V_ref > 2.0


def test_limits_command_reports_its_range_and_end(capsys):
    """`egjax limits --max`: the end and the `no_fold` status in the text and JSON; bad ranges
    are one line naming the flag, exit 2; the --stretch-max default is the library's."""
    import json

    args = ["limits", "--Ro", "15", "--V", "0", "--P", "0", "--Jm", "inf", "--along", "P", "-q"]
    assert cli.main([*args, "--max", "2", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rec["status"] == "no_fold" and rec["points"] == [] and rec["end"]["reason"] == "range_end"
    assert rec["end"]["mu_max"] == 2.0 and rec["end"]["P"] >= 2.0
    # no --max: along P the range is unbounded (not the growth path's end): the thin neo-Hookean
    # shell passes its pressure maximum and the trace ends at the stretch bound
    assert cli.main([*args, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rec["end"]["mu_max"] == "inf" and rec["end"]["reason"] == "stretch_bound", rec["end"]
    assert [p["kind"] for p in rec["points"]] == ["fold"]
    assert cli.main([*args, "--max", "2"]) == 0
    text = capsys.readouterr().out
    assert "status no_fold" in text and "range_end" in text and "Pbar <= 2" in text
    for flag, bad, what in (("--max", "0", "> 0"), ("--max", "nan", "> 0"), ("--stretch-max", "1", "> 1"),
                            ("--stretch-max", "x", "> 1")):
        with pytest.raises(SystemExit) as e:
            rc = cli.main([*args, flag, bad])
            raise SystemExit(rc)
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and flag in err[0] and what in err[0], err
    assert "stretch_bound" in TRACE_ENDS
    assert f"default: {STRETCH_MAX:g}" in cli.build_parser()._subparsers._group_actions[0].choices["limits"] \
        .format_help().replace("\n", " ").replace("  ", " ")


# ------------------------------------------------------------------ the end of the growth search
@pytest.mark.parametrize("Gv", [0.01, 0.05, 0.2, 0.5, 0.7, 0.9, 0.99, 1.1, 1.5, 3.0])
def test_growth_search_end_is_equally_far_from_the_asymptote(Gv):
    """At the default end, |eta/gamma - Gv| = rho_margin min(Gv, |1 - Gv|) (gamma from the path,
    Section 5.1); for Gv >= 1/2 (the paper's six rows, its maps) the grid is the one of the end
    rho_margin |1 - Gv| used before, to the last bit."""
    import jax.numpy as jnp

    s = egjax.GrowthSearch()
    sc = egjax.make_scene(Ro=1.1, Gv=Gv)
    eta = float(s.eta_end(sc))
    gamma = (eta - 1.0) / Gv + 1.0
    assert abs(abs(eta / gamma - Gv) - s.rho_margin * min(Gv, abs(1 - Gv))) < 1e-12
    assert (eta / gamma - Gv) * (1.0 - Gv) > 0  # on the path's side of the asymptote
    if Gv >= 0.5:
        d = s.rho_margin
        old_end = (Gv + d * (1.0 - Gv)) / d
        rho_end = old_end / ((old_end - 1.0) / Gv + 1.0)
        x_end = (rho_end - Gv) / (1.0 - Gv)
        c = s.grid_c
        x = (1.0 + c) * ((x_end + c) / (1.0 + c)) ** np.linspace(0.0, 1.0, s.n_scan) - c
        rho = Gv + x * (1.0 - Gv)
        old = rho * (1.0 - Gv) / (rho - Gv)
        old[0], old[-1] = 1.0, old_end
        np.testing.assert_array_equal(np.asarray(s.grid(sc)), old)
    assert float(jnp.asarray(s.grid(sc))[-1]) == eta


THIN = dict(Ro=1.02, P=0.0, V=0.0, Gv=0.01, Jm=20.0, convention="consistent")


def _reference_roots(c, modes):
    md = Model(**{k: THIN[k] for k in ("Ro", "P", "V", "Gv", "Jm", "convention")})
    out = []
    for m in modes:
        eta = float(c.eta[0, m - 4])
        lo, hi = eta * (1 - 2e-3), eta * (1 + 2e-3)
        out.append(md.critical_eta(m, lo, hi, md.follow(md.gamma_of(lo), lo, steps=40)))
    return np.asarray(out)


@pytest.fixture(scope="module")
def thin_small_Gv():
    return egjax.critical_ratios(egjax.make_scene(**THIN), list(range(4, 25))).critical


def test_thin_shell_at_small_Gv_wrinkles_within_the_default_end(thin_small_Gv):
    """Ro = 1.02, Gv = 0.01, no load, Gent J_m = 20, consistent: modes 4-24 wrinkle at eta 2.4-3,
    beyond the old end (eta = 2.0); at default settings all are found, and three of them (both ends
    and the middle of the range) equal the SciPy reference (Riccati in r, brentq) to 1e-8 (all 21
    in the slow variant)."""
    c = thin_small_Gv
    assert all(egjax.status_name(r) == "ok" for r in c.result[0])
    eta = np.asarray(c.eta[0])
    assert np.all((eta > 2.4) & (eta < 3.0)) and float(egjax.GrowthSearch().eta_end(egjax.make_scene(**THIN))) > 99
    modes = [4, 14, 24]
    ref = _reference_roots(c, modes)
    np.testing.assert_allclose(eta[np.asarray(modes) - 4], ref, rtol=1e-8, atol=0)


@pytest.mark.slow  # about 2 minutes of SciPy
def test_thin_shell_at_small_Gv_all_modes_against_the_reference(thin_small_Gv):
    ref = _reference_roots(thin_small_Gv, list(range(4, 25)))
    np.testing.assert_allclose(np.asarray(thin_small_Gv.eta[0]), ref, rtol=1e-8, atol=0)


def test_growth_trace_reaches_the_end_of_the_growth_search():
    """Along the growth path the default range is the growth search's end (80.8 for Gv = 0.2):
    the trace gets there within its step budget (its steps grow with eta) and says so; the
    growth search of the same scene ends at the same eta, with no fold on the way (no mode
    `no_equilibrium`)."""
    sc = egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=20.0)
    lim = egjax.limit_points(sc, "growth")
    end = float(egjax.GrowthSearch().eta_end(sc))
    assert abs(end - 80.8) < 1e-9
    assert lim.status == "no_fold" and lim.end["reason"] == "range_end" and lim.end["eta"] >= end
    assert lim.end["mu_max"] == end
