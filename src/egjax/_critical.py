"""Critical growth per mode along the growth path, and the extreme CGR (Section 5.1, Eq. 63).

Path: eta > 1, gamma = (eta - 1)/Gv + 1. The ratio rho = eta/gamma runs monotonically from 1
(eta = 1) towards Gv (eta -> infinity), and inverts as eta = rho (1 - Gv)/(rho - Gv). The search

1. follows the base state by continuation over a grid uniform in rho, from eta = 1 to `eta_max`
   (Newton from the previous state, scaled by eta: at zero voltage the state depends on
   gamma/eta only), shared by all modes;
2. evaluates the bifurcation residual of the chosen impedance method on that grid, for each mode;
3. takes the first sign change between two valid points that comes before any invalid point
   (a Riccati blow-up or a failed base state), so a root is never reported past a point where
   the method could not look; the grid is evaluated in chunks at the looser `scan_rtol` (only
   signs matter there) and stops once every mode is resolved;
4. refines it with Optimistix' Newton, clipped to the bracket and started from the secant
   estimate, and rejects the result unless |residual| has dropped by `pole_factor` against the
   bracket ends (a pole of the residual keeps |residual| large).

Derivatives of the critical eta with respect to the scene parameters follow from the implicit
function theorem at the root (`_sensitivity.py`), never from the solver iterations.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, Float, Int

from ._base_state import BaseState, base_state, base_state_at, continuation_code
from ._impedance import AbstractImpedanceMethod, OuterRiccati
from ._results import METHOD_FAILURE_CODES, RESULTS
from ._scene import Scene

__all__ = ["Critical", "Extreme", "critical_modes", "extreme", "path_gamma", "path_eta"]


def path_gamma(scene: Scene, eta):
    """gamma on the growth path (Section 5.1)."""
    return (eta - 1.0) / scene.Gv + 1.0


def path_eta(scene: Scene, rho):
    """eta at which eta/gamma = rho on the path."""
    return rho * (1.0 - scene.Gv) / (rho - scene.Gv)


class Critical(eqx.Module):
    """Critical state of one mode. Fields are NaN where `result` is not ok."""

    eta: Float[Array, "..."]
    gamma: Float[Array, "..."]
    ratio: Float[Array, "..."]
    lam_i: Float[Array, "..."]
    lam_o: Float[Array, "..."]
    tau_ratio: Float[Array, "..."]  # tau_rr(lambda_o)/tau_rr(lambda_i)
    result: Int[Array, "..."]
    stats: dict


class Extreme(eqx.Module):
    """Extreme CGR over the modes (Eq. 63): max for Gv < 1, min for Gv > 1.

    Not ok (NaN ratio) when any mode failed with `riccati_blowup`, `root_failed`,
    `singular_coordinate`, `precision_loss` or `ode_failed` (a method failure, not physics), since that
    mode might have held the extreme. `gap` is the distance to the runner-up mode: the extreme is
    a max/min over m, so its derivative jumps where m_cr changes (small `gap`)."""

    ratio: Float[Array, "..."]
    m: Int[Array, "..."]
    result: Int[Array, "..."]
    gap: Float[Array, "..."]  # distance to the runner-up mode's ratio (gradient jumps where small)


def _scan_states(scene: Scene, etas) -> BaseState:
    """Base states along the path by continuation, starting from the loaded ungrown shell."""
    start = base_state(scene)

    def step(carry, eta):
        lam, eta_prev, code, lock = carry
        pred = lam * eta / eta_prev
        st = base_state_at(scene, path_gamma(scene, eta), eta, pred)
        code = jnp.where(code != 0, code, continuation_code(st, pred, lock))
        good = code == 0
        st = eqx.tree_at(lambda s: s.result, st, code)
        carry = (jnp.where(good, st.lam_i, lam), jnp.where(good, eta, eta_prev), code, jnp.where(good, st.locking, lock))
        return carry, st

    lam0 = jnp.where(jnp.isfinite(start.lam_i), start.lam_i, 1.0)  # a failed start keeps its status
    _, states = jax.lax.scan(step, (lam0, jnp.ones(()), start.result, start.locking), etas)
    return states


def _grid(scene: Scene, n_scan: int, eta_max):
    rho_end = eta_max / path_gamma(scene, eta_max)
    rho = 1.0 + (rho_end - 1.0) * jnp.linspace(0.0, 1.0, n_scan)
    eta = path_eta(scene, rho)
    return eta.at[0].set(1.0)


def _first_bracket(values, valid):
    """Index k of the first sign change values[k] -> values[k+1] among valid points before the
    first invalid one; returns (k, found, first_invalid)."""
    n = values.shape[0]
    idx = jnp.arange(n)
    first_bad = jnp.min(jnp.where(valid, n, idx))
    sc = (values[:-1] * values[1:] <= 0.0) & valid[:-1] & valid[1:] & (idx[1:] < first_bad)
    k = jnp.argmax(sc)
    return k, jnp.any(sc), first_bad


def _refine(scene, method, m, eta_lo, eta_hi, g_lo, g_hi, lam_lo, lam_hi, rtol, found=True):
    """Newton (Optimistix) on the residual normalised by its size at the bracket ends.

    The normalisation makes the f-space test of Optimistix' Cauchy termination (|f| < atol)
    meaningful: atol is tied to the Riccati tolerance, below which the residual is noise.
    Where no bracket was `found` the residual is replaced by a linear function and the Riccati
    solve is switched off, so that under vmap such lanes cost (almost) nothing.
    """
    found = jnp.asarray(found)
    lam_lo = jnp.where(jnp.isfinite(lam_lo), lam_lo, eta_lo)
    lam_hi = jnp.where(jnp.isfinite(lam_hi), lam_hi, lam_lo * eta_hi / eta_lo)
    lam_of = lambda eta: lam_lo + (lam_hi - lam_lo) * (eta - eta_lo) / (eta_hi - eta_lo)  # noqa: E731
    scale = jnp.maximum(jnp.abs(g_lo), jnp.abs(g_hi))

    eta0 = eta_lo - g_lo * (eta_hi - eta_lo) / (g_hi - g_lo)
    eta0 = jnp.clip(jnp.where(jnp.isfinite(eta0), eta0, 0.5 * (eta_lo + eta_hi)), eta_lo, eta_hi)

    def g(eta, _):
        st = base_state_at(scene, path_gamma(scene, eta), eta, lam_of(eta))
        r = method.residual(scene, st, m[None], active=found[None])
        value = r.value[0] / scale
        # Where the base state or the Riccati solve fails inside the bracket, a zero residual with
        # unit slope stops Newton at once; the final check then reports `root_failed`.
        usable = found & (st.result == 0) & r.ok[0] & jnp.isfinite(value)
        here = eta - jax.lax.stop_gradient(eta)
        return jnp.where(usable, value, jnp.where(found, here, eta - eta0))

    sol = optx.root_find(
        g,
        optx.Newton(rtol=rtol, atol=10.0 * method.rtol),
        eta0,
        options=dict(lower=eta_lo, upper=eta_hi),
        max_steps=32,
        throw=False,
    )
    eta = sol.value
    st = base_state_at(scene, path_gamma(scene, eta), eta, lam_of(eta))
    res = method.residual(scene, st, m[None], active=found[None])
    return eta, st, res, sol


def _safe(scene: Scene) -> Scene:
    """The scene with Gv = 1 replaced by a harmless value (its status is set separately)."""
    return eqx.tree_at(lambda s: s.Gv, scene, jnp.where(scene.Gv == 1.0, 0.5, scene.Gv))


def _scan_residuals(scene, method, states, m, chunk):
    """Residuals on the grid, chunk by chunk, stopping once every mode is resolved."""
    n = states.lam_i.shape[0]
    M = m.shape[0]
    nchunks = -(-n // chunk)
    pad = nchunks * chunk - n
    padded = jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], pad, 0)]), states)

    def resolved(values, valid, filled):
        k, found, first_bad = jax.vmap(lambda v, ok: _first_bracket(v, ok), in_axes=1)(values, valid)
        return found | (first_bad < filled)

    def cond(carry):
        c, values, valid, _, _ = carry
        return (c < nchunks) & ~jnp.all(resolved(values, valid, c * chunk))

    def body(carry):
        c, values, valid, codes, steps = carry
        sl = jax.tree.map(lambda x: jax.lax.dynamic_slice_in_dim(x, c * chunk, chunk), padded)
        todo = ~resolved(values, valid, c * chunk)
        res = jax.vmap(lambda st: method.residual(scene, st, m, scan=True, active=todo & (st.result == 0)))(sl)
        ok = res.ok & (sl.result[:, None] == 0) & jnp.isfinite(res.value)
        values = jax.lax.dynamic_update_slice_in_dim(values, res.value, c * chunk, 0)
        valid = jax.lax.dynamic_update_slice_in_dim(valid, ok, c * chunk, 0)
        code = jnp.where(res.code != 0, res.code, RESULTS.riccati_blowup._value).astype(jnp.int32)
        codes = jax.lax.dynamic_update_slice_in_dim(codes, code, c * chunk, 0)
        return c + 1, values, valid, codes, steps + jnp.sum(res.num_steps)

    init = (
        jnp.zeros((), jnp.int32),
        jnp.full((nchunks * chunk, M), jnp.nan),
        jnp.zeros((nchunks * chunk, M), bool),
        jnp.zeros((nchunks * chunk, M), jnp.int32),
        jnp.zeros((), jnp.int64),
    )
    c, values, valid, codes, steps = jax.lax.while_loop(cond, body, init)
    return values[:n], valid[:n], codes[:n], c * chunk, steps


def critical_modes(
    scene: Scene,
    modes,
    *,
    method: AbstractImpedanceMethod = OuterRiccati(),
    n_scan: int = 48,
    eta_max: float = 100.0,
    chunk: int = 4,
    rtol: float = 1e-11,
    pole_factor: float = 1e-5,
) -> Critical:
    """Critical growth of each mode in `modes` (1-D, integers >= 2) for one scene.

    **Arguments:**

    - `method`: how the bifurcation residual is evaluated (`OuterRiccati()` by default).
    - `n_scan`: grid points, uniform in eta/gamma from 1 to the value at `eta_max`.
    - `eta_max`: end of the growth path; no root before it gives `no_bifurcation`.
    - `chunk`: grid points evaluated per batch; the scan stops once every mode is resolved.
    - `rtol`: relative tolerance of the Newton refinement in eta.

    **Returns:** a `Critical` with fields shaped like `modes`; `stats` holds the number of
    Riccati solves (mode-evaluations) and Diffrax steps.
    """
    modes = jnp.asarray(modes)
    m = modes.reshape(-1).astype(jnp.float64)
    sc = _safe(scene)
    eta_max = jnp.asarray(eta_max, jnp.float64)
    etas = _grid(sc, n_scan, eta_max)
    states = _scan_states(sc, etas)
    values, valid, codes, filled, scan_steps = _scan_residuals(sc, method, states, m, chunk)

    def per_mode(mk, v, ok, cd):
        k, found, first_bad = _first_bracket(v, ok)
        eta, st, r, sol = _refine(
            sc, method, mk, etas[k], etas[k + 1], v[k], v[k + 1], states.lam_i[k], states.lam_i[k + 1], rtol, found
        )
        scale = jnp.maximum(jnp.abs(v[k]), jnp.abs(v[k + 1]))
        converged = (sol.result == optx.RESULTS.successful) & r.ok[0] & (st.result == 0)
        converged = converged & (jnp.abs(r.value[0]) <= pole_factor * scale)
        kb = jnp.minimum(first_bad, n_scan - 1)
        bad_code = jnp.where(
            first_bad < n_scan,
            jnp.where(states.result[kb] != 0, states.result[kb], cd[kb]),
            RESULTS.no_bifurcation._value,
        )
        failed_code = jnp.where(r.code[0] != 0, r.code[0], RESULTS.root_failed._value)
        code = jnp.where(found, jnp.where(converged, RESULTS.ok._value, failed_code), bad_code)
        code = jnp.where(scene.Gv == 1.0, RESULTS.no_differential_growth._value, code)
        good = code == RESULTS.ok._value
        gamma = path_gamma(sc, eta)
        out = dict(
            eta=jnp.where(good, eta, jnp.nan),
            gamma=jnp.where(good, gamma, jnp.nan),
            ratio=jnp.where(good, eta / gamma, jnp.nan),
            lam_i=jnp.where(good, st.lam_i, jnp.nan),
            lam_o=jnp.where(good, st.lam_o, jnp.nan),
            # tau_rr(lambda_o) = 0 by the traction-free outer face (Eq. 27); reported as such.
            tau_ratio=jnp.where(good & (scene.P != 0), 0.0 / jnp.where(scene.P == 0, 1.0, -scene.P), jnp.nan),
            result=code,
        )
        return out, (sol.stats["num_steps"] + 1, r.num_steps)

    out, (solves, steps) = jax.vmap(per_mode, in_axes=(0, 1, 1, 1))(m, values, valid, codes)
    out = {k: v.reshape(modes.shape) for k, v in out.items()}
    stats = dict(
        riccati_solves=filled * m.shape[0] + jnp.sum(solves),
        diffrax_steps=scan_steps + jnp.sum(steps),
        scan_points=filled,
    )
    return Critical(**out, stats=stats)


def extreme(scene: Scene, crit: Critical, modes, axis: int = -1) -> Extreme:
    """Extreme CGR over the mode axis (Eq. 63): max for Gv < 1, min for Gv > 1."""
    modes = jnp.broadcast_to(jnp.asarray(modes), crit.ratio.shape)
    ok = crit.result == RESULTS.ok._value
    sign = jnp.where(scene.Gv < 1.0, 1.0, -1.0)
    key = jnp.where(ok, sign * crit.ratio, -jnp.inf)
    i = jnp.argmax(key, axis=axis)
    best = jnp.take_along_axis(key, jnp.expand_dims(i, axis), axis).squeeze(axis)
    second = jnp.sort(key, axis=axis)
    second = jnp.take(second, -2, axis=axis) if key.shape[axis] > 1 else jnp.full_like(best, -jnp.inf)
    any_ok = jnp.any(ok, axis=axis)
    first_code = jnp.take(crit.result, 0, axis=axis)
    # A mode that failed (blow-up, refinement failure) might hold the extreme: then there is none.
    failed = jnp.isin(crit.result, jnp.asarray(METHOD_FAILURE_CODES))
    fail_code = jnp.max(jnp.where(failed, crit.result, 0), axis=axis)
    code = jnp.where(any_ok, RESULTS.ok._value, first_code)
    code = jnp.where(jnp.any(failed, axis=axis), fail_code, code)
    code = jnp.where(scene.Gv == 1.0, RESULTS.no_differential_growth._value, code)
    good = code == RESULTS.ok._value
    m = jnp.take_along_axis(modes, jnp.expand_dims(i, axis), axis).squeeze(axis)
    return Extreme(
        ratio=jnp.where(good, sign * best, jnp.nan),
        m=jnp.where(good, m, -1),
        result=code,
        gap=jnp.where(good, best - second, jnp.nan),
    )
