"""The growth-path search's safety rules, on synthetic residuals and end to end.

- the first bracket is the first sign change between two valid consecutive grid points;
- no bracket is accepted at or after an invalid point (a blow-up, a failed solve, the end of the
  branch): the method could not look there;
- a sign change through a pole is not a root (|residual| must drop by `pole_factor`);
- Chandrupatla's method (an Optimistix root finder) converges on a simple root, stays inside the
  bracket and reports a pole as such;
- end to end, a root that sits right next to a pole along eta is found.
"""

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

import egjax
from egjax._rootfind import Chandrupatla, bracket_root
from egjax._search import accept_root, scan_brackets

nan = np.nan


def brackets(values, valid=None):
    v = jnp.asarray(np.asarray(values, float).reshape(len(values), -1))
    ok = jnp.isfinite(v) if valid is None else jnp.asarray(np.asarray(valid).reshape(v.shape))
    k, found, k_res = scan_brackets(v, ok)
    return np.asarray(k), np.asarray(found), np.asarray(k_res)


def test_first_sign_change_is_the_bracket():
    k, found, _ = brackets([3.0, 2.0, 1.0, -1.0, -2.0, 1.0])
    assert found[0] and k[0] == 3  # bracket [2, 3], not the later change at 5
    k, found, k_res = brackets([3.0, 2.0, 1.0, 0.5])
    assert not found[0] and k_res[0] == 4  # no sign change: open to the end (no_bifurcation)


def test_zero_value_counts_as_a_sign_change():
    k, found, _ = brackets([1.0, 0.0, -1.0])
    assert found[0] and k[0] == 1


def test_no_bracket_at_or_after_an_invalid_point():
    # a blow-up (NaN) between the sign change: the change across it is not a bracket
    k, found, k_res = brackets([1.0, 2.0, nan, -1.0, -2.0])
    assert not found[0] and k_res[0] == 2
    # a valid sign change after an invalid point is not accepted either
    k, found, k_res = brackets([1.0, nan, 1.0, -1.0])
    assert not found[0] and k_res[0] == 1
    # invalid but finite (e.g. the impedance exceeded its bound): the flag decides, not the number
    k, found, k_res = brackets([1.0, 2.0, -3.0], valid=[True, True, False])
    assert not found[0] and k_res[0] == 2


def test_modes_are_independent():
    v = np.array([[1.0, 1.0, 1.0], [0.5, nan, -1.0], [-0.5, -1.0, -2.0]])
    k, found, k_res = brackets(v)
    assert found.tolist() == [True, False, True] and k.tolist() == [2, -1, 1] and k_res.tolist() == [2, 1, 1]


def test_pole_rejection():
    assert bool(accept_root(jnp.asarray(1e-9), 1.0, 1e-5))
    assert not bool(accept_root(jnp.asarray(1e3), 1.0, 1e-5))  # |f| grew: a pole
    assert not bool(accept_root(jnp.asarray(jnp.nan), 1.0, 1e-5))


def _solve(f, lo, hi, rtol=1e-12):
    g = lambda x, _: (f(x), x)
    return bracket_root(g, jnp.asarray(lo), jnp.asarray(hi), f(jnp.asarray(lo)), f(jnp.asarray(hi)), rtol=rtol)


def test_chandrupatla_simple_root_inside_the_bracket():
    f = lambda x: jnp.cos(x) - x  # root 0.7390851332151607
    sol = _solve(f, 0.0, 1.0)
    assert sol.result == optx.RESULTS.successful
    assert abs(float(sol.value) - 0.7390851332151607) < 1e-12
    assert int(sol.stats["num_steps"]) <= 10  # superlinear, not bisection (which needs ~40)
    # through optimistix.root_find with the solver object directly, and under vmap
    sols = jax.vmap(lambda a: _solve(lambda x: x**3 - a, 0.0, 3.0).value)(jnp.array([1.0, 8.0, 20.0]))
    np.testing.assert_allclose(sols, np.cbrt([1.0, 8.0, 20.0]), rtol=1e-12)


def test_chandrupatla_reports_a_pole_as_large_residual():
    """f = 1/(x - 0.3) changes sign at the pole x = 0.3 but has no root: the search's pole test
    rejects what the bracketing method converges to."""
    f = lambda x: 1.0 / (x - 0.3)
    sol = _solve(f, 0.0, 1.0)
    assert abs(float(sol.state.a) - 0.3) < 1e-9 and abs(float(sol.state.b) - 0.3) < 1e-9  # bracket -> pole
    scale = max(abs(float(f(0.0))), abs(float(f(1.0))))
    assert not bool(accept_root(sol.state.f_best, scale, 1e-5))
    assert isinstance(Chandrupatla(rtol=1e-8, atol=0.0), optx.AbstractRootFinder)


def test_root_next_to_a_pole_end_to_end():
    """Consistent model, strong area growth (Gv = 0.15, Ro = 1.3): along eta the paper's inner-start
    residual det Z(r_o) crosses zero at the critical state and runs into a pole within 1e-3 of it
    (|det Z| grows by 1e17 over that distance), so a sign-change search on it can mistake the pole
    for a root or miss the root. The default (outer start) is regular there and finds the root,
    the pole-free orthonormal frame agrees to 1e-9, and the inner start answers either the same
    root or an explicit non-ok status, never another number."""
    sc = egjax.make_scene(Ro=1.3, P=-0.001, V=0.0, Gv=0.15, Jm=20.0)
    m = [8, 15]
    out = egjax.critical_ratios(sc, m)
    assert [egjax.status_name(c) for c in np.asarray(out.critical.result[0])] == ["ok", "ok"]
    ortho = egjax.critical_ratios(sc, m, method=egjax.OuterOrthonormal())
    np.testing.assert_allclose(ortho.critical.ratio, out.critical.ratio, rtol=1e-9)
    eta, li = float(out.critical.eta[0, 0]), float(out.critical.lam_i[0, 0])
    probe = egjax.InnerRiccati(rtol=1e-12, blowup=1e300)
    vals = []
    for d in (-1e-7, 1e-7, 1e-3):
        e = eta * (1 + d)
        st = egjax.base_state_at(sc, egjax.path_gamma(sc, e), e, li * (1 + d))
        vals.append(float(probe.residual(sc, st, jnp.array([8.0])).value[0]))
    assert vals[0] * vals[1] < 0 and abs(vals[2]) > 1e12 * abs(vals[1])
    inner = egjax.critical_ratios(sc, m, method=egjax.InnerRiccati())
    for j in range(2):
        code = egjax.status_name(inner.critical.result[0, j])
        r = float(inner.critical.ratio[0, j])
        assert (code == "ok" and abs(r - float(out.critical.ratio[0, j])) < 1e-8) or (code != "ok" and np.isnan(r))
