"""Property-based tests (hypothesis) over random valid scenes and random invalid inputs.

- a base state is either `ok`, on the branch the independent reference follows (`reference.Model.
  follow`, brentq steps: loads at gamma = eta = 1, then growth) to 1e-9, and satisfies the radial
  equilibrium with both boundary conditions (d tau_rr/dr = 2 (tau_tt - tau_rr)/r integrated by
  SciPy from the state egjax returns: tau_rr(r_o) = 0 to 1e-10); or it carries a non-ok status
  with NaN numbers, and the reference's branch ends too - never a NaN with status ok, never a
  status where the reference finds the state;
- every critical result is either ok, with a finite ratio, and the independent reference's
  bifurcation residual (Riccati in r, SciPy) changes sign within 2e-8 relative of its eta; or a
  non-ok status with a NaN;
- every CLI subcommand and every sweep-config key refuses random invalid values with exit 2 and
  one line naming the parameter (no traceback, no output file).
"""

import contextlib
import io
import math

import numpy as np
from hypothesis import HealthCheck, Phase, example, given, settings, strategies as st
from reference import Model

import egjax
from egjax import cli

# no shrinking: each case costs a solve, and the failing case as generated is printed anyway
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
                phases=[Phase.explicit, Phase.generate])

scenes = st.fixed_dictionaries(dict(
    Ro=st.floats(1.05, 2.5), P=st.floats(-0.05, 0.12), V=st.floats(0.0, 0.9),
    Jm=st.one_of(st.none(), st.floats(0.3, 60)),
    alpha=st.floats(0.0, 0.5), beta=st.floats(0.05, 1.0), convention=st.sampled_from(["consistent", "paper"]),
    gamma=st.floats(0.8, 3.0), eta=st.floats(0.8, 3.0)))


@settings(max_examples=20, **SETTINGS)  # 40 with more time; 20 keep the suite in budget
@given(scenes)
# above the pull-in voltage
@example(dict(Ro=2.0, P=0.0, V=0.6, Jm=None, alpha=0.0, beta=0.5, convention="consistent", gamma=1.0, eta=1.0))
@example(dict(Ro=1.5, P=0.0, V=0.0, Jm=0.3, alpha=0.0, beta=0.5, convention="consistent", gamma=3.0, eta=0.8))  # locks
# loads past pull-in at gamma = eta = 1, an equilibrium again at the (shrunk) target growth: the
# branch ends on the load ramp (a continuation that stepped over s = 1 once reported ok here)
@example(dict(Ro=1.05, P=0.03904, V=0.73754, Jm=None, alpha=0.08083, beta=0.3, convention="paper", gamma=0.96066,
              eta=0.82215))
def test_base_state_is_an_equilibrium_or_says_why_not(p):
    kw = {k: v for k, v in p.items() if k not in ("gamma", "eta")}
    st_ = egjax.base_state(egjax.make_scene(**kw, electric=True), p["gamma"], p["eta"])
    code = egjax.status_name(st_.result)
    li = float(st_.lam_i)
    md = Model(Ro=p["Ro"], P=p["P"], V=p["V"], Jm=p["Jm"], alpha=p["alpha"], beta=p["beta"], convention=p["convention"])
    try:  # the reference follows the same path (loads at gamma = eta = 1, then growth) by brentq steps
        ref = md.follow(p["gamma"], p["eta"], steps=12)
    except RuntimeError:
        ref = None
    if code != "ok":
        assert math.isnan(li) and code in ("no_equilibrium", "gent_locking")
        assert ref is None, (p, code, ref)  # the reference's branch ends too
        return
    assert np.isfinite(li) and np.isfinite(float(st_.c))
    assert ref is not None and abs(li - ref) <= 1e-9 * ref, (p, li, ref)  # the same branch
    c = md.field_constant(li, p["gamma"], p["eta"])
    assert abs(c - float(st_.c)) <= 1e-10 * max(1.0, abs(c))
    tau_o = md.stress_ode(li, p["gamma"], p["eta"], c).y[0, -1]  # starts at tau_rr(r_i) = -P
    assert abs(tau_o) <= 1e-10 * max(1.0, abs(p["P"]))


growth = st.fixed_dictionaries(dict(
    Ro=st.floats(1.1, 2.5), P=st.floats(-0.02, 0.05), V=st.floats(0.0, 0.2), Jm=st.one_of(st.none(), st.floats(3, 40)),
    beta=st.floats(0.1, 1.0), Gv=st.one_of(st.floats(0.1, 0.6), st.floats(1.1, 2.0)),
    convention=st.sampled_from(["consistent", "paper"])))


