"""The search's and the continuation's safety rules, end to end on real scenes.

Each rule is provoked through public settings that make it happen (a starved step budget, an ODE
step budget that the scan's loose tolerance fits but the refinement's tight one does not, a
method with known failures, a pole test no root can pass) and its status asserted: a computation
that could not answer says so, it never comes back `ok`, and a method failure in any mode voids
the extreme CGR (that mode might have held it).

The scene (unless said otherwise): the thick neo-Hookean shell Ro = 2, Gv = 0.2, no load, where
every mode bifurcates; m = 3 at eta = 1.82033 (eta/gamma = 0.356812), m = 8 at eta = 1.57261
(0.407090, the extreme of the two: Gv < 1, the larger ratio, the first along the path).
"""

import functools

import numpy as np
import pytest
from scenes import THICK_NH

import egjax
from egjax import status_name as sn

THICK = THICK_NH
MODES = [3, 8]


def thick():
    return egjax.make_scene(**THICK)


def names(sol):
    return [sn(c) for c in np.asarray(sol.critical.result[0])]


@functools.cache
def reference():
    """The default search on the scene: both modes ok (the brackets the provoked cases share)."""
    sol = egjax.critical_ratios(thick(), MODES)
    assert names(sol) == ["ok", "ok"] and sn(sol.extreme.result[0]) == "ok" and int(sol.extreme.m[0]) == 8
    return np.asarray(sol.critical.eta[0]), np.asarray(sol.critical.ratio[0])


def assert_void(sol, code):
    """The extreme is the method failure `code`, with no number and no mode."""
    assert sn(sol.extreme.result[0]) == code
    assert np.isnan(float(sol.extreme.ratio[0])) and int(sol.extreme.m[0]) == -1
    assert np.isnan(float(sol.extreme.gap[0]))


# ---------------------------------------------------------------------------- step budgets
def test_a_continuation_out_of_steps_is_not_a_state():
    """base_state follows the branch from the unloaded shell (lambda_i = 1) to (gamma, eta) =
    (1.5, 1.2); with a budget of 5 continuation steps it cannot get there, and the state must not
    be reported (a starved tracker still stands near the unloaded state, lambda_i ~ 1). With the
    default budget the grown state (lambda_i = 1.08228) is reached."""
    sc = thick()
    full = egjax.base_state(sc, 1.5, 1.2)
    assert sn(full.result) == "ok" and float(full.lam_i) > 1.05
    starved = egjax.base_state(sc, 1.5, 1.2, max_steps=5)
    assert sn(starved.result) != "ok"
    assert np.isnan(float(starved.lam_i)) and np.isnan(float(starved.lam_o)) and np.isnan(float(starved.c))


def test_a_search_out_of_iterations_answers_for_no_mode():
    """GrowthSearch(max_path=2, max_refine=1): the search loop stops after max_path + M max_refine
    = 8 iterations (M = 4, the padded mode axis), during the load ramp and the first grid points.
    No mode may then come back `ok` with a NaN ratio (as it once did: the per-mode codes start at
    0), and the extreme must not be `ok` either; each mode says where its search stood."""
    sol = egjax.critical_ratios(thick(), MODES, search=egjax.GrowthSearch(max_path=2, max_refine=1))
    assert all(c in egjax.METHOD_FAILURES for c in names(sol)), names(sol)
    assert np.all(np.isnan(np.asarray(sol.critical.ratio)))
    end = np.asarray(sol.critical.eta_end[0])
    eta_ref, _ = reference()
    assert np.all(np.isfinite(end)) and np.all(end >= 1.0) and np.all(end < eta_ref)
    assert sn(sol.extreme.result[0]) in egjax.METHOD_FAILURES
    assert_void(sol, sn(sol.extreme.result[0]))


# ------------------------------------------------------------ a failed solve inside a bracket
def test_a_failed_solve_inside_a_bracket_is_a_method_failure():
    """OuterRiccati(max_steps=70): the scan (all modes in one ODE at rtol 1e-6) needs 20-40 Dopri8
    steps and brackets both roots as before; the refinement of one mode at rtol 1e-10 needs about
    56 steps for m = 3 and 84 for m = 8, so m = 8's first refinement solve exhausts the budget
    inside its bracket. That solve still returns a finite, truncated determinant: it is a method
    failure (`ode_failed`), never a residual for the root finder. m = 3 is refined as before, and
    m = 8's failure voids the extreme (m = 8 holds it; m = 3 alone would give 0.356812)."""
    eta_ref, ratio_ref = reference()
    sol = egjax.critical_ratios(thick(), MODES, method=egjax.OuterRiccati(max_steps=70))
    assert names(sol) == ["ok", "ode_failed"]
    assert abs(float(sol.critical.ratio[0, 0]) - ratio_ref[0]) <= 1e-9 * ratio_ref[0]
    assert np.isnan(float(sol.critical.ratio[0, 1]))
    # where it stopped: inside m = 8's bracket, next to its root (the scan grid spaces eta by ~5 %)
    end = float(sol.critical.eta_end[0, 1])
    assert abs(end - eta_ref[1]) <= 0.05 * eta_ref[1], (end, eta_ref[1])
    assert_void(sol, "ode_failed")


