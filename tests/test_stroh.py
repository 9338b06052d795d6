"""Stroh matrix (Appendix B) properties: stress-free spectrum, mechanical block, symmetry structure."""

import jax.numpy as jnp
import numpy as np
import pytest

import egjax
from egjax import base_state, make_scene, stroh_matrix


@pytest.mark.parametrize("m", [2, 5, 11])
@pytest.mark.parametrize("electric", [True, False])
def test_stress_free_eigenvalues(m, electric):
    """Isotropically grown free shell: eigenvalues m+1, m-1, -m, -m-2 (and m, -m-1 for the field)."""
    sc = make_scene(Ro=1.5, Jm=20.0, V=0.0, P=0.0, electric=electric)
    st = base_state(sc, 1.2, 1.2)
    G, _ = stroh_matrix(sc, st, 1.3, jnp.asarray(0.0), jnp.sqrt(m * (m + 1.0)))
    ev = np.sort(np.linalg.eigvals(np.asarray(G)).real)
    expect = [m + 1, m - 1, -m, -m - 2] + ([m, -m - 1] if electric else [])
    np.testing.assert_allclose(ev, np.sort(expect), atol=1e-10)


def test_mechanical_system_is_the_block_of_the_electric_one_at_zero_field():
    sce = make_scene(Ro=1.5, Jm=20.0, V=0.0, P=0.01, electric=True)
    scm = make_scene(Ro=1.5, Jm=20.0, V=0.0, P=0.01)
    st = base_state(scm, 1.4, 1.1)
    k = jnp.sqrt(6.0 * 7.0)
    G6, _ = stroh_matrix(sce, st, 1.2, jnp.asarray(-0.003), k)
    G4, _ = stroh_matrix(scm, st, 1.2, jnp.asarray(-0.003), k)
    idx = [0, 1, 3, 4]
    np.testing.assert_allclose(np.asarray(G6)[np.ix_(idx, idx)], G4, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("conv", ["consistent", "paper"])
def test_symmetry_structure_with_flipped_potential(conv):
    """With the potential's sign flipped, G12 and G21 are symmetric and G22 = -G11^T - I
    (for the consistent moduli; the paper's D_R moduli are still of this form, being Hessians of a
    modified energy)."""
    sc = make_scene(Ro=1.4, Jm=15.0, V=0.3, P=0.02, alpha=0.2, beta=0.5, convention=conv)
    st = base_state(sc, 1.2, 1.1)
    assert int(st.result) == 0
    G, _ = stroh_matrix(sc, st, 1.15, jnp.asarray(-0.01), jnp.sqrt(20.0))
    Pm = np.diag([1, 1, 1, 1, 1, -1.0])
    G = Pm @ np.asarray(G) @ Pm
    G11, G12, G21, G22 = G[:3, :3], G[:3, 3:], G[3:, :3], G[3:, 3:]
    np.testing.assert_allclose(G12, G12.T, atol=1e-12)
    np.testing.assert_allclose(G21, G21.T, atol=1e-12)
    np.testing.assert_allclose(G22, -G11.T - np.eye(3), atol=1e-12)


def test_inner_impedance_eq58():
    sc = make_scene(Ro=1.2, P=0.3, V=0.1)
    Z = np.asarray(egjax.inner_impedance(sc, jnp.asarray(np.sqrt(12.0))))
    k = np.sqrt(12.0)
    np.testing.assert_allclose(Z, [[-0.6, 0.3 * k, 0], [0.3 * k, -0.3, 0], [0, 0, 0]], atol=1e-15)
