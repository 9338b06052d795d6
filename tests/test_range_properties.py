"""Property tests of ranges and ends (hypothesis, few examples): a trace or search that reports
nothing up to X agrees with a run over a larger range up to X; a reported fold is a fold of the
independently integrated load curve (`reference.py`: Vbar(lambda_i)^2 = p0/(p0 - p1) from the
SciPy outer traction at Vbar = 0 and 1, see `test_ranges.py`); results do not change when the
range is extended beyond the reported end.

The scenes vary in numbers only (one compiled program per test)."""

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st
from reference import Model

import egjax

FEW = settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


def _voltage_curve(md: Model):
    def V(li):
        p0 = md.outer_traction(li, 1.0, 1.0, P=md.P, V=0.0)
        p1 = md.outer_traction(li, 1.0, 1.0, P=md.P, V=1.0)
        return np.sqrt(p0 / (p0 - p1))

    return V


# J_m from 20: a stiffer Gent shell can lock before its voltage turns (Ro = 2, beta = 1, J_m = 8:
# the reference's Vbar(lambda_i) rises monotonically to locking, and egjax rightly says `no_fold`)
@FEW
@given(Ro=st.floats(1.1, 2.5), beta=st.floats(0.2, 1.0), Jm=st.floats(20.0, 60.0), frac=st.floats(0.3, 1.5))
def test_voltage_trace_up_to_X_agrees_with_the_longer_trace(Ro, beta, Jm, frac):
    """Gent shells at Pbar = 0 (consistent): the trace up to X (a fraction of the pull-in voltage,
    below or above it) reports exactly the folds of the full trace that lie below X, with `no_fold`
    where there are none; its end is at X. The full trace's first fold is a maximum of the SciPy
    Vbar(lambda_i) (value to 1e-8, slope zero, curvature negative); extending the stretch bound
    beyond the full trace's end changes none of its folds."""
    kw = dict(Ro=Ro, P=0.0, V=1.0, Jm=Jm, alpha=0.0, beta=beta, convention="consistent")
    sc = egjax.make_scene(**kw)
    full = egjax.limit_points(sc, "V")
    assert full.status == "ok" and full[0]["status"] == "ok"
    f0 = full[0]
    V = _voltage_curve(Model(**kw))
    h = 1e-4 * f0["lambda_i"]
    vm, v0, vp = V(f0["lambda_i"] - h), V(f0["lambda_i"]), V(f0["lambda_i"] + h)
    assert abs(v0 - f0["V"]) < 1e-8 * max(1.0, f0["V"])
    assert abs(vp - vm) / (2 * h) < 1e-5 and (vp - 2 * v0 + vm) / h**2 < 0
    X = frac * f0["V"]
    short = egjax.limit_points(sc, "V", mu_max=X)
    below = [p for p in full if p["V"] <= X and p["lambda_i"] <= short.end["lambda_i"]]
    assert len(short) == len(below) and short.status == ("ok" if below else "no_fold")
    for a, b in zip(short, below, strict=True):
        assert abs(a["V"] - b["V"]) < 1e-10 and abs(a["lambda_i"] - b["lambda_i"]) < 1e-8
    # the trace ends at X, or (X beyond the fold) where the full trace ends: locking, the bound
    assert ((short.end["reason"] == "range_end" and short.end["V"] >= X)
            or short.end["reason"] == full.end["reason"]), (short.end, full.end)
    if full.end["reason"] == "stretch_bound":
        longer = egjax.limit_points(sc, "V", stretch_max=1.2 * full.end["stretch_max"])
        assert [round(p["V"], 10) for p in longer][:len(full)] == [round(p["V"], 10) for p in full]


@FEW
@given(Ro=st.floats(1.1, 1.8), Gv=st.floats(0.15, 0.85), frac=st.floats(0.2, 0.9))
def test_growth_search_up_to_X_agrees_with_the_default_search(Ro, Gv, frac):
    """Unloaded Gent shells (consistent): with `eta_max = X` every mode the default search finds
    before X is found at the same eta (to 1e-9 relative: the grids differ, the root does not),
    every mode it finds beyond X, or not at all, is `no_bifurcation` with eta_end = X."""
    sc = egjax.make_scene(Ro=Ro, P=0.0, V=0.0, Gv=Gv, Jm=20.0, convention="consistent")
    modes = [3, 6, 10, 16]
    full = egjax.critical_ratios(sc, modes).critical
    ok = np.asarray(full.result[0]) == 0
    eta = np.asarray(full.eta[0])
    end = float(egjax.GrowthSearch().eta_end(sc))
    X = 1.0 + frac * ((float(np.nanmax(eta[ok])) if ok.any() else end) - 1.0)
    short = egjax.critical_ratios(sc, modes, eta_max=X).critical
    for j in range(len(modes)):
        code = egjax.status_name(short.result[0, j])
        if ok[j] and eta[j] < X * (1 - 1e-9):
            assert code == "ok" and abs(float(short.eta[0, j]) - eta[j]) <= 1e-9 * eta[j], (modes[j], code)
        elif ok[j] and eta[j] > X * (1 + 1e-9):
            assert code == "no_bifurcation" and float(short.eta_end[0, j]) == X, (modes[j], code)
