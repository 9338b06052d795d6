"""Shared test helpers: closed forms of the Gent energy and of Eq. 57 (the independent model is `reference.py`)."""

from __future__ import annotations

import jax.numpy as jnp


def gent_derivatives(I1, Jm):
    """W' and W'' of the Gent energy (Jm=None: neo-Hookean)."""
    if Jm is None:
        return 0.5, 0.0
    x = 1.0 - (I1 - 3.0) / Jm
    return 0.5 / x, 0.5 / (Jm * x**2)


def closed_form_moduli(A, D, Jm, alpha, beta):
    """Eq. 57 with A0_jilk = 4 W'' b_ij b_kl + 2 W' d_ik b_jl + beta d_ik D_j D_l (index map p=j,i=i,q=l,j=k),
    Gamma0_jik = beta (d_jk D_i + d_ik D_j), K0 = alpha b^-1 + beta I."""
    b = A @ A.T
    W1, W11 = gent_derivatives(jnp.trace(b), Jm)
    d = jnp.eye(3)
    A0 = (4 * W11 * jnp.einsum("ij,kl->jilk", b, b) + 2 * W1 * jnp.einsum("ik,jl->jilk", d, b)
          + beta * jnp.einsum("ik,j,l->jilk", d, D, D))
    G0 = beta * (jnp.einsum("jk,i->jik", d, D) + jnp.einsum("ik,j->jik", d, D))
    K0 = alpha * jnp.linalg.inv(b) + beta * d
    return A0, G0, K0


def mooney_rivlin(I1, I2, c2):
    """W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2: a user's energy for `[material] energy = "helpers:mooney_rivlin"`."""
    return 0.5 * ((1.0 - c2) * (I1 - 3.0) + c2 * (I2 - 3.0))
