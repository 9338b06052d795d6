"""A derivative-free bracketing root finder for Optimistix (Chandrupatla's method).

Why not Newton for the critical eta: every evaluation of the bifurcation residual is a
base-state solve plus a Riccati integration through the thickness. Newton needs its derivative,
i.e. a forward-mode pass through both (a second copy of the ODE solve in the compiled program,
which doubled the program's size and its compile time), and it may leave the bracket that the
scan found. Chandrupatla's method (T. R. Chandrupatla, Adv. Eng. Softw. 28 (1997) 145) keeps a
sign-changing bracket, steps by inverse quadratic interpolation where the last three points
make it safe (the test on xi and phi below) and by bisection otherwise, so it converges
superlinearly at a simple root and never leaves the bracket; only residual values are needed.

`Chandrupatla` is an `optimistix.AbstractRootFinder`, used through `optimistix.root_find` with
the options `lower`, `upper` (the bracket) and `f_lower`, `f_upper` (the residual there, of
opposite signs: a scan has them already, so no evaluation is spent on the ends). The growth-path
search (`_search.py`) drives the same rule (`_bracket.ChandrupatlaRule`) step by step on the host,
for every bracket of a batch at once, between the kernels that evaluate the residual.

The solution is the evaluated point with the smallest |f| (the bracket ends given in the options
do not count: their values may come from a looser tolerance), with the auxiliary output of the
evaluation there. The final state carries `f_best`, so a caller can check that |f| has really
dropped: a sign change through a pole of the residual keeps |f| large.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, Float, PyTree

from ._bracket import ChandrupatlaRule, ChandrupatlaState, secant

__all__ = ["Chandrupatla", "ChandrupatlaState", "bracket_root", "secant"]


class Chandrupatla(optx.AbstractRootFinder):
    """Chandrupatla's bracketing method (inverse quadratic interpolation or bisection).

    **Arguments:**

    - `rtol`, `atol`: stop once the bracket is narrower than `2 (rtol |x| + atol)`.
    """

    rtol: float
    atol: float
    norm: ClassVar[Callable] = jnp.abs

    def start(self, y, lower, upper, f_lower, f_upper, aux) -> ChandrupatlaState:
        """State for the bracket [lower, upper]; the first trial point is y (clipped inside)."""
        return ChandrupatlaRule(self.rtol, self.atol).start(y, lower, upper, f_lower, f_upper, aux)

    next_point = staticmethod(ChandrupatlaRule.next_point)

    def update(self, state: ChandrupatlaState, xt, ft, aux) -> ChandrupatlaState:
        """The state after evaluating f(xt) = ft (xt = `next_point(state)`)."""
        return ChandrupatlaRule(self.rtol, self.atol).update(state, xt, ft, aux)

    # The optimistix.AbstractRootFinder interface.
    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        del fn, args, tags
        as_f = lambda v: jnp.asarray(v, f_struct.dtype)
        aux0 = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), aux_struct)
        return self.start(y, as_f(options["lower"]), as_f(options["upper"]), as_f(options["f_lower"]),
                          as_f(options["f_upper"]), aux0)

    def step(self, fn, y, args, options, state: ChandrupatlaState, tags):
        del y, options, tags
        xt = self.next_point(state)
        ft, aux = fn(xt, args)
        return xt, self.update(state, xt, ft, aux), aux

    def terminate(self, fn, y, args, options, state: ChandrupatlaState, tags):
        del fn, y, args, options, tags
        return state.done, optx.RESULTS.where(jnp.isfinite(state.fa), optx.RESULTS.successful,
                                              optx.RESULTS.nonlinear_divergence)

    def postprocess(self, fn, y, aux, args, options, state: ChandrupatlaState, tags, result):
        del fn, y, aux, args, options, tags, result
        return state.x_best, state.aux_best, {}


def bracket_root(
    fn: Callable[[Float[Array, ""], Any], tuple[Float[Array, ""], PyTree]],
    lower,
    upper,
    f_lower,
    f_upper,
    *,
    rtol: float,
    atol: float = 0.0,
    max_steps: int = 48,
    args: Any = None,
):
    """Root of `fn` (returning `(value, aux)`) in [lower, upper] by `optimistix.root_find` with
    `Chandrupatla`, started from the secant estimate. `sol.state.f_best` is the residual at
    `sol.value`."""
    return optx.root_find(
        fn, Chandrupatla(rtol=rtol, atol=atol), secant(lower, upper, f_lower, f_upper), args=args, has_aux=True,
        options=dict(lower=lower, upper=upper, f_lower=f_lower, f_upper=f_upper),
        max_steps=max_steps, throw=False,
    )
