"""Following the spherically symmetric state along a path of loads and growth (Eq. 27, 32).

The base state has one unknown, the inner stretch lambda_i, fixed by the pressure residual

    F(lambda_i, s) = P_int(lambda_i; gamma(s), eta(s), V(s)) - P(s) = 0,

along a path parameter s (`Path`): s in [0, 1] ramps the loads (P, V) from zero at gamma = eta = 1,
then s > 1 is the growth, either linearly to a target (gamma, eta) (s = 2 reaches it) or along the
growth path eta = s, gamma = (eta - 1)/Gv + 1 (Section 5.1). At s = 0 the unloaded, ungrown shell
lambda_i = 1 solves F exactly.

`advance` takes one adaptive step of natural-parameter continuation:

- *predictor*: the tangent lambda' = -F_s / F_lambda (the implicit derivative, by forward-mode
  autodiff at the last accepted state, one-sided from above at the kinks of the path);
- *corrector*: Newton (`_correct`) from the predicted lambda_i, whose last iteration also gives
  the tangent of the next step;
- *acceptance*, scale free: the corrector converged, its correction is at most `accept` (0.3) times
  the predicted increment (plus round-off), and F_lambda kept its sign: a sign change of the
  stiffness means a fold was crossed, a large correction that the step landed on another branch
  (for example the stiffened Gent branch after a snap-through) - both are rejected;
- *step size*: halved on rejection, doubled after an easy step (correction below a tenth of the
  allowed one), capped at `ds_max`; when it falls below `ds_min` the branch has ended there.

The end of a branch is a *fold* (F_lambda -> 0: electric pull-in, a pressure maximum, a growth
limit) - `no_equilibrium` - or *Gent locking* - `gent_locking` - when the state it ended at is
within 1 % of the locking stretch at a face, or the kinematically admissible interval of lambda_i
(both faces below the locking stretch) has closed. A fold is located by Newton on the extended
system F = 0, F_lambda = 0 (`locate_fold`, for any control parameter; `_limits` uses it).
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from ._base_state import (
    BaseState,
    _finish,
    _residual_and_c,
    admissible_interval,
    bounded_guess,
    newton,
    newton_converged,
)
from ._kinematics import path_gamma
from ._results import RESULTS, as_outcome, status_code
from ._scene import Scene, as_scene

__all__ = ["Path", "Tracker", "advance", "base_state", "follow", "start", "residual", "fold_system", "locate_fold",
           "admissible_interval"]


class Path(eqx.Module):
    """s -> (load factor, gamma, eta): the load ramp on [0, 1], then the growth.

    `on_path=True`: eta = s, gamma = (eta - 1)/Gv + 1 for s >= 1 (the growth path of the scene);
    otherwise linear growth to (gamma_t, eta_t), reached at s = 2."""

    gamma_t: Float[Array, ""]
    eta_t: Float[Array, ""]
    on_path: bool = eqx.field(static=True, default=False)
    # the through-thickness quadrature of the pressure residual (`_quadrature`); None: tanh-sinh
    quadrature: Any = eqx.field(static=True, default=None)

    def at(self, scene: Scene, s):
        # Written with `where` so that forward-mode derivatives at the kinks (s = 1, and 2 off
        # the path) are those of the next piece (one-sided from above): a step that ends on a
        # kink continues with the next piece's tangent (`advance`). The values are those of
        # clip(s, 0, 1), max(s - 1, 0) and min(., 1).
        load = jnp.where(s >= 1.0, 1.0, jnp.where(s >= 0.0, s, 0.0))
        g = jnp.where(s >= 1.0, s - 1.0, 0.0)
        if self.on_path:
            eta = jnp.where(s >= 1.0, s, 1.0)
            gamma = path_gamma(scene, eta)
        else:
            f = jnp.where(g >= 1.0, 1.0, g)
            gamma = 1.0 + f * (self.gamma_t - 1.0)
            eta = 1.0 + f * (self.eta_t - 1.0)
        return load, gamma, eta


def _loaded(scene: Scene, load) -> Scene:
    """The loads at ramp fraction `load`: P load and V sqrt(load). The energy is quadratic in the
    field, so F depends on V^2 and both loads enter F linearly in `load`: the tangent predictor
    is not zero at the unloaded start (as it would be for a linear voltage ramp)."""
    safe = jnp.where(load > 0, load, 1.0)
    V = scene.V * jnp.where(load > 0, jnp.sqrt(safe), 0.0)
    return eqx.tree_at(lambda q: (q.P, q.V), scene, (scene.P * load, V))


def residual(scene: Scene, path: Path, lam, s):
    """F(lambda_i, s): the pressure residual of Eq. 27 at the path point s."""
    return residual_and_c(scene, path, lam, s)[0]


def residual_and_c(scene: Scene, path: Path, lam, s):
    """(F, c) at the path point s: the residual and the field constant of the state."""
    load, gamma, eta = path.at(scene, s)
    return _residual_and_c(lam, (_loaded(scene, load), gamma, eta), path.quadrature)


# Newton iterations of one corrector: from the tangent predictor Newton reaches round-off in 3-6
# iterations; one that has not converged in this many is a step too long (or past a fold), which
# `advance` halves anyway (a one-off `base_state_at` allows 64).
MAX_CORRECTOR_STEPS = 24


def _correct(scene: Scene, path: Path, s, guess, gamma, eta, active=True, interval=None):
    """The corrector of `advance`: Newton (`_base_state.newton`) for lambda_i at the path point s,
    each iteration taking (F, F_lambda, F_s) in one forward-mode pass, so that the last iteration
    also gives the convergence check and the tangent -F_s / F_lambda of the next predictor.
    The field constant c of the state comes from the same pass (the pressure residual needs it),
    carried to the final lambda_i by its derivative: c + c_lambda (lambda_i - lambda_eval), equal
    to c(lambda_i) up to the square of the final Newton step (below 1e-13 of lambda_i).
    Returns (lambda_i, converged, F_lambda, F_s, c)."""
    lo, hi, x0 = bounded_guess(scene, gamma, eta, guess, interval)

    def fn(lam):
        ((f_l, f_s), (c_l, _)), (f, c) = jax.jacfwd(lambda l, q: (residual_and_c(scene, path, l, q),) * 2,
                                                    argnums=(0, 1), has_aux=True)(lam, s)
        return f, f_l, (f_s, c, c_l)

    zero = jnp.zeros(())
    lam, f, f_l, (f_s, c, c_l), lam_eval = newton(fn, x0, lo, hi, (zero, zero, zero),
                                                  max_steps=MAX_CORRECTOR_STEPS, active=active)
    return lam, newton_converged(scene, lam, f, f_l), f_l, f_s, c + c_l * (lam - lam_eval)


class Tracker(eqx.Module):
    """State of the continuation: the last accepted point and the step to try next."""

    s: Float[Array, ""]
    lam: Float[Array, ""]
    dlam: Float[Array, ""]  # d lambda_i / d s at the accepted point
    sign: Float[Array, ""]  # sign of F_lambda on this branch (0 before the first step, `start`)
    ds: Float[Array, ""]
    locking: Float[Array, ""]
    result: Int[Array, ""]  # ok while the branch goes on; no_equilibrium / gent_locking where it ended
    steps: Int[Array, ""]


def start(scene: Scene, path: Path, ds0=0.125) -> Tracker:
    """The unloaded, ungrown shell (lambda_i = 1, s = 0), its tangent not yet known (`sign` 0).

    The first `advance` from here is a step of 1e-12 whose corrector gives F_lambda and F_s
    just above s = 0 (where the voltage sqrt(load) has an infinite slope, while F, quadratic in
    V, is linear in load): the tangent and the branch's sign of F_lambda come from the same
    compiled corrector as every other step, not from a second copy of the residual."""
    return Tracker(s=jnp.zeros(()), lam=jnp.ones(()), dlam=jnp.zeros(()), sign=jnp.zeros(()),
                   ds=jnp.asarray(ds0, float), locking=jnp.zeros(()), result=jnp.zeros((), jnp.int32),
                   steps=jnp.zeros((), jnp.int32))


def advance(scene: Scene, path: Path, tr: Tracker, s_goal, *, ds_max=0.25, ds_min=1e-9, accept=0.3, active=True):
    # The acceptance test compares the corrector's change with the step in relative terms:
    # |correction| <= accept (|predicted increment| + |lambda| h / max(s, 1)), so that a step
    # along a branch that is flat in lambda is not rejected, while a jump to another branch (tens
    # of per cent of lambda within one step) is.
    """One attempted step from `tr` towards `s_goal` (>= tr.s).

    Returns (tracker, state, reached): `state` is the corrected base state at the trial point
    (meaningful when the step was accepted), `reached` whether the tracker now stands at `s_goal`.
    A tracker whose `result` is not ok does not move; `active=False` does not even try (a lane of a
    vmapped batch with nothing to do: its corrector does not iterate)."""
    running = (tr.result == 0) & active
    first = tr.sign == 0  # the step off the unloaded state (`start`): it only measures the tangent
    # a step never crosses s = 1, the end of the load ramp: a step from before a fold of the ramp
    # (pull-in) to a grown state where an equilibrium exists again would otherwise step over the
    # gap where there is none
    h = jnp.minimum(jnp.minimum(jnp.where(first, 1e-12, tr.ds), s_goal - tr.s),
                    jnp.where(tr.s < 1.0, 1.0 - tr.s, jnp.inf))
    s_try = tr.s + h
    load, gamma, eta = path.at(scene, s_try)
    lo, hi = admissible_interval(scene, gamma, eta)
    pred = tr.lam + tr.dlam * h
    width = jnp.where(jnp.isfinite(hi), hi - lo, 1.0)
    pred = jnp.clip(pred, lo + 1e-6 * width, jnp.where(jnp.isfinite(hi), hi - 1e-6 * width, jnp.inf))
    lam, converged, F_l, F_s, c = _correct(scene, path, s_try, pred, gamma, eta, running, (lo, hi))
    st = _finish(_loaded(scene, load), lam, gamma, eta, converged, c=c)
    increment = jnp.abs(pred - tr.lam)
    correction = jnp.abs(st.lam_i - pred)
    ok = (st.result == 0) & jnp.isfinite(F_l) & (jnp.sign(F_l) == jnp.where(first, jnp.sign(F_l), tr.sign))
    scale = increment + jnp.abs(tr.lam) * h / jnp.maximum(jnp.abs(s_try), 1.0)
    ok = ok & (first | (correction <= accept * scale + 1e-10 * jnp.abs(tr.lam))) & (hi > lo) & (F_l != 0)
    ok = ok & running & (h > 0)
    easy = correction <= 0.1 * accept * scale + 1e-10 * jnp.abs(tr.lam)
    ds_new = jnp.where(ok, jnp.where(easy & ~first, 2.0 * tr.ds, tr.ds), 0.5 * h)
    ds_new = jnp.minimum(ds_new, ds_max)
    ended = running & ~ok & (ds_new < ds_min)
    near_lock = (tr.locking > 0.99) | (hi <= lo)
    end = RESULTS.where(near_lock, RESULTS.gent_locking, RESULTS.no_equilibrium)
    result = status_code(RESULTS.where(ended, end, as_outcome(tr.result)))
    new = Tracker(
        s=jnp.where(ok, s_try, tr.s), lam=jnp.where(ok, st.lam_i, tr.lam), dlam=jnp.where(ok, -F_s / F_l, tr.dlam),
        sign=jnp.where(first & ok, jnp.sign(F_l), tr.sign), ds=jnp.where(running, ds_new, tr.ds),
        locking=jnp.where(ok, st.locking, tr.locking), result=result, steps=tr.steps + running,
    )
    reached = ok & (s_try >= s_goal)
    return new, st, reached


def state_at(scene: Scene, path: Path, tr: Tracker) -> BaseState:
    """The base state of the tracker's accepted point (NaN numbers if its branch ended)."""
    load, gamma, eta = path.at(scene, tr.s)
    st = _finish(_loaded(scene, load), tr.lam, gamma, eta, tr.result == 0, rule=path.quadrature)
    return eqx.tree_at(lambda q: q.result, st, jnp.where(tr.result != 0, tr.result, st.result))


