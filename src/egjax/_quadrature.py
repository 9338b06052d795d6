"""Through-thickness quadrature: a double-exponential (tanh-sinh) rule on [0, T].

Why not plain Gauss-Legendre: near Gent locking (1 - (I1 - 3)/J_m small) the integrands of
Eq. 27/28 are sharply peaked at a face (a 64-point Gauss rule was off by 6e-3 in
tau_rr(outer)). The tanh-sinh substitution x = tanh(pi/2 sinh u) clusters nodes double
exponentially at both ends, converges exponentially for analytic integrands, and is a fixed rule
of pure jnp operations, so every autodiff mode and vmap works through it.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

__all__ = ["Lobatto", "TanhSinh", "tanh_sinh_rule", "integrate"]


def tanh_sinh_rule(level: int = 7, umax: float = 3.2):
    """Nodes x in (-1, 1), weights, and 1 - x of the tanh-sinh rule on [-1, 1].

    2**level + 1 nodes with step h = umax / 2**(level-1); weights beyond |u| = 3.2 are below
    1e-16 relative and are dropped."""
    n = 2**level // 2
    h = umax / n
    u = h * np.arange(-n, n + 1)
    s = 0.5 * np.pi * np.sinh(u)
    x = np.tanh(s)
    w = h * 0.5 * np.pi * np.cosh(u) / np.cosh(s) ** 2
    # 1 - x computed without cancellation, for nodes close to the upper end.
    one_minus_x = np.exp(-s) / np.cosh(s)
    return x, w, one_minus_x


_X, _W, _OMX = tanh_sinh_rule()


def integrate(f, T, *, rule=(_X, _W, _OMX)):
    """Integral of f(t) over [0, T] (f vectorised over t)."""
    x, w, omx = (jnp.asarray(v) for v in rule)
    t = T * (1.0 - 0.5 * omx)  # = T (1 + x)/2, written with 1 - x for accuracy near t = T
    t = jnp.where(x < 0, 0.5 * T * (1.0 + x), t)
    return 0.5 * T * jnp.sum(w * f(t))


class TanhSinh(eqx.Module):
    """The tanh-sinh rule of `integrate` in t = ln R (129 nodes): robust where the integrand is
    peaked at a face (near Gent locking). The default of every base state."""

    def shell(self, Ro, lam_i, Jg):
        """Radii R and weights w with int g d ln r = sum w g(R) through the shell."""
        x, w, omx = (jnp.asarray(v) for v in (_X, _W, _OMX))
        T = jnp.log(Ro)
        t = jnp.where(x < 0, 0.5 * T * (1.0 + x), T * (1.0 - 0.5 * omx))
        R = jnp.exp(t)
        lam3 = (lam_i**3 + Jg * (R**3 - 1.0)) / R**3
        return R, 0.5 * T * w * Jg / lam3  # d ln r = (J_g / lambda^3) d ln R


class Lobatto(eqx.Module):
    """Clenshaw-Curtis quadrature on n Chebyshev-Lobatto points in ln r (`_chebyshev`): the grid
    of `TabulatedRiccati`'s Stroh tables, so that the base states of its search and its tables see
    the same radii. Spectrally accurate where the integrand is smooth in ln r (thin and moderately
    thick shells away from Gent locking: 17 points give the pressure of Eq. 27 to 1e-15 there);
    the table's `tail` says when it is not."""

    n: int = eqx.field(static=True, default=17)

    def shell(self, Ro, lam_i, Jg):
        from . import _chebyshev as cheb

        x = jnp.asarray(cheb.nodes(self.n))
        w = jnp.asarray(cheb.integration_matrix(self.n)[-1])  # int_{-1}^{1}
        r_o = jnp.cbrt(lam_i**3 + Jg * (Ro**3 - 1.0))
        half = 0.5 * (jnp.log(r_o) - jnp.log(lam_i))
        r = jnp.exp(jnp.log(lam_i) + (x + 1.0) * half)
        R = jnp.cbrt(1.0 + (r**3 - lam_i**3) / Jg)
        R = R.at[0].set(Ro).at[-1].set(1.0)
        return R, half * w
