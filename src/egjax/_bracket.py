"""Chandrupatla's bracketing rule (T. R. Chandrupatla, Adv. Eng. Softw. 28 (1997) 145), written
once for both array modules: `jax.numpy` inside compiled programs (`_rootfind.Chandrupatla`, an
Optimistix root finder) and `numpy` in the host-driven growth search (`_search.py`), which refines
the brackets of a whole batch with it between kernel calls.

The bracket [a, b] keeps a sign change; the next point is the inverse quadratic interpolation
through the last three points where they make it safe (the test on xi and phi) and bisection
otherwise, so the rule converges superlinearly at a simple root and never leaves the bracket. The
solution is the evaluated point with the smallest |f| (`x_best`, `f_best`, and the auxiliary
output there, `aux_best`); a sign change through a pole keeps |f| large, which a caller checks.
This module imports no solver library (a warm process that only loads compiled programs never
imports Optimistix).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, PyTree, Scalar

__all__ = ["ChandrupatlaRule", "ChandrupatlaState", "secant"]


class ChandrupatlaState(NamedTuple):
    """The rule's state (a NamedTuple: a pytree inside programs, cheap to build on the host)."""

    a: Scalar  # newest point
    b: Scalar  # the other end of the bracket (f(a) f(b) <= 0)
    c: Scalar  # the point dropped last
    fa: Scalar
    fb: Scalar
    fc: Scalar
    t: Scalar  # next point is a + t (b - a)
    done: Bool[Array, ""]
    x_best: Scalar
    f_best: Scalar
    aux_best: PyTree


class ChandrupatlaRule(eqx.Module):
    """The rule's steps (`start`, `next_point`, `update`) for a stopping width `2 (rtol |x| + atol)`."""

    rtol: float
    atol: float

    def start(self, y, lower, upper, f_lower, f_upper, aux, xp=jnp) -> ChandrupatlaState:
        """State for the bracket [lower, upper]; the first trial point is y (clipped inside).
        `xp`: the array module (`jax.numpy` inside programs, `numpy` in the host-driven search of
        `_search.py`: the same rules either way)."""
        t = xp.clip((y - lower) / (upper - lower), 0.05, 0.95)
        t = xp.where(xp.isfinite(t), t, 0.5)
        return ChandrupatlaState(a=lower, b=upper, c=upper, fa=f_lower, fb=f_upper, fc=f_upper, t=t,
                                 done=xp.zeros(xp.shape(t), bool), x_best=lower + t * (upper - lower),
                                 f_best=xp.full_like(f_lower, xp.inf), aux_best=aux)

    @staticmethod
    def next_point(state: ChandrupatlaState):
        return state.a + state.t * (state.b - state.a)

    def update(self, state: ChandrupatlaState, xt, ft, aux, xp=jnp) -> ChandrupatlaState:
        """The state after evaluating f(xt) = ft (xt = `next_point(state)`)."""
        same = xp.sign(ft) == xp.sign(state.fa)
        c = xp.where(same, state.a, state.b)
        fc = xp.where(same, state.fa, state.fb)
        b = xp.where(same, state.b, state.a)
        fb = xp.where(same, state.fb, state.fa)
        a, fa = xt, ft
        better = xp.abs(ft) <= xp.abs(state.f_best)
        x_best = xp.where(better, xt, state.x_best)
        f_best = xp.where(better, ft, state.f_best)
        aux_best = jax.tree.map(lambda n, o: xp.where(better, n, o), aux, state.aux_best)
        xm = xp.where(xp.abs(fa) < xp.abs(fb), a, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            tlim = (self.rtol * xp.abs(xm) + self.atol) / xp.abs(b - c)
            done = (ft == 0) | (tlim > 0.5) | ~xp.isfinite(ft)
            # Inverse quadratic interpolation where the three points make it safe, else bisection.
            xi = (a - b) / (c - b)
            phi = (fa - fb) / (fc - fb)
            iqi = (phi**2 < xi) & ((1 - phi) ** 2 < 1 - xi)
            t_iqi = fa / (fb - fa) * fc / (fb - fc) + (c - a) / (b - a) * fa / (fc - fa) * fb / (fc - fb)
            t = xp.clip(xp.where(iqi, t_iqi, 0.5), tlim, 1 - tlim)
        t = xp.where(xp.isfinite(t), t, 0.5)
        return ChandrupatlaState(a=a, b=b, c=c, fa=fa, fb=fb, fc=fc, t=t, done=done, x_best=x_best,
                                 f_best=f_best, aux_best=aux_best)


def secant(lower, upper, f_lower, f_upper, xp=jnp):
    """Regula-falsi estimate of the root in [lower, upper] (the midpoint where it is undefined)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x0 = lower - f_lower * (upper - lower) / (f_upper - f_lower)
    return xp.where(xp.isfinite(x0), x0, 0.5 * (lower + upper))
