"""Moduli by autodiff against Eq. 57, their identities, and objectivity of the energy."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import closed_form_moduli

import egjax
from egjax._constitutive import elastic_moduli, electroelastic_moduli, moduli_principal

rng = np.random.default_rng(0)


def random_state():
    F = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
    F /= np.cbrt(np.linalg.det(F))  # det A = 1 (incompressible)
    return F, 0.7 * rng.standard_normal(3)


@pytest.mark.parametrize("Jm", [None, 20.0, 2.5])
@pytest.mark.parametrize("k", range(4))
def test_autodiff_moduli_equal_eq57(Jm, k):
    A, D = random_state()
    mat = egjax.NeoHookean() if Jm is None else egjax.Gent(Jm)
    el = egjax.Electric(0.3, 0.6)
    A0, G0, K0 = electroelastic_moduli(mat, el, jnp.asarray(A), jnp.asarray(D))
    A0c, G0c, K0c = closed_form_moduli(A, D, Jm, 0.3, 0.6)
    np.testing.assert_allclose(A0, A0c, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(G0, G0c, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(K0, K0c, rtol=1e-12, atol=1e-12)
    # The mechanical scene's moduli are the D = 0 part.
    A0m = elastic_moduli(mat, jnp.asarray(A))
    A0z, _, _ = closed_form_moduli(A, np.zeros(3), Jm, 0.3, 0.6)
    np.testing.assert_allclose(A0m, A0z, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("Jm", [None, 7.0])
def test_moduli_identities(Jm):
    """A0_jilk = A0_lkji and A0_jilk - A0_ijlk = d_ik s_jl - d_jk s_il, s = tau + q I = 2 W1 b + beta D D."""
    A, D = random_state()
    mat = egjax.NeoHookean() if Jm is None else egjax.Gent(Jm)
    beta = 0.4
    A0, _, _ = electroelastic_moduli(mat, egjax.Electric(0.2, beta), jnp.asarray(A), jnp.asarray(D))
    A0 = np.asarray(A0)
    np.testing.assert_allclose(A0, np.transpose(A0, (2, 3, 0, 1)), atol=1e-12)
    b = A @ A.T
    W1 = float(jax.grad(mat.strain_energy)(jnp.trace(b)))
    s = 2 * W1 * b + beta * np.outer(D, D)
    d = np.eye(3)
    lhs = A0 - np.transpose(A0, (1, 0, 2, 3))
    rhs = np.einsum("ik,jl->jilk", d, s) - np.einsum("jk,il->jilk", d, s)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)


def test_objectivity():
    A, D = random_state()
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    Dg = np.linalg.solve(A, D)
    f = lambda a: egjax.omega(egjax.Gent(5.0), egjax.Electric(0.3, 0.5), jnp.asarray(a), jnp.asarray(Dg))
    assert abs(float(f(Q @ A)) - float(f(A))) < 1e-13


def test_principal_pushforward_equals_general():
    a = np.array([0.8**-2, 0.8, 0.8])
    D = np.array([0.3, 0.0, 0.0])
    mat, el = egjax.Gent(12.0), egjax.Electric(0.1, 0.5)
    full = electroelastic_moduli(mat, el, jnp.diag(a), jnp.asarray(D))
    fast = moduli_principal(mat, el, jnp.asarray(a), jnp.asarray(D))
    for x, y in zip(full, fast, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(elastic_moduli(mat, jnp.diag(a)), moduli_principal(mat, None, jnp.asarray(a), None),
                               rtol=1e-13, atol=1e-13)


def test_no_nan_gradient_at_equibiaxial_state():
    """Invariants, no eigh: derivatives at the repeated-eigenvalue base state are finite."""
    mat = egjax.Gent(10.0)
    g = jax.grad(lambda a: jnp.sum(moduli_principal(mat, None, jnp.stack([a**-2, a, a]), None)))(1.0)
    assert np.isfinite(float(g))


def test_make_scene_under_jit_with_python_constants():
    """Inside jit, jnp.asarray of a Python constant is a tracer: make_scene must still pick the
    material and the coupling from the Python values (a Gent J_m = 2, an electric V = 0.8)."""
    sc = jax.jit(lambda b: egjax.make_scene(Jm=2.0, V=0.8, beta=b))(0.1)
    assert isinstance(sc.material, egjax.Gent) and sc.electric is not None
    nh = jax.jit(lambda b: egjax.make_scene(Jm=float("inf"), V=0.0, beta=b, electric=None))(0.1)
    assert isinstance(nh.material, egjax.NeoHookean) and nh.electric is None  # by the voltage alone
    kept = jax.jit(lambda b: egjax.make_scene(Jm=float("inf"), V=0.0, beta=b))(0.1)
    assert kept.electric is not None  # an explicit beta keeps the coupling at V = 0


@pytest.mark.parametrize("electric", [True, False])
@pytest.mark.parametrize("Jm", [None, 6.0])
def test_principal_components_equal_the_closed_form_tensors(electric, Jm):
    """The solver's 7-direction Hessian (`principal_components`) against Eq. 57 in closed form, at
    a principal state with a radial field."""
    from egjax._constitutive import components_from_tensors, principal_components

    a = np.array([0.83**-2, 0.83, 0.83])
    D = np.array([0.37, 0.0, 0.0])
    mat = egjax.NeoHookean() if Jm is None else egjax.Gent(Jm)
    el = egjax.Electric(0.25, 0.6) if electric else None
    got = principal_components(mat, el, jnp.asarray(a), jnp.asarray(D) if electric else None)
    A0c, G0c, K0c = closed_form_moduli(np.diag(a), D if electric else np.zeros(3), Jm, 0.25, 0.6)
    want = components_from_tensors(A0c, G0c, K0c) if electric else components_from_tensors(A0c)
    assert sorted(got) == sorted(want)
    for k in want:
        assert abs(float(got[k]) - float(want[k])) <= 1e-12 * max(1.0, abs(float(want[k]))), k
