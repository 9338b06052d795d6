"""Shared test helpers: closed forms (Eq. 57), finite differences, an independent shooting reference."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import scipy.integrate as si
import scipy.optimize as so

import egjax
from egjax._base_state import local_state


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


def shooting_residual(scene, state, m, *, rtol=1e-12):
    """Independent route to the bifurcation residual: direct shooting of the Stroh system
    dY/dt = (J_g/lambda^3) G Y (SciPy DOP853) from the traction-free outer face, Y = [I; 0], with
    the Stroh matrix assembled from the *closed-form* moduli of Eq. 57 and tau_rr integrated alongside;
    residual det(S - Z_i U) at the inner face (the classical determinant method)."""
    Jm = None if isinstance(scene.material, egjax.NeoHookean) else float(scene.material.Jm)
    electric = scene.electric is not None
    al = float(scene.electric.alpha) if electric else 0.0
    be = float(scene.electric.beta) if electric else 0.0
    n = 3 if electric else 2
    kappa = np.sqrt(m * (m + 1.0))

    @jax.jit
    def G_at(t, tau):
        loc = local_state(scene, jnp.exp(t), state.lam_i, state.gamma, state.eta, state.c)
        D = loc.D * (loc.lam**2 if isinstance(scene.convention, egjax.Paper) else 1.0)
        A0, G0, K0 = closed_form_moduli(loc.A, D, Jm, al, be)
        if electric:
            G = egjax._stroh.stroh_electroelastic(A0, G0, K0, tau, kappa)
        else:
            G = egjax._stroh.stroh_mechanical(A0, tau, kappa)
        return G, loc.dlog_r, loc.hoop

    def f(t, y):
        Y = y[:-1].reshape(2 * n, n)
        G, dl, hoop = (np.asarray(v) for v in G_at(t, y[-1]))
        return np.concatenate([(dl * G @ Y).ravel(), [dl * 2 * hoop]])

    y0 = np.concatenate([np.vstack([np.eye(n), np.zeros((n, n))]).ravel(), [0.0]])
    sol = si.solve_ivp(f, (np.log(float(scene.Ro)), 0.0), y0, method="DOP853", rtol=rtol, atol=1e-14)
    Y = sol.y[:-1, -1].reshape(2 * n, n)
    Zi = np.asarray(egjax.inner_impedance(scene, kappa))
    return np.linalg.det(Y[n:] - Zi @ Y[:n])


def shooting_critical_eta(scene, m, eta_lo, eta_hi, lam_guess, *, rtol=1e-12):
    """Critical eta in [eta_lo, eta_hi] by brentq on the shooting residual."""
    def g(eta):
        st = egjax.base_state_at(scene, egjax.path_gamma(scene, eta), eta, lam_guess * eta / eta_lo)
        assert int(st.result) == 0
        return shooting_residual(scene, st, m, rtol=rtol)

    return so.brentq(g, eta_lo, eta_hi, xtol=1e-14, rtol=1e-13)