# ------------------------------------------------------ a method failure voids the extreme
def test_precision_loss_in_one_mode_voids_the_extreme():
    """Determinant shooting on the Ro = 2 shell (Mooney-Rivlin, c2 = 0.2): m = 3 is solved (and
    equals the outer Riccati root, 0.358953), m = 8's shot columns align (cond(Y) rtol above the
    limit: `precision_loss`). The extreme must not be m = 3's ratio (m = 8 holds it: 0.425762)."""
    sc = egjax.Scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, material=egjax.MooneyRivlin(0.2))
    ref = egjax.critical_ratios(sc, MODES)
    assert names(ref) == ["ok", "ok"] and int(ref.extreme.m[0]) == 8
    sol = egjax.critical_ratios(sc, MODES, method=egjax.DeterminantShooting(rtol=1e-10))
    assert names(sol) == ["ok", "precision_loss"]
    r3 = float(ref.critical.ratio[0, 0])
    assert abs(float(sol.critical.ratio[0, 0]) - r3) <= 1e-8 * r3
    assert_void(sol, "precision_loss")


def test_root_failed_in_one_mode_voids_the_extreme():
    """eta_max = 1.7 ends the path between the two roots: m = 3 has no bifurcation up to there,
    m = 8 is bracketed; a pole test no root can pass (pole_factor 1e-30: |residual| would have to
    fall 30 orders below its bracket-end size) makes its refinement `root_failed`. The extreme is
    then that failure, not the first mode's `no_bifurcation` (a claim that nothing bifurcates)."""
    eta_ref, _ = reference()
    sol = egjax.critical_ratios(thick(), MODES, eta_max=1.7, pole_factor=1e-30)
    assert names(sol) == ["no_bifurcation", "root_failed"]
    end = np.asarray(sol.critical.eta_end[0])
    assert end[0] == 1.7 and abs(end[1] - eta_ref[1]) <= 1e-6 * eta_ref[1]  # m = 8: at its (rejected) root
    assert_void(sol, "root_failed")


@pytest.mark.parametrize("code", egjax.METHOD_FAILURES)
@pytest.mark.parametrize("where", [0, 1, 2])
def test_every_method_failure_voids_the_extreme(code, where):
    """`egjax.extreme` on per-mode results: three modes ok, one failed with `code` (each of the
    five method failures, `singular_coordinate` included, which the lambda form reports for a
    whole state at once and so never mixes with ok modes on a real scene), at the position of
    the largest ratio, of another one, or first. Physics outcomes do not void it."""
    modes = np.array([4, 5, 6, 7])
    ratio = np.array([0.41, 0.43, 0.40, 0.42])
    result = np.zeros(4, np.int32)
    fail = [1, 3, 0][where]
    result[fail] = getattr(egjax.CODES, code)
    ratio_f = np.where(result == 0, ratio, np.nan)
    crit = egjax.Critical(eta=ratio_f, gamma=ratio_f, ratio=ratio_f, lam_i=ratio_f, lam_o=ratio_f,
                          result=result, eta_end=np.where(result == 0, np.nan, 1.5), stats={})
    sc = egjax.make_scene(Ro=1.5, Gv=0.5)
    ext = egjax.extreme(sc, crit, modes)
    assert sn(ext.result) == code and np.isnan(float(ext.ratio)) and int(ext.m) == -1
    for physics in ("no_bifurcation", "no_equilibrium", "gent_locking"):
        result[fail] = getattr(egjax.CODES, physics)
        crit = egjax.Critical(eta=ratio_f, gamma=ratio_f, ratio=ratio_f, lam_i=ratio_f, lam_o=ratio_f,
                              result=result, eta_end=np.where(result == 0, np.nan, 1.5), stats={})
        ext = egjax.extreme(sc, crit, modes)
        best = int(np.nanargmax(ratio_f))
        assert sn(ext.result) == "ok" and int(ext.m) == modes[best] and float(ext.ratio) == ratio_f[best]