def fold_system(F):
    """G(x) = (F, dF/dlambda_i) at x = (lambda_i, mu) for a residual F(lambda_i, mu): zero at a
    fold (a limit point) of the branch F = 0."""

    def G(x):
        F_l = jax.grad(lambda l: F(l, x[1]))(x[0])
        return jnp.stack([F(x[0], x[1]), F_l])

    return G


def locate_fold(F, x0, *, steps: int = 30):
    """Newton on the extended system F = 0, F_lambda = 0 (`fold_system`) in x = (lambda_i, mu)
    from x0 near a fold of F(lambda_i, mu) = 0; mu is any control parameter (a load, the growth,
    the path parameter s of a `Path`: `lambda l, s: residual(scene, path, l, s)`).

    Returns (x, converged): converged when the last Newton step moved x by less than 1e-13 of
    itself and |F| < 1e-9 there (F_lambda has no natural scale; its zero is the Newton limit)."""
    G = fold_system(F)

    def body(c):
        x, k, _ = c
        dx = jnp.linalg.solve(jax.jacfwd(G)(x), -G(x))
        dx = jnp.where(jnp.all(jnp.isfinite(dx)), dx, 0.0)
        return x + dx, k + 1, jnp.all(jnp.abs(dx) <= 1e-13 * (1.0 + jnp.abs(x)))

    x, _, done = jax.lax.while_loop(lambda c: (c[1] < steps) & ~c[2], body,
                                    (x0, jnp.zeros((), jnp.int32), jnp.asarray(False)))
    g = G(x)
    return x, done & jnp.all(jnp.isfinite(g)) & (jnp.abs(g[0]) < 1e-9)


