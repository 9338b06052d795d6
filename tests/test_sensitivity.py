"""Derivatives of the critical ratio by implicit differentiation, against central finite differences.

Step sizes: h = 1e-4 x max(1, |x|) (1e-5 for Pbar): the truncation error of the central difference,
~h^2 |f'''|/6, is ~1e-9 relative here, and the noise of the forward solve (relative ~1e-11 at the
default tolerances) contributes ~1e-11/h ~ 1e-7, so 1e-6 relative agreement is a real test.
"""

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest

import egjax
from egjax._sensitivity import PARAMETERS, _scene_from

CONS, NH, PAPER = dict(convention="consistent"), dict(convention="consistent", Jm=None), dict(convention="paper")
POINTS = [
    # (fixed structure, differentiable parameters, m, parameters checked by finite differences)
    (CONS, dict(Gv=0.2, Jm=20.0, alpha=0.0, beta=0.1, V=0.0, P=-0.001, Ro=2.0), 8, ["Ro", "P", "Jm"]),
    # (slow: P and Jm of the same consistent structure are checked by the first point)
    pytest.param(CONS, dict(Gv=0.25, Jm=20.0, alpha=0.0, beta=0.1, V=0.0, P=0.02, Ro=2.0), 6, ["P", "Jm"],
                 marks=pytest.mark.slow),
    # (slow: 60 s for the programs of one more structure; the neo-Hookean scene's derivative in
    # Ro and P goes through the same implicit rule as the Gent points)
    pytest.param(NH, dict(Gv=0.2, alpha=0.0, beta=0.1, V=0.0, P=0.05, Ro=2.0), 5, ["Ro", "P"],
                 marks=pytest.mark.slow),
    (CONS, dict(Gv=0.2, Jm=20.0, alpha=0.3, beta=0.5, V=0.02, P=0.0, Ro=2.0), 6, ["alpha", "beta", "V"]),
    (PAPER, dict(Gv=0.5, Jm=20.0, alpha=0.0, beta=0.1, V=0.8, P=-0.001, Ro=1.1), 4, ["beta", "Jm", "V"]),
    (PAPER, dict(Gv=1.3, Jm=20.0, alpha=0.05, beta=0.1, V=0.2, P=-0.001, Ro=1.1), 6, ["alpha", "P", "Ro"]),
]

_fns = {}


def _fns_for(fixed):
    key = tuple(sorted((k, str(v)) for k, v in fixed.items()))
    if key not in _fns:
        def ratio(x, m):
            sc = _scene_from(x, dict(fixed))
            r, code = egjax.critical_ratio(sc, m)
            return r, code

        _fns[key] = (jax.jit(ratio), jax.jit(jax.jacfwd(lambda x, m: ratio(x, m)[0])),
                     jax.jit(jax.grad(lambda x, m: ratio(x, m)[0])))  # jit compiles on first call only
    return _fns[key]


@pytest.mark.parametrize("fixed,params,m,checked", POINTS)
def test_gradients_match_central_differences(fixed, params, m, checked):
    f, jac, grad = _fns_for(fixed)
    x = {k: jnp.asarray(v, jnp.float64) for k, v in params.items()}
    r, code = f(x, m)
    assert int(code) == 0
    J = jac(x, m)
    # reverse mode through the same implicit rule on the paper's structure (its transposition is
    # the same code for every structure; each reverse-mode program costs ~40 s of compilation)
    G = grad(x, m) if fixed is PAPER else J
    for k in checked:
        h = 1e-5 if k == "P" else 1e-4 * max(1.0, abs(params[k]))
        xp = dict(x, **{k: x[k] + h})
        xm = dict(x, **{k: x[k] - h})
        fd = (float(f(xp, m)[0]) - float(f(xm, m)[0])) / (2 * h)
        assert abs(float(J[k]) - fd) <= 1e-6 * max(abs(fd), 1e-3), (k, float(J[k]), fd)
        assert abs(float(G[k]) - float(J[k])) <= 1e-12 * max(1.0, abs(float(J[k])))


def test_sensitivity_equals_the_differentiated_critical_ratio():
    """Two routes to one derivative: `egjax.sensitivity` (the critical-ratio program, then a second
    program with the implicit-function Jacobian at its root, d rho = rho_eta d eta + rho_theta) and
    `jax.jacfwd` of the custom-JVP `critical_ratio` (the same rule inside one traced function)."""
    fixed, params, m, _ = POINTS[4]
    _, jac, _ = _fns_for(fixed)
    J = jac({k: jnp.asarray(v, jnp.float64) for k, v in params.items()}, m)
    out = egjax.sensitivity(m, **fixed, **params)
    assert egjax.status_name(out["result"]) == "ok" and set(out["grad"]) == set(PARAMETERS)
    for k, v in out["grad"].items():
        assert abs(float(v) - float(J[k])) <= 1e-9 * max(1e-3, abs(float(J[k]))), (k, float(v), float(J[k]))


@pytest.mark.slow  # 60 s (a vmapped Jacobian program); vmap of the forward solve is test_critical's
def test_vmap_of_gradient_equals_loop():
    fixed, params, m, _ = POINTS[4]
    _, jac, _ = _fns_for(fixed)
    Vs = jnp.array([0.7, 0.8])
    x = {k: jnp.asarray(v, jnp.float64) for k, v in params.items()}
    batched = jax.vmap(lambda V: jac(dict(x, V=V), m))(Vs)
    for i, V in enumerate(Vs):
        one = jac(dict(x, V=V), m)
        for k in x:
            np.testing.assert_allclose(batched[k][i], one[k], rtol=1e-12, atol=1e-14)


def test_gradient_is_nan_without_bifurcation():
    """Consistent model at the paper's Gv = 0.5 setting (paper's field, V = beta 0.8): no bifurcation."""
    f, jac, _ = _fns_for(CONS)
    x = {k: jnp.asarray(v, jnp.float64) for k, v in dict(Gv=0.5, Jm=20.0, alpha=0.0, beta=0.1, V=0.08, P=-0.001,
                                                         Ro=1.1).items()}
    r, code = f(x, 4)
    assert egjax.status_name(code) == "no_bifurcation" and np.isnan(float(r))
    assert all(np.isnan(float(v)) for v in jac(x, 4).values())


def test_inverse_design_of_beta():
    """Find beta giving a target critical ratio of mode 4 (paper convention) by Newton on the
    differentiable ratio (Optimistix; the Jacobian comes from the implicit rule)."""
    fixed, params, m, _ = POINTS[4]
    f, _, _ = _fns_for(fixed)
    x = {k: jnp.asarray(v, jnp.float64) for k, v in params.items()}
    target = 0.575

    def resid(beta, _):
        return f(dict(x, beta=beta), m)[0] - target

    sol = optx.root_find(resid, optx.Newton(rtol=1e-10, atol=1e-12), jnp.asarray(0.1), max_steps=20)
    assert abs(float(f(dict(x, beta=sol.value), m)[0]) - target) < 1e-9
    assert abs(float(sol.value) - 0.1) > 1e-3
