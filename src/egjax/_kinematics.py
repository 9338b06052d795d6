"""Kinematics of the spherically symmetric state and of the growth path (Eq. 16-17, Section 5.1).

A leaf module (it imports nothing from egjax): the base state, the constitutive layer, the
continuation, the limit points and the growth-path search all take these formulas from here.

Lengths are in units of the inner reference radius R_i. With the growth G = diag(gamma, eta, eta)
and J_g = det G = gamma eta^2, incompressibility of the elastic part gives (Eq. 17)

    r^3 = r_i^3 + J_g (R^3 - 1),    lambda = r/R,    r_i = lambda_i,

and the elastic deformation is A = diag(a^-2, a, a) with a = lambda/eta (Eq. 16), whose first
invariant is I1 = a^-4 + 2 a^2.

The growth path of Section 5.1 is eta > 1 with gamma = (eta - 1)/Gv + 1, so that
eta/gamma runs from 1 (eta = 1) towards Gv (eta -> infinity); eta/gamma = rho at
eta = rho (1 - Gv)/(rho - Gv).
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["first_invariant", "growth_jacobian", "path_eta", "path_gamma", "radius", "stretches"]


def growth_jacobian(gamma, eta):
    """J_g = det G = gamma eta^2 (Eq. 17)."""
    return gamma * eta**2


def radius(R, lam_i, Jg):
    """The current radius r of the reference radius R: r^3 = lambda_i^3 + J_g (R^3 - 1) (Eq. 17)."""
    return jnp.cbrt(lam_i**3 + Jg * (R**3 - 1.0))


def stretches(R, lam_i, Jg):
    """(r, lambda = r/R) at the reference radius R (Eq. 17)."""
    r = radius(R, lam_i, Jg)
    return r, r / R


def first_invariant(a):
    """I1 = a^-4 + 2 a^2 of the elastic deformation A = diag(a^-2, a, a) (Eq. 16)."""
    return a**-4 + 2 * a**2


def path_gamma(scene, eta):
    """gamma on the growth path of the scene: gamma = (eta - 1)/Gv + 1 (Section 5.1)."""
    return (eta - 1.0) / scene.Gv + 1.0


def path_eta(scene, rho):
    """eta at which eta/gamma = rho on the growth path: eta = rho (1 - Gv)/(rho - Gv)."""
    return rho * (1.0 - scene.Gv) / (rho - scene.Gv)
