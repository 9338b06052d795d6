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
from ._results import METHOD_FAILURES, STATUS, STATUS_NAMES
from ._scene import Scene, as_scene
from ._search import GrowthSearch

__all__ = ["EVENTS", "first_events"]

# a load path's first event (`LoadPath.first`) as one of EVENTS
_KIND = {"wrinkling": "wrinkling", "fold": "fold", "gent_locking": "gent_locking", "end": "nothing"}

EVENTS = ("wrinkling", "fold", "gent_locking", "nothing", "method_failure")


def _event(result, eta, eta_end, modes, ratio):
    """(event index, eta of the event, m_cr, ratio) for one point's per-mode results."""
    status = np.asarray(STATUS_NAMES)[np.asarray(result)]  # names from the enumeration
    ok = status == STATUS.ok
    if np.any(np.isin(status, METHOD_FAILURES)):
        return EVENTS.index("method_failure"), np.nan, -1, np.nan
    if np.any(ok):
        j = int(np.nanargmin(np.where(ok, eta, np.nan)))  # the first along the path
        return EVENTS.index("wrinkling"), float(eta[j]), int(modes[j]), float(ratio[j])
    if np.any(status == STATUS.no_equilibrium):
        return EVENTS.index("fold"), float(np.nanmin(eta_end)), -1, np.nan
    if np.any(status == STATUS.gent_locking):
        return EVENTS.index("gent_locking"), float(np.nanmin(eta_end)), -1, np.nan
    return EVENTS.index("nothing"), float(np.nanmax(eta_end)), -1, np.nan


def first_events(scene: Scene, modes, *, V=None, Ro=None, Gv=None, along: str = "growth", eta=None, load_max=None,
                 method: AbstractImpedanceMethod | None = None, search: GrowthSearch | None = None,
                 progress=None) -> dict:
    """The first event along the growth path over the grid V x Ro (or V x Gv); or, with `along`
    "V" or "P", along that load path over the grid eta x Ro (or eta x Gv): each shell grown to eta
    on its growth path (gamma from Gv), then loaded from 0 (`critical_loads`, to `load_max`).

    **Returns:** a dict with `event` (index into `EVENTS`, shape (nV, nX)), `eta` (where it
    happens; for `nothing` the end of the searched path), `m_cr` and `ratio` (wrinkling only),
    the grid `V` and `x` (Ro or Gv) and its name `x_name`. Along a load path: `event`, `load`
    (where it happens; for `nothing` the end of the traced range) and `m_cr`, shape (n_eta, nX),
    the grid `eta` and `x`, `x_name`, and `along`."""
    scene = as_scene(scene)
    if (Ro is None) == (Gv is None):
        raise ValueError("first_events needs exactly one of Ro= and Gv= (the second grid axis)")
    if along != "growth":
        return _along(scene, modes, along, eta, Ro, Gv, load_max, method, progress)
    if V is None:
        raise ValueError("first_events along the growth path needs V= (the voltages of the map)")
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


def _along(scene: Scene, modes, along: str, eta, Ro, Gv, load_max, method, progress) -> dict:
    """`first_events` along V or P: one `critical_loads` per point of the grid eta x (Ro or Gv)."""
    from ._kinematics import path_gamma
    from ._load_path import critical_loads

    if eta is None:
        raise ValueError(f"first_events along {along} needs eta= (the growths of the map, on the growth path)")
    etas = np.atleast_1d(np.asarray(eta, float))
    xs = np.atleast_1d(np.asarray(Ro if Ro is not None else Gv, float))
    name = "Ro" if Ro is not None else "Gv"
    shape = (etas.size, xs.size)
    event, load, m_cr = np.zeros(shape, int), np.full(shape, np.nan), np.full(shape, -1)
    for i, e in enumerate(etas):
        for j, x in enumerate(xs):
            sc = eqx.tree_at(lambda s: getattr(s, name), scene, jnp.asarray(x))
            path = critical_loads(sc, along, modes, gamma=float(path_gamma(sc, e)), eta=float(e), load_max=load_max,
                                  method=method, progress=progress)
            failed = any(r["status"] in METHOD_FAILURES for r in path.results)
            first = path.first
            event[i, j] = EVENTS.index("method_failure" if failed else _KIND.get(first["kind"], "fold"))
            load[i, j] = first.get("load", np.nan) if not failed else np.nan
            m_cr[i, j] = first.get("m", -1) if first["kind"] == "wrinkling" and not failed else -1
    return dict(event=event, load=load, m_cr=m_cr, eta=etas, x=xs, x_name=name, along=along)