@settings(max_examples=3, **SETTINGS)  # 12 with more time; 3 keep the suite in budget (each a new program)
@given(growth)
def test_critical_results_are_roots_or_statuses(p):
    sc = egjax.make_scene(**p, electric=True)
    c = egjax.critical_ratios(sc, [3, 6]).critical
    md = Model(**{k: v for k, v in p.items()})
    for j, m in enumerate((3, 6)):
        code, r = egjax.status_name(c.result[0, j]), float(c.ratio[0, j])
        if code != "ok":
            assert math.isnan(r)
            continue
        eta, li = float(c.eta[0, j]), float(c.lam_i[0, j])
        assert np.isfinite(r) and abs(r - eta / md.gamma_of(eta)) <= 1e-12 * r
        # the independent reference's residual changes sign across egjax's root: a root of the
        # reference model within 2e-8 relative of eta
        vals = []
        for e in (eta * (1 - 2e-8), eta * (1 + 2e-8)):
            lr = md.base_state(md.gamma_of(e), e, li, width=1e-6)
            vals.append(md.residual(lr, md.gamma_of(e), e, m))
        assert vals[0] * vals[1] < 0, (p, m, eta, vals)


# --- invalid inputs: every flag of every subcommand, every sweep-config key
BAD_NUMBERS = st.sampled_from(["nan", "abc", "-1e9", "", "1e400x", "inf", "-inf", "0x10"])
FLAGS = {
    "base": ["--Ro", "--P", "--V", "--alpha", "--beta", "--Jm", "--gamma", "--eta", "--lambda-i", "--c2", "--ogden"],
    "cgr": ["--Ro", "--P", "--V", "--alpha", "--beta", "--Jm", "--Gv", "--modes", "--rtol", "--eta-max", "--plot"],
    "sensitivity": ["--Ro", "--P", "--V", "--alpha", "--beta", "--Jm", "--Gv", "--m"],
    "limits": ["--Ro", "--P", "--V", "--alpha", "--beta", "--Jm", "--gamma", "--eta", "--Gv"],
    "events": ["--P", "--alpha", "--beta", "--Jm", "--Gv", "--V-grid", "--Ro-grid", "--Gv-grid", "--modes"],
    "demo": ["--modes"],
    "figures": ["--dpi"],
}
ALLOWED_INF = {"--Jm", "--eta-max"}
VALID_REST = {"events": ["--Gv-grid=0.5"]}  # a map needs its second axis


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(argv)
        except SystemExit as e:  # argparse's own refusals
            rc = e.code
    return rc, [x for x in err.getvalue().splitlines() if x.strip()], out.getvalue()


@settings(max_examples=80, **SETTINGS)
@given(st.sampled_from(sorted((c, f) for c, fs in FLAGS.items() for f in fs)), BAD_NUMBERS)
def test_cli_refuses_bad_values_naming_the_flag(cmd_flag, value):
    cmd, flag = cmd_flag
    if value == "inf" and flag in ALLOWED_INF:
        return
    if flag == "--P" and value == "-1e9":
        return  # a (huge) finite pressure is a valid input
    rest = [a for a in VALID_REST.get(cmd, []) if not flag.endswith("-grid") or "-grid" not in a]
    rc, lines, out = _run([cmd, *rest, f"{flag}={value}", "--json"])
    assert rc == 2, (cmd, flag, value, rc)
    assert out == "", (cmd, flag, value, out)
    assert len(lines) == 1 and "Traceback" not in lines[0], (cmd, flag, value, lines)
    assert flag in lines[0], (cmd, flag, value, lines)


SWEEP_KEYS = ["scene.Gv", "scene.P", "scene.V", "scene.beta", "scene.alpha", "scene.Jm", "scene.Ro", "scene.convention",
              "grid.V", "grid.m", "solver.rtol", "solver.eta_max", "solver.n_scan", "solver.chunk", "solver.method",
              "output.path"]
BAD_VALUES = st.sampled_from([-1.0, 0.0, float("nan"), "x", True, [1.0, -2.0], None, 1e-1, [], [1, 1]])


@settings(max_examples=80, **SETTINGS)
@given(st.sampled_from(SWEEP_KEYS), BAD_VALUES)
def test_sweep_config_refuses_bad_values_naming_the_key(tmp_path_factory, key, value):
    section, name = key.split(".")
    cfg = dict(scene=dict(Gv=0.5), grid=dict(m=[3, 4]), output=dict(path="x.nc"))
    if section == "grid" and not isinstance(value, list):
        value = [value]
    cfg.setdefault(section, {})[name] = value
    try:
        egjax.load_sweep_config(cfg)
    except egjax.ConfigError as e:
        assert key in str(e) or f"[{section}]" in str(e), (key, value, str(e))
        return
    # accepted: then the value must have been a valid one for that key
    valid = {("scene.P", -1.0), ("scene.P", 0.0), ("scene.V", 0.0), ("scene.beta", 0.0), ("scene.alpha", 0.0),
             ("solver.rtol", 1e-1), ("scene.Gv", 1e-1), ("scene.P", 1e-1), ("scene.V", 1e-1), ("scene.beta", 1e-1),
             ("scene.alpha", 1e-1), ("scene.Jm", 1e-1), ("grid.V", 0.0), ("grid.V", 1e-1)}
    assert (key, value if not isinstance(value, list) or len(value) != 1 else value[0]) in valid, (key, value)
