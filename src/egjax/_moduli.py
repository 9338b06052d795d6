"""Electroelastic moduli by automatic differentiation, pushed forward with A (Eq. 40-43, 57).

A*_{a i b k} = d^2 Omega / dA_{i a} dA_{k b},  Gamma*_{a i b} = d^2 Omega / dA_{i a} dDg_b,
K*_{a b} = d^2 Omega / dDg_a dDg_b, and with the *elastic* deformation A (NOTES.md: the text
under Eq. 43 writes F; with F the moduli are wrong by O(1)):

    A0_{jilk} = A_{ja} A_{lb} A*_{aibk},  Gamma0_{jik} = A_{ja} (A^-1)_{bk} Gamma*_{aib},
    K0_{ij} = (A^-1)_{ai} (A^-1)_{bj} K*_{ab}.

Closed forms (Eq. 57) live in the tests only.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._energy import omega, omega_elastic
from ._scene import AbstractMaterial, Electric

__all__ = ["elastic_moduli", "electroelastic_moduli"]


def elastic_moduli(material: AbstractMaterial, A: Float[Array, "3 3"]) -> Float[Array, "3 3 3 3"]:
    """A0 of a purely mechanical scene (no electric unknowns)."""
    H = jax.hessian(lambda a: omega_elastic(material, a))(A)  # H[i,a,k,b]
    return jnp.einsum("ja,lb,iakb->jilk", A, A, H)


def electroelastic_moduli(
    material: AbstractMaterial, electric: Electric, A: Float[Array, "3 3"], D: Float[Array, " 3"]
):
    """(A0, Gamma0, K0) at the elastic deformation A and the Eulerian displacement D = A D_g."""
    Ainv = jnp.linalg.inv(A)
    Dg = Ainv @ D
    f = lambda a, d: omega(material, electric, a, d)  # noqa: E731
    (HAA, HAD), (_, HDD) = jax.hessian(f, argnums=(0, 1))(A, Dg)
    A0 = jnp.einsum("ja,lb,iakb->jilk", A, A, HAA)
    G0 = jnp.einsum("ja,bk,iab->jik", A, Ainv, HAD)
    K0 = jnp.einsum("ai,bj,ab->ij", Ainv, Ainv, HDD)
    return A0, G0, K0


def _hessians(material, electric, A, Dg):
    if electric is None:
        return jax.hessian(lambda a: omega_elastic(material, a))(A), None, None
    f = lambda a, d: omega(material, electric, a, d)  # noqa: E731
    (HAA, HAD), (_, HDD) = jax.hessian(f, argnums=(0, 1))(A, Dg)
    return HAA, HAD, HDD


def moduli_principal(material: AbstractMaterial, electric: Electric | None, a: Float[Array, " 3"], D):
    """The same push-forward for a diagonal A = diag(a) (the spherically symmetric base state).

    The Hessians are still those of Omega by `jax.hessian`; only the push-forward uses that A is
    diagonal, A0_jilk = a_j a_l A*_jilk-shaped products, which avoids small batched matrix
    products on the solver's hot path. Returns A0 (and Gamma0, K0 when `electric` is given).
    """
    A = jnp.diag(a)
    Dg = None if electric is None else D / a
    HAA, HAD, HDD = _hessians(material, electric, A, Dg if Dg is not None else jnp.zeros(3))
    A0 = jnp.transpose(HAA * a[None, :, None, None] * a[None, None, None, :], (1, 0, 3, 2))
    if electric is None:
        return A0
    G0 = jnp.transpose(HAD * a[None, :, None] / a[None, None, :], (1, 0, 2))
    K0 = HDD / (a[:, None] * a[None, :])
    return A0, G0, K0
