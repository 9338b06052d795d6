"""Electroelastic moduli by automatic differentiation, pushed forward with A (Eq. 40-43, 57).

A*_{a i b k} = d^2 Omega / dA_{i a} dA_{k b},  Gamma*_{a i b} = d^2 Omega / dA_{i a} dDg_b,
K*_{a b} = d^2 Omega / dDg_a dDg_b, and with the *elastic* deformation A (docs/conventions.md: the text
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


# The components of the pushed-forward moduli that the Stroh matrix of Eq. A1-A2 uses (indices
# 1 = r, 2 = theta, 3 = phi as in the paper; 0-based in the code).
COMPONENTS = ("A1111", "A1122", "A2222", "A2233", "A1212", "A2121", "A1221", "G122", "G221", "G111", "K11", "K22")


def components_from_tensors(A0, G0=None, K0=None) -> dict:
    """The `COMPONENTS` read off full moduli tensors (G0 = K0 = None: a mechanical scene)."""
    out = dict(A1111=A0[0, 0, 0, 0], A1122=A0[0, 0, 1, 1], A2222=A0[1, 1, 1, 1], A2233=A0[1, 1, 2, 2],
               A1212=A0[0, 1, 0, 1], A2121=A0[1, 0, 1, 0], A1221=A0[0, 1, 1, 0])
    if G0 is not None:
        out.update(G122=G0[0, 1, 1], G221=G0[1, 1, 0], G111=G0[0, 0, 0], K11=K0[0, 0], K22=K0[1, 1])
    return out


def principal_components(material: AbstractMaterial, electric: Electric | None, a: Float[Array, " 3"], D) -> dict:
    """`COMPONENTS` at A = diag(a) and the Eulerian D (radial), by `jax.hessian` of Omega.

    The Stroh matrix needs second derivatives of Omega(A, D_g) in seven directions only: the
    diagonal entries A_11, A_22, A_33, the shear entries A_12, A_21 and D_g1, D_g2. So the Hessian
    is taken of Omega restricted to that 7-dimensional family, A = diag(a) + sum z_k E_k,
    D_g = D_g0 + ..., at z = 0 (a 7 x 7 Hessian instead of 12 x 12, 5 x 5 without field; it is
    the solver's hot path), and pushed forward as in `moduli_principal`:
    A0_jilk = a_j a_l d2Omega/dA_ij dA_lk-shaped products, Gamma0_jik = a_j / a_k (...),
    K0_ij = (...) / (a_i a_j). Equal to the full tensors' components (tested).
    """
    n = 5 if electric is None else 7
    # (i, a) of each A direction: A_00, A_11, A_22, A_10, A_01  (HAA[i, a, k, b] = d2/dA_ia dA_kb)
    dirs = ((0, 0), (1, 1), (2, 2), (1, 0), (0, 1))
    E = jnp.zeros((n, 3, 3))
    for k, (i, j) in enumerate(dirs):
        E = E.at[k, i, j].set(1.0)
    A = jnp.diag(a)

    if electric is None:
        f = lambda z: omega_elastic(material, A + jnp.tensordot(z, E, 1))  # noqa: E731
    else:
        Dg = D / a
        ED = jnp.zeros((n, 3)).at[5, 0].set(1.0).at[6, 1].set(1.0)
        f = lambda z: omega(material, electric, A + jnp.tensordot(z, E, 1), Dg + z @ ED)  # noqa: E731
    H = jax.hessian(f)(jnp.zeros(n, a.dtype))
    a0, a1, a2 = a[0], a[1], a[2]
    out = dict(
        A1111=H[0, 0] * a0 * a0,  # HAA[0,0,0,0] a_0^2
        A1122=H[0, 1] * a0 * a1,  # HAA[0,0,1,1] a_0 a_1
        A2222=H[1, 1] * a1 * a1,
        A2233=H[1, 2] * a1 * a2,
        A1212=H[3, 3] * a0 * a0,  # A0[0,1,0,1] = HAA[1,0,1,0] a_0^2
        A2121=H[4, 4] * a1 * a1,  # A0[1,0,1,0] = HAA[0,1,0,1] a_1^2
        A1221=H[3, 4] * a0 * a1,  # A0[0,1,1,0] = HAA[1,0,0,1] a_0 a_1
    )
    if electric is not None:
        out.update(
            G122=H[3, 6] * a0 / a1,  # G0[0,1,1] = HAD[1,0,1] a_0/a_1
            G221=H[1, 5] * a1 / a0,  # G0[1,1,0] = HAD[1,1,0] a_1/a_0
            G111=H[0, 5],  # G0[0,0,0] = HAD[0,0,0]
            K11=H[5, 5] / (a0 * a0),
            K22=H[6, 6] / (a1 * a1),
        )
    return out
