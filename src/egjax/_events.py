"""Which comes first along the growth path: wrinkling, a fold (e.g. electric pull-in), Gent locking,
or nothing up to the end of the path.

Along the growth path (Section 5.1) the shell either bifurcates (the first critical state over the
modes: the extreme CGR of Eq. 63, at m_cr), or its spherically symmetric branch ends first - at a
fold (`no_equilibrium`: pull-in under voltage, a pressure maximum, or a growth limit; at eta = 1
when it happens during the load ramp, before any growth) or at Gent locking - or neither happens up
to the end of the searched path. `first_events` maps that over a grid of Vbar and Ro or Gv.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._api import solve_points
from ._methods import AbstractImpedanceMethod
from ._results import METHOD_FAILURES, STATUS_NAMES
from ._scene import Scene
from ._search import GrowthSearch

__all__ = ["EVENTS", "first_events"]

EVENTS = ("wrinkling", "fold", "gent_locking", "nothing", "method_failure")


def _event(result, eta, eta_end, modes, ratio):
    """(event index, eta of the event, m_cr, ratio) for one point's per-mode results."""
    status = np.asarray(STATUS_NAMES)[np.asarray(result)]  # names from the enumeration
    ok = status == "ok"
    if np.any(np.isin(status, METHOD_FAILURES)):
        return EVENTS.index("method_failure"), np.nan, -1, np.nan
    if np.any(ok):
        j = int(np.nanargmin(np.where(ok, eta, np.nan)))  # the first along the path
        return EVENTS.index("wrinkling"), float(eta[j]), int(modes[j]), float(ratio[j])
    if np.any(status == "no_equilibrium"):
        return EVENTS.index("fold"), float(np.nanmin(eta_end)), -1, np.nan
    if np.any(status == "gent_locking"):
        return EVENTS.index("gent_locking"), float(np.nanmin(eta_end)), -1, np.nan
    return EVENTS.index("nothing"), float(np.nanmax(eta_end)), -1, np.nan


def first_events(scene: Scene, modes, *, V, Ro=None, Gv=None, method: AbstractImpedanceMethod | None = None,
                 search: GrowthSearch | None = None, progress=None) -> dict:
    """The first event along the growth path over the grid V x Ro (or V x Gv).

    **Returns:** a dict with `event` (index into `EVENTS`, shape (nV, nX)), `eta` (where it
    happens; for `nothing` the end of the searched path), `m_cr` and `ratio` (wrinkling only),
    the grid `V` and `x` (Ro or Gv) and its name `x_name`."""
    if (Ro is None) == (Gv is None):
        raise ValueError("first_events needs exactly one of Ro= and Gv= (the second grid axis)")
    if scene.electric is None:
        raise ValueError("first_events varies the voltage: give an electric scene (V > 0 or electric=True)")
    search = GrowthSearch() if search is None else search
    Vs = np.atleast_1d(np.asarray(V, float))
    xs = np.atleast_1d(np.asarray(Ro if Ro is not None else Gv, float))
    name = "Ro" if Ro is not None else "Gv"
    scenes = [eqx.tree_at(lambda s: (s.V, getattr(s, name)), scene, (jnp.asarray(v), jnp.asarray(x)))
              for v in Vs for x in xs]
    m = np.asarray(modes)
    out = solve_points(scenes, m, method=method, search=search, progress=progress)
    ev = [_event(out["result"][i], out["eta"][i], out["eta_end"][i], m, out["ratio"][i]) for i in range(len(scenes))]
    shape = (Vs.size, xs.size)
    return dict(event=np.array([e[0] for e in ev]).reshape(shape), eta=np.array([e[1] for e in ev]).reshape(shape),
                m_cr=np.array([e[2] for e in ev]).reshape(shape), ratio=np.array([e[3] for e in ev]).reshape(shape),
                V=Vs, x=xs, x_name=name)