def test_singular_coordinate_on_a_real_scene_voids_the_extreme():
    """The lambda form at the unloaded start (P = V = 0: lambda_i^3 = J_g, lambda constant
    through the shell) reports `singular_coordinate` for every mode; the extreme says so."""
    sol = egjax.critical_ratios(thick(), MODES, method=egjax.LambdaRiccati())
    assert names(sol) == ["singular_coordinate"] * 2
    assert_void(sol, "singular_coordinate")


# ------------------------------------------------------------------- traced branch points
def _slope_signs(br):
    """Per interior point of a traced branch: the sign of d(load)/d(lambda_i) by finite
    differences of the traced points, where the backward and forward differences agree (0 where
    they do not: a fold lies between the neighbours)."""
    n = int(br["n"])
    lam, mu = br["lam_i"][:n], br["mu"][:n]
    back = np.sign(np.diff(mu)[:-1] / np.diff(lam)[:-1])
    fwd = np.sign(np.diff(mu)[1:] / np.diff(lam)[1:])
    return np.where(back == fwd, back, 0.0), br["stable"][1:n - 1]


@pytest.mark.parametrize("along,kw,pattern", [
    # the ungrown Ro = 2, beta = 0.5 shell under voltage: pull-in at Vbar = 0.48419, then the
    # branch falls and, Gent-stiffened, rises again
    ("V", dict(Ro=2.0, P=0.0, Jm=20.0, alpha=0.0, beta=0.5, V=1.0), [1, -1, 1]),
    # a Ro = 1.2 Gent shell under pressure: the pressure maximum, then the snap-through minimum
    ("P", dict(Ro=1.2, V=0.0, P=0.0, Jm=20.0), [1, -1, 1]),
])
def test_the_stability_flag_of_traced_branch_points(along, kw, pattern):
    """`branch(...)["stable"]` (drawn solid; dashed where the load falls with lambda_i, unstable
    under load control) against the sign of the traced load's own slope: stable exactly where
    the load rises with lambda_i. Both parts are met, in the order rising, falling, rising."""
    br = egjax.branch(egjax.make_scene(**kw), along)
    assert int(br["n_folds"]) == 2
    sign, stable = _slope_signs(br)
    known = sign != 0
    assert known.sum() >= int(br["n"]) - 6  # a fold costs at most two undecided points
    np.testing.assert_array_equal(stable[known], sign[known] > 0)
    runs = [int(s) for i, s in enumerate(sign[known]) if i == 0 or s != sign[known][i - 1]]
    assert runs == pattern


# ----------------------------------------------------------------------- first events
def test_first_events_reports_the_first_event_along_the_path():
    """A thick Gent shell under a small voltage (Ro = 2, Gv = 0.2, Vbar = 0.05, beta = 0.5): all
    four modes wrinkle, at different eta. The map's event is the first along the path, i.e. the
    smallest critical eta over the modes, with its mode and ratio (for Gv < 1 also the extreme
    CGR), from per-mode critical ratios of the same scene; the mode listed first (m = 3) wrinkles
    last. At Vbar = 0.6 the load ramp meets pull-in before any growth: a fold at eta = 1."""
    kw = dict(Ro=2.0, P=0.0, Gv=0.2, Jm=20.0, beta=0.5)
    modes = [3, 12, 8, 5]
    sol = egjax.critical_ratios(egjax.make_scene(**kw, V=0.05), modes)
    assert all(c == "ok" for c in names(sol))
    eta = np.asarray(sol.critical.eta[0])
    first = int(np.argmin(eta))
    assert modes[first] != modes[0] and modes[int(np.argmax(eta))] == 3
    ev = egjax.first_events(egjax.make_scene(**kw, V=0.05), modes, V=[0.05, 0.6], Ro=[2.0])
    assert egjax.EVENTS[int(ev["event"][0, 0])] == "wrinkling"
    assert int(ev["m_cr"][0, 0]) == modes[first] == int(sol.extreme.m[0])
    assert abs(float(ev["eta"][0, 0]) - eta[first]) <= 1e-12 * eta[first]
    assert abs(float(ev["ratio"][0, 0]) - float(sol.extreme.ratio[0])) <= 1e-12
    assert egjax.EVENTS[int(ev["event"][1, 0])] == "fold" and float(ev["eta"][1, 0]) == 1.0
