"""Chebyshev-Lobatto grids on [-1, 1]: nodes, coefficients, cumulative integrals, evaluation.

A function sampled at the n Lobatto points x_j = cos(pi j / (n - 1)), j = 0 .. n-1 (from +1 down
to -1, both ends included), has the interpolant p(x) = sum_k c_k T_k(x) with coefficients
c = C f (a discrete cosine transform, `coefficient_matrix`). Its integral from x_j to +1 is
(Q f)_j (`integration_matrix`: Clenshaw-Curtis quadrature, exact for polynomials of degree n - 1,
spectrally accurate for analytic f). The last coefficients measure the interpolation error: for
an analytic f they decay geometrically, and |c_{n-1}| + |c_{n-2}| bounds the error of the
interpolant up to a factor of order one (Trefethen, Approximation Theory and Approximation
Practice, Ch. 8), which `tail` reports relative to the size of f.

All matrices are NumPy float64 constants computed once per n; evaluation (`evaluate`) is an
unrolled sum of c_k T_k(x) with the three-term recurrence, pure jnp operations that fuse into
one loop in XLA.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np

__all__ = ["nodes", "coefficient_matrix", "integration_matrix", "evaluate", "tail"]


@functools.cache
def _matrices(n: int):
    if n < 3:
        raise ValueError(f"a Chebyshev-Lobatto grid needs n >= 3 nodes; got {n}")
    k = n - 1
    j = np.arange(n)
    x = np.cos(np.pi * j / k)
    # DCT-I: c_m = (2/k) sum'' f_j cos(pi j m / k), with the end terms of the sum halved and the
    # first and last coefficients halved.
    w = np.ones(n)
    w[0] = w[-1] = 0.5
    C = (2.0 / k) * np.cos(np.pi * np.outer(j, j) / k) * w[None, :]
    C[0] *= 0.5
    C[-1] *= 0.5
    # Antiderivative in coefficient space: int T_0 = T_1, int T_1 = T_2 / 4,
    # int T_m = T_{m+1} / (2 (m+1)) - T_{m-1} / (2 (m-1)) for m >= 2 (the constant is irrelevant).
    B = np.zeros((n + 1, n))
    B[1, 0] = 1.0
    B[2, 1] = 0.25
    for m in range(2, n):
        B[m + 1, m] += 1.0 / (2 * (m + 1))
        B[m - 1, m] -= 1.0 / (2 * (m - 1))
    T = np.cos(np.outer(np.arccos(np.clip(x, -1.0, 1.0)), np.arange(n + 1)))  # T_m(x_j)
    F = T @ B @ C  # the antiderivative at the nodes, from the values
    Q = F[0][None, :] - F  # int_{x_j}^{1} (x_0 = 1)
    return x, C, Q


def nodes(n: int) -> np.ndarray:
    """The n Lobatto points cos(pi j/(n-1)), from +1 to -1."""
    return _matrices(n)[0]


def coefficient_matrix(n: int) -> np.ndarray:
    """C (n x n) with c = C f: the Chebyshev coefficients of the interpolant of the values f."""
    return _matrices(n)[1]


def integration_matrix(n: int) -> np.ndarray:
    """Q (n x n) with (Q f)_j = int_{x_j}^{1} p(x) dx for the interpolant p of the values f."""
    return _matrices(n)[2]


def evaluate(coef, x):
    """sum_k coef[k] T_k(x): coef has the degree on its first axis (any trailing shape, which
    must broadcast with x's)."""
    n = coef.shape[0]
    t_prev, t = jnp.ones_like(x), x
    acc = coef[0] * t_prev + coef[1] * t
    for k in range(2, n):
        t_prev, t = t, 2.0 * x * t - t_prev
        acc = acc + coef[k] * t
    return acc


def tail(coef, axis: int = 0):
    """(|c_{n-1}| + |c_{n-2}|) / (max_k |c_k|), per function: the relative size of the part of the
    interpolant that a grid of half the resolution would miss."""
    c = jnp.moveaxis(jnp.abs(coef), axis, 0)
    scale = jnp.max(c, axis=0)
    return (c[-1] + c[-2]) / jnp.where(scale > 0, scale, 1.0)