def follow(scene: Scene, path: Path, s_goal, *, max_steps: int = 2000, **kw) -> tuple[Tracker, BaseState]:
    """Continue from the unloaded shell to `s_goal`; the tracker says where the branch ended."""
    tr0 = start(scene, path)

    def cond(c):
        tr, done = c
        return ~done & (tr.result == 0) & (tr.steps < max_steps)

    def body(c):
        tr, _ = c
        tr, _, reached = advance(scene, path, tr, s_goal, **kw)
        return tr, reached | (tr.s >= s_goal)

    tr, _ = jax.lax.while_loop(cond, body, (tr0, jnp.asarray(False)))
    short = (tr.result == status_code(RESULTS.ok)) & (tr.s < s_goal)  # the step budget ran out first
    tr = eqx.tree_at(lambda t: t.result, tr, status_code(RESULTS.where(short, RESULTS.no_equilibrium,
                                                                       as_outcome(tr.result))))
    return tr, state_at(scene, path, tr)


def base_state(scene: Scene, gamma=1.0, eta=1.0, *, max_steps: int = 2000) -> BaseState:
    """Solve lambda_i for (gamma, eta, P, V) on the branch connected to the unloaded state.

    Adaptive continuation (`follow`): the loads are ramped from zero at
    gamma = eta = 1, then the growth from (1, 1) to (gamma, eta), with a tangent predictor, Newton
    corrector, step control and a scale-free test against jumps to other branches. Where the branch
    ends first (a fold: electric pull-in, a pressure maximum; or Gent locking) the state is
    `no_equilibrium` or `gent_locking`, and its numbers NaN.
    """
    from ._programs import _configure

    _configure()  # the compiled solver goes to the persistent cache (`_programs.py`)
    scene = as_scene(scene)
    return _base_state(scene, jnp.asarray(gamma, jnp.float64), jnp.asarray(eta, jnp.float64), max_steps)


@eqx.filter_jit
def _base_state(scene: Scene, gamma, eta, max_steps: int) -> BaseState:
    """`base_state` compiled once per scene structure (every number is an array argument)."""
    tr, st = follow(scene, Path(gamma_t=gamma, eta_t=eta), 2.0, max_steps=max_steps)
    ok = st.result == status_code(RESULTS.ok)
    nan = lambda v: jnp.where(ok, v, jnp.nan)  # a failed state is not a number
    return BaseState(lam_i=nan(st.lam_i), lam_o=nan(st.lam_o), gamma=gamma, eta=eta, c=nan(st.c),
                     locking=st.locking, result=st.result)
