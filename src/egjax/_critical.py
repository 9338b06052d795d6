"""Critical growth per mode along the growth path, and the extreme CGR (Section 5.1, Eq. 63).

`critical_modes` runs the growth-path search of `_search.py` (scan of the path, bracketing,
Chandrupatla refinement with a pole test) for all modes of one scene; `extreme` takes the max
(Gv < 1) or min (Gv > 1) over the modes (Eq. 63). Derivatives of the critical eta with respect
to the scene parameters follow from the implicit function theorem at the root
(`_sensitivity.py`), never from the solver iterations.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from ._kinematics import path_eta, path_gamma
from ._methods import AbstractImpedanceMethod, OuterRiccati
from ._results import METHOD_FAILURE_CODES, RESULTS, status_code
from ._scene import Scene
from ._search import GrowthSearch, search_modes
from ._settings import replace

__all__ = ["Critical", "Extreme", "GrowthSearch", "critical_modes", "extreme", "path_gamma", "path_eta"]


class Critical(eqx.Module):
    """Critical state of one mode. Fields are NaN where `result` is not ok."""

    eta: Float[Array, "..."]
    gamma: Float[Array, "..."]
    ratio: Float[Array, "..."]
    lam_i: Float[Array, "..."]
    lam_o: Float[Array, "..."]
    result: Int[Array, "..."]
    eta_end: Float[Array, "..."]  # where the search of a non-ok mode stopped (path end, fold, failure)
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


# compiled once per (scene structure, method, search, shape): a second call with new numbers is fast;
# inside a traced program (the registry's, a user's jit or vmap) it is inlined as usual
_search_jit = eqx.filter_jit(search_modes)


def critical_modes(
    scene: Scene,
    modes,
    *,
    method: AbstractImpedanceMethod = OuterRiccati(),
    search: GrowthSearch | None = None,
    active=None,
    **settings,
) -> Critical:
    """Critical growth of each mode in `modes` (1-D, integers >= 2) for one scene.

    **Arguments:**

    - `method`: how the bifurcation residual is evaluated (`OuterRiccati()` by default).
    - `search`: a `GrowthSearch` (grid, path end, root tolerance, pole test); keyword settings
      such as `eta_max=` or `n_scan=` override fields of the default one.
    - `active`: optional bool mask over `modes`; inactive modes are not searched (padding).

    **Returns:** a `Critical` with fields shaped like `modes`; `stats` holds the number of
    Riccati solves, mode-evaluations and Diffrax steps.
    """
    search = replace(GrowthSearch() if search is None else search, **settings)  # e.g. eta_max=20.0
    modes = jnp.asarray(modes)
    m = modes.reshape(-1).astype(jnp.float64)
    act = jnp.ones(m.shape, bool) if active is None else jnp.asarray(active).reshape(-1)
    from ._programs import _configure

    _configure()
    out = _search_jit(scene, m, act, method, search)
    gamma = path_gamma(scene, out["eta"])
    fields = dict(eta=out["eta"], gamma=gamma, ratio=out["eta"] / gamma, lam_i=out["lam_i"], lam_o=out["lam_o"],
                  result=out["result"], eta_end=out["eta_end"])
    fields = {k: v.reshape(modes.shape) for k, v in fields.items()}
    return Critical(**fields, stats=out["stats"])


def extreme(scene: Scene, crit: Critical, modes, axis: int = -1, active=None) -> Extreme:
    """Extreme CGR over the mode axis (Eq. 63): max for Gv < 1, min for Gv > 1.

    `active` (bool, broadcastable to the ratios) excludes padding modes."""
    modes = jnp.broadcast_to(jnp.asarray(modes), crit.ratio.shape)
    act = jnp.ones(crit.ratio.shape, bool) if active is None else jnp.broadcast_to(active, crit.ratio.shape)
    ok = (crit.result == status_code(RESULTS.ok)) & act
    sign = jnp.where(scene.Gv < 1.0, 1.0, -1.0)
    key = jnp.where(ok, sign * crit.ratio, -jnp.inf)
    i = jnp.argmax(key, axis=axis)
    best = jnp.take_along_axis(key, jnp.expand_dims(i, axis), axis).squeeze(axis)
    second = jnp.sort(key, axis=axis)
    second = jnp.take(second, -2, axis=axis) if key.shape[axis] > 1 else jnp.full_like(best, -jnp.inf)
    any_ok = jnp.any(ok, axis=axis)
    first = jnp.expand_dims(jnp.argmax(act, axis=axis), axis)
    first_code = jnp.take_along_axis(crit.result, first, axis).squeeze(axis)
    # A mode that failed (blow-up, refinement failure) might hold the extreme: then there is none.
    failed = jnp.isin(crit.result, jnp.asarray(METHOD_FAILURE_CODES)) & act
    # the highest code among the modes that failed (a deterministic pick of one of them; codes >= 0)
    fail_code = jnp.max(jnp.where(failed, crit.result, 0), axis=axis)
    # elementwise over the other axes (codes chosen by jnp.where, named from the enumeration)
    ok_code = status_code(RESULTS.ok)
    code = jnp.where(any_ok, ok_code, first_code)
    code = jnp.where(jnp.any(failed, axis=axis), fail_code, code)
    code = jnp.where(scene.Gv == 1.0, status_code(RESULTS.no_differential_growth), code)
    good = code == ok_code
    m = jnp.take_along_axis(modes, jnp.expand_dims(i, axis), axis).squeeze(axis)
    return Extreme(
        ratio=jnp.where(good, sign * best, jnp.nan),
        m=jnp.where(good, m, -1),
        result=code,
        gap=jnp.where(good, best - second, jnp.nan),
    )
