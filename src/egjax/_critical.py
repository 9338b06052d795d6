"""Critical growth per mode along the growth path, and the extreme CGR (Section 5.1, Eq. 63).

The records of a search's results (`Critical` per mode, `Extreme` over the modes) and `extreme`,
the max (Gv < 1) or min (Gv > 1) over the modes (Eq. 63); the search itself is `_search.py`, its
entry points `_api.py` (`critical_modes`, `critical_ratios`). Derivatives of the critical eta with respect
to the scene parameters follow from the implicit function theorem at the root
(`_sensitivity.py`), never from the solver iterations.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from ._kinematics import path_eta, path_gamma
from ._results import CODES, METHOD_FAILURE_CODES
from ._search import GrowthSearch

__all__ = ["Critical", "Extreme", "GrowthSearch", "extreme", "path_gamma", "path_eta"]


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


def extreme(scene_or_Gv, crit: Critical, modes, axis: int = -1, active=None) -> Extreme:
    """Extreme CGR over the mode axis (Eq. 63): max for Gv < 1, min for Gv > 1.

    `scene_or_Gv`: the scene (or its Gv, an array broadcasting with the other axes); `active`
    (bool, broadcastable to the ratios) excludes padding modes. NumPy arrays in, NumPy out (the
    host's search); JAX arrays in, JAX out (inside a program)."""
    xp = np if isinstance(crit.ratio, np.ndarray) else jnp
    Gv = getattr(scene_or_Gv, "Gv", scene_or_Gv)
    modes = xp.broadcast_to(xp.asarray(modes), crit.ratio.shape)
    act = xp.ones(crit.ratio.shape, bool) if active is None else xp.broadcast_to(xp.asarray(active), crit.ratio.shape)
    ok = (crit.result == CODES.ok) & act
    sign = xp.where(xp.asarray(Gv) < 1.0, 1.0, -1.0)  # shaped like the other axes (or a scalar)
    key = xp.where(ok, (xp.expand_dims(sign, axis) if xp.ndim(sign) else sign) * crit.ratio, -xp.inf)
    i = xp.argmax(key, axis=axis)
    best = xp.take_along_axis(key, xp.expand_dims(i, axis), axis).squeeze(axis)
    second = xp.sort(key, axis=axis)
    second = xp.take(second, -2, axis=axis) if key.shape[axis] > 1 else xp.full_like(best, -xp.inf)
    any_ok = xp.any(ok, axis=axis)
    first = xp.expand_dims(xp.argmax(act, axis=axis), axis)
    first_code = xp.take_along_axis(crit.result, first, axis).squeeze(axis)
    # A mode that failed (blow-up, refinement failure) might hold the extreme: then there is none.
    failed = xp.isin(crit.result, xp.asarray(METHOD_FAILURE_CODES)) & act
    # the highest code among the modes that failed (a deterministic pick of one of them; codes >= 0)
    fail_code = xp.max(xp.where(failed, crit.result, 0), axis=axis)
    code = xp.where(any_ok, CODES.ok, first_code)
    code = xp.where(xp.any(failed, axis=axis), fail_code, code)
    code = xp.where(xp.asarray(Gv) == 1.0, CODES.no_differential_growth, code)
    good = code == CODES.ok
    m = xp.take_along_axis(modes, xp.expand_dims(i, axis), axis).squeeze(axis)
    with np.errstate(invalid="ignore"):  # -inf - (-inf) where no mode is ok: masked below
        gap = xp.where(good, best - second, xp.nan)
    return Extreme(ratio=xp.where(good, sign * best, xp.nan), m=xp.where(good, m, -1), result=code.astype(xp.int32),
                   gap=gap)
