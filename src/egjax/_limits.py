"""Whole branches of the base state and their limit points (folds).

Along one control parameter mu - the voltage Vbar at fixed pressure (`along="V"`), the pressure
Pbar at fixed voltage (`"P"`), or the growth eta along the scene's growth path at fixed loads
(`"growth"`) - the equilibria F(lambda_i, mu) = 0 (Eq. 27) form a curve in the (lambda_i, mu) plane.
`trace` follows it by **pseudo-arclength continuation** from the state that the branch from the
unloaded shell reaches at the start value of mu (V = 0, P = 0 or eta = 1): the tangent
t = (-F_mu, F_lambda)/|.| (oriented to continue the previous one), an Euler predictor x + h t, and
Newton on the bordered system [F(x) = 0, t . (x - x_pred) = 0], with step control, so the curve is
followed through folds (both the stable and the unstable part, through snap-through).

A **fold** is where the mu-component of the tangent changes sign; it is refined by Newton on the
extended system F = 0, F_lambda = 0 in (lambda_i, mu) (`_continuation.locate_fold`) to the solver
tolerance, and reported with a `RESULTS` status (`ok`, or `root_failed` where that Newton did not
converge). The first fold along V at fixed P is electric pull-in; along P at fixed V the
pressure maximum (and the minimum after a Gent snap-through); along the growth path, the growth
at which the path meets a fold. `fold_value` gives a located fold as a differentiable function of
the scene (the implicit function theorem on the extended system).

**Where a trace ends** (`Branch.stop`, one of `TRACE_ENDS`, with the point it reached,
`mu_end`, `lam_end`): at the end of the range, `mu_max` (default: none along V and P; along the
growth path the end of the growth search, `GrowthSearch.eta_end`); at the **stretch bound**, where
the elastic hoop stretch of the inner face lambda_i/eta reaches `stretch_max` (default 10: I1 of
about 200, far past the range of any of the strain energies; a Gent material locks before it for
J_m < 197) or falls to `stretch_min` (default 1/4: I1 = 256, a shell compressed by external
pressure); where the branch turns back to the start value (V = 0, eta = 1); after `n_folds`
folds; next to Gent locking; where the corrector lost the branch; or at the step budget
(`n_points` points, 4 `n_points` tries). So the default range is set by the scene's own material
and geometry, not by a fixed load: the pressure maximum of a thick neo-Hookean shell (above 2 mu
for Ro > 11) and the pull-in voltage of the paper convention (Eq. 29: of the scale of V / beta)
lie inside it. Along P a negative `mu_max` traces towards external pressure (P < 0, the shell
compressed) instead of inflation. `limit_points` returns the folds with that end and a status, `no_fold` where the
traced part of the branch has none.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ._base_state import _finish, _residual, admissible_interval
from ._continuation import Path, fold_system, follow, locate_fold
from ._kinematics import path_gamma
from ._results import RESULTS, STATUS, status_code, status_name
from ._scene import Scene, as_scene, require_electric

__all__ = ["ALONG", "Branch", "Limits", "STRETCH_MAX", "STRETCH_MIN", "TRACE_ENDS", "default_mu_max", "trace",
           "limit_points",
           "fold_value"]

ALONG = ("V", "P", "growth")
NO_FOLD = -1  # the status of an unused fold slot (not a status code: the store's "no status" fill)
RUNNING = -2  # `end` while the trace goes on
STRETCH_MAX = 10.0  # default bound of the elastic hoop stretch lambda_i / eta at the inner face
# default lower bound of that stretch (a trace that compresses the shell: external pressure, P < 0):
# I1 = a^-4 + 2 a^2 = 256 at a = 1/4, the scale of I1 = 200 at the upper bound
STRETCH_MIN = 0.25

# Why a trace stopped (`Branch.stop` is the index of one of these): the name and what it means.
TRACE_ENDS = {
    "range_end": "the traced parameter reached the end of the range (mu_max)",
    "stretch_bound": "the elastic hoop stretch lambda_i/eta at the inner face reached stretch_max (or stretch_min)",
    "turned_back": "the branch turned back to the start value of the traced parameter (V = 0, eta = 1)",
    "folds": "the trace met n_folds folds and stopped at the last one",
    "gent_locking": "the branch reached the edge of the admissible interval (Gent locking)",
    "lost": "the corrector lost the branch (its step fell below 1e-10)",
    "step_budget": "the trace used its step budget (n_points points, 4 n_points tries)",
    "no_start": "the branch from the unloaded shell does not reach the start value (no equilibrium there)",
}
_STOP = {name: i for i, name in enumerate(TRACE_ENDS)}


def _point(scene: Scene, along: str, mu, gamma, eta):
    """(scene, gamma, eta) at control value mu."""
    if along == "V":
        return eqx.tree_at(lambda s: s.V, scene, mu), gamma, eta
    if along == "P":
        return eqx.tree_at(lambda s: s.P, scene, mu), gamma, eta
    return scene, path_gamma(scene, mu), mu


def F(scene, along, lam, mu, gamma, eta):
    sc, g, e = _point(scene, along, mu, gamma, eta)
    return _residual(lam, (sc, g, e))


def _start(scene: Scene, along: str, gamma, eta):
    """(lambda_i, mu, ok) where the branch from the unloaded shell reaches the start value of mu."""
    if along == "V":
        sc = eqx.tree_at(lambda s: s.V, scene, jnp.zeros(()))
        tr, st = follow(sc, Path(gamma_t=gamma, eta_t=eta), 2.0)
        return st.lam_i, jnp.zeros(()), st.result == 0
    if along == "P":
        sc = eqx.tree_at(lambda s: s.P, scene, jnp.zeros(()))
        tr, st = follow(sc, Path(gamma_t=gamma, eta_t=eta), 2.0)
        return st.lam_i, jnp.zeros(()), st.result == 0
    tr, st = follow(scene, Path(gamma_t=jnp.ones(()), eta_t=jnp.ones(()), on_path=True), 1.0)
    return st.lam_i, jnp.ones(()), st.result == 0


def _grad(scene, along, lam, mu, gamma, eta):
    return jax.jacfwd(lambda l, q: F(scene, along, l, q, gamma, eta), argnums=(0, 1))(lam, mu)


def _tangent(scene, along, lam, mu, gamma, eta, prev):
    F_l, F_m = _grad(scene, along, lam, mu, gamma, eta)
    t = jnp.stack([-F_m, F_l])
    t = t / jnp.linalg.norm(t)
    return jnp.where(jnp.dot(t, prev) < 0, -t, t)


def _refine_fold(scene, along, x, gamma, eta):
    """The fold near x = (lambda_i, mu) (`_continuation.locate_fold`); returns (x, converged)."""
    return locate_fold(lambda lam, mu: F(scene, along, lam, mu, gamma, eta), x)


class Branch(eqx.Module):
    """A traced branch: `n` points (lam_i, mu) in order along it, the folds met on it."""

    along: str = eqx.field(static=True)
    lam_i: Float[Array, " N"]
    mu: Float[Array, " N"]
    stable: Bool[Array, " N"]  # F_lambda > 0: the part of the branch before the first fold and beyond an even number
    n: Int[Array, ""]
    fold_lam: Float[Array, " K"]
    fold_mu: Float[Array, " K"]
    fold_status: Int[Array, " K"]  # status codes of the folds (ok, root_failed); NO_FOLD in unused slots
    n_folds: Int[Array, ""]
    # how the trace ended, a status code: ok (it reached mu_max or the point budget), gent_locking (the
    # admissible interval's edge), root_failed (the corrector lost the branch: its step fell below 1e-10),
    # no_equilibrium (the branch does not reach the start value)
    end: Int[Array, ""]
    stop: Int[Array, ""]  # why it stopped: the index of a name in TRACE_ENDS
    mu_end: Float[Array, ""]  # the last point reached (mu, lambda_i); NaN without a start
    lam_end: Float[Array, ""]
    mu_max: Float[Array, ""]  # the range it was given
    stretch_max: Float[Array, ""]
    stretch_min: Float[Array, ""]


def default_mu_max(scene: Scene, along: str):
    """The default end of the range: none along V and P (the stretch bound ends the trace), the end
    of the growth search along the growth path (`GrowthSearch.eta_end`)."""
    if along == "growth":
        from ._search import GrowthSearch

        return GrowthSearch().eta_end(scene)
    return jnp.asarray(jnp.inf, jnp.float64)


def trace(scene: Scene, along: str = "V", gamma=1.0, eta=1.0, *, mu_max=None, stretch_max=None, stretch_min=None,
          n_points: int = 400, n_folds: int = 4, h0: float = 0.02, h_max: float = 0.1) -> Branch:
    """Follow the branch of equilibria along `along` by pseudo-arclength continuation (module
    docstring) up to `mu_max` (default `default_mu_max`; along P a negative one traces external
    pressure) or the stretch bounds `stretch_max`, `stretch_min` (default `STRETCH_MAX`,
    `STRETCH_MIN`), at most `n_points` points; `Branch.stop` says where it ended."""
    if along not in ALONG:
        raise ValueError(f"along must be one of {ALONG}; got {along!r}")
    gamma = jnp.asarray(gamma, jnp.float64)
    eta = jnp.asarray(eta, jnp.float64)
    mu_max = jnp.asarray(default_mu_max(scene, along) if mu_max is None else mu_max, jnp.float64)
    stretch_max = jnp.asarray(STRETCH_MAX if stretch_max is None else stretch_max, jnp.float64)
    stretch_min = jnp.asarray(STRETCH_MIN if stretch_min is None else stretch_min, jnp.float64)
    # the direction of the trace: towards larger mu, or (along P, to a negative mu_max) smaller
    d = jnp.where(mu_max < 0, -1.0, 1.0) if along == "P" else jnp.ones(())
    mu_min = {"V": -1e-12, "P": None, "growth": 1.0 - 1e-12}[along]  # V >= 0 (V^2 symmetric); eta >= 1
    lam0, mu0, ok0 = _start(scene, along, gamma, eta)
    t0 = _tangent(scene, along, lam0, mu0, gamma, eta, jnp.stack([jnp.zeros(()), d]))

    def bounds(mu):
        sc, g, e = _point(scene, along, mu, gamma, eta)
        return admissible_interval(sc, g, e)

    def body(c):
        k, x, t, h, lams, mus, stab, fl, fm, fs, nf, end, stop, tries = c
        xp = x + h * t

        def G(y):
            return jnp.stack([F(scene, along, y[0], y[1], gamma, eta), jnp.dot(t, y - xp)])

        def newton(i, y):
            dy = jnp.linalg.solve(jax.jacfwd(G)(y), -G(y))
            return y + jnp.where(jnp.all(jnp.isfinite(dy)), dy, jnp.nan)

        y = jax.lax.fori_loop(0, 8, newton, xp)
        res = G(y)
        lo, hi = bounds(y[1])
        inside = (y[0] > lo) & (y[0] < hi)
        near = jnp.linalg.norm(y - xp) <= 0.3 * h + 1e-12
        good = jnp.all(jnp.isfinite(y)) & (jnp.abs(res[0]) < 1e-9) & inside & near
        tn = _tangent(scene, along, y[0], y[1], gamma, eta, t)
        good = good & (jnp.dot(tn, t) > 0.5)  # a turn of more than 60 degrees in one step: too far
        # fold: the mu-component of the tangent changed sign
        fold = good & (jnp.sign(tn[1]) != jnp.sign(t[1])) & (nf < n_folds)
        yf, okf = _refine_fold(scene, along, 0.5 * (x + y), gamma, eta)
        put = lambda arr, v: jnp.where(fold, arr.at[jnp.minimum(nf, n_folds - 1)].set(v), arr)
        fl, fm = put(fl, yf[0]), put(fm, yf[1])
        fs = put(fs, status_code(RESULTS.where(okf, RESULTS.ok, RESULTS.root_failed)))
        nf = nf + fold
        F_l = _grad(scene, along, y[0], y[1], gamma, eta)[0]
        k_new = jnp.where(good, k + 1, k)
        lams = jnp.where(good, lams.at[k_new].set(y[0]), lams)
        mus = jnp.where(good, mus.at[k_new].set(y[1]), mus)
        stab = jnp.where(good, stab.at[k_new].set(F_l > 0), stab)
        x = jnp.where(good, y, x)
        t = jnp.where(good, tn, t)
        # along the growth path the steps grow with eta (its default range runs to eta of 50-300,
        # where lambda_i and eta grow together): the step budget then reaches the range's end
        cap = h_max * (jnp.maximum(1.0, x[1]) if along == "growth" else 1.0)
        h = jnp.where(good, jnp.minimum(h * 1.5, cap), h * 0.5)
        lost = h < 1e-10
        edge = ~good & ~inside & (h < 1e-6)
        end = jnp.where(edge, status_code(RESULTS.gent_locking), jnp.where(lost, status_code(RESULTS.root_failed), end))
        # where the accepted point ends the trace (the first reason that holds, in this order)
        stretch = y[0] / (y[1] if along == "growth" else eta)
        back = good & (y[1] <= mu_min) if mu_min is not None else jnp.zeros((), bool)
        why = [(edge, "gent_locking"), (lost, "lost"), (good & (d * y[1] >= d * mu_max), "range_end"),
               (good & ((stretch >= stretch_max) | (stretch <= stretch_min)), "stretch_bound"), (back, "turned_back"),
               (fold & (nf >= n_folds), "folds")]
        for hit, name in reversed(why):
            stop = jnp.where((stop == RUNNING) & hit, _STOP[name], stop)
        return k_new, x, t, h, lams, mus, stab, fl, fm, fs, nf, end, stop, tries + 1

    def cond(c):
        k, x, t, h, *_, stop, tries = c
        return (k < n_points - 1) & (stop == RUNNING) & (tries < 4 * n_points)

    N, K = n_points, n_folds
    init = (jnp.zeros((), jnp.int32), jnp.stack([lam0, mu0]), t0, jnp.asarray(h0, jnp.float64),
            jnp.full((N,), jnp.nan).at[0].set(lam0), jnp.full((N,), jnp.nan).at[0].set(mu0),
            jnp.zeros((N,), bool).at[0].set(True), jnp.full((K,), jnp.nan), jnp.full((K,), jnp.nan),
            jnp.full((K,), NO_FOLD, jnp.int32), jnp.zeros((), jnp.int32), jnp.asarray(RUNNING, jnp.int32),
            jnp.asarray(RUNNING, jnp.int32), jnp.zeros((), jnp.int32))
    k, x, t, h, lams, mus, stab, fl, fm, fs, nf, end, stop, _ = jax.lax.while_loop(cond, body, init)
    k = jnp.where(ok0, k, -1)
    # a branch lost next to locking (a face within 1 % of the locking stretch, as `_continuation`
    # decides) ended at Gent locking: near it the corrector fails before the interval's edge is met
    sc_end, g_end, e_end = _point(scene, along, x[1], gamma, eta)
    locked = _finish(sc_end, x[0], g_end, e_end, True).locking > 0.99
    at_lock = (stop == _STOP["lost"]) & locked
    stop = jnp.where(at_lock, _STOP["gent_locking"], stop)
    end = jnp.where(at_lock, status_code(RESULTS.gent_locking), end)
    stop = jnp.where(ok0, jnp.where(stop == RUNNING, _STOP["step_budget"], stop), _STOP["no_start"])
    end = jnp.where(end == RUNNING, status_code(RESULTS.ok), end)
    end = jnp.where(ok0, end, status_code(RESULTS.no_equilibrium))
    nan = jnp.asarray(jnp.nan)
    return Branch(along=along, lam_i=lams, mu=mus, stable=stab, n=k + 1, fold_lam=fl, fold_mu=fm, fold_status=fs,
                  n_folds=jnp.where(ok0, nf, 0), end=end, stop=stop.astype(jnp.int32),
                  mu_end=jnp.where(ok0, x[1], nan), lam_end=jnp.where(ok0, x[0], nan), mu_max=mu_max,
                  stretch_max=stretch_max, stretch_min=stretch_min)


_FIELDS = ("lam_i", "mu", "stable", "n", "fold_lam", "fold_mu", "fold_status", "n_folds", "end", "stop", "mu_end",
           "lam_end", "mu_max", "stretch_max", "stretch_min")


def _trace_job(along):
    def job(scene, gamma, eta, mu_max, stretch_max, stretch_min):
        br = trace(scene, along, gamma, eta, mu_max=mu_max, stretch_max=stretch_max, stretch_min=stretch_min)
        return {k: getattr(br, k) for k in _FIELDS}

    job.__name__ = f"trace_{along}"
    return job


_TRACE_JOBS = {a: _trace_job(a) for a in ALONG}


def branch(scene: Scene, along: str = "V", gamma=1.0, eta=1.0, *, mu_max=None, stretch_max=None,
           stretch_min=None, progress=None) -> dict:
    """`trace` as a cached compiled program (`_programs.py`): a dict of NumPy arrays (the first `n`
    points are the branch; `stop`, `mu_end`, `lam_end` say where and why it ended)."""
    import numpy as np

    from ._programs import run

    if along not in ALONG:
        raise ValueError(f"along must be one of {ALONG}; got {along!r}")
    if along == "V":
        require_electric(scene, 'a branch along V (branch/limit_points, along="V")')
    mu_max = default_mu_max(scene, along) if mu_max is None else mu_max
    stretch_max = STRETCH_MAX if stretch_max is None else stretch_max
    stretch_min = STRETCH_MIN if stretch_min is None else stretch_min
    out = run(f"trace_{along}", _TRACE_JOBS[along], scene, jnp.asarray(gamma, float), jnp.asarray(eta, float),
              jnp.asarray(mu_max, float), jnp.asarray(stretch_max, float), jnp.asarray(stretch_min, float),
              progress=progress)
    return {k: np.asarray(v) for k, v in out.items()}


class Limits:
    """What `limit_points` found: the folds (a sequence of dicts: iterating, indexing and `len`
    give the folds), a `status` (`ok` where the traced branch has a fold, `no_fold` where it has
    none up to its end, `no_equilibrium` where the branch does not reach the start value), and
    the `end` of the trace: `reason` (a name of `TRACE_ENDS`), its `description`, the state it
    reached (`V`, `P`, `gamma`, `eta`, `lambda_i`) and the range it was given (`mu_max`,
    `stretch_max`); `branch`: the traced points (`lam_i`, `mu` the traced parameter, `stable`
    lists, in order along the branch)."""

    def __init__(self, along: str, folds: list[dict], status: str, end: dict, branch: dict | None = None):
        self.along, self.folds, self.status, self.end = along, folds, status, end
        self.branch = branch or dict(lam_i=[], mu=[], stable=[])

    def __len__(self):
        return len(self.folds)

    def __getitem__(self, i):
        return self.folds[i]

    def __iter__(self):
        return iter(self.folds)

    def __repr__(self):
        return f"Limits(along={self.along!r}, status={self.status!r}, folds={self.folds!r}, end={self.end!r})"


def limit_points(scene: Scene, along: str = "V", gamma=1.0, eta=1.0, *, mu_max=None, stretch_max=None,
                 stretch_min=None, progress=None) -> Limits:
    """The folds met along the branch from the unloaded state, in order, each a dict with `kind`
    ("fold"), `V`, `P`, `lambda_i`, `lambda_o`, `gamma`, `eta` and `status` ("ok" when located to
    the solver tolerance, "root_failed" otherwise), with the end of the trace and a status
    (`Limits`: `no_fold` where there is none within the traced range). The range: `mu_max` (the
    end value of V, P or eta; default `default_mu_max`) and `stretch_max` (the bound of the
    elastic inner hoop stretch; default `STRETCH_MAX`) and `stretch_min` (its lower bound, for a
    shell compressed by external pressure, `mu_max` < 0 along P; default `STRETCH_MIN`). The first
    fold along V at fixed P is the pull-in voltage; along P at fixed V the pressure maximum."""
    scene = as_scene(scene)
    br = branch(scene, along, gamma, eta, mu_max=mu_max, stretch_max=stretch_max, stretch_min=stretch_min,
                progress=progress)
    g0, e0 = jnp.asarray(gamma, float), jnp.asarray(eta, float)

    def where(lam, mu):
        sc, g, e = _point(scene, along, jnp.asarray(mu), g0, e0)
        return sc, g, e

    out = []
    for i in range(int(br["n_folds"])):
        lam, mu = float(br["fold_lam"][i]), float(br["fold_mu"][i])
        sc, g, e = where(lam, mu)
        st = _finish(sc, jnp.asarray(lam), g, e, True)
        out.append(dict(kind="fold", V=float(sc.V), P=float(sc.P), lambda_i=lam, lambda_o=float(st.lam_o),
                        gamma=float(g), eta=float(e), status=status_name(br["fold_status"][i])))
    reason = list(TRACE_ENDS)[int(br["stop"])]
    mu_end = float(br["mu_end"])
    sc, g, e = where(float(br["lam_end"]), mu_end)
    end = dict(reason=reason, description=TRACE_ENDS[reason], along=along, mu=mu_end, V=float(sc.V), P=float(sc.P),
               gamma=float(g), eta=float(e), lambda_i=float(br["lam_end"]), mu_max=float(br["mu_max"]),
               stretch_max=float(br["stretch_max"]), stretch_min=float(br["stretch_min"]))
    status = STATUS.no_equilibrium if reason == "no_start" else (STATUS.ok if out else STATUS.no_fold)
    n = int(br["n"])
    traced = dict(lam_i=[float(x) for x in br["lam_i"][:n]], mu=[float(x) for x in br["mu"][:n]],
                  stable=[bool(x) for x in br["stable"][:n]])
    return Limits(along, out, status, end, traced)


def fold_value(scene: Scene, along: str, lam_guess, mu_guess, gamma=1.0, eta=1.0):
    """(lambda_i, mu, converged) of the fold near (lam_guess, mu_guess); mu is differentiable in
    the scene's parameters by the implicit function theorem on the extended system
    G = (F, F_lambda) = 0: d(lambda, mu)/d theta = -G_x^-1 G_theta. Compiled once per scene
    structure and `along` (every number is an array argument)."""
    if along not in ALONG:
        raise ValueError(f"along must be one of {ALONG}; got {along!r}")
    from ._programs import _configure

    _configure()
    f64 = lambda x: jnp.asarray(x, jnp.float64)
    return _fold_value(scene, along, f64(lam_guess), f64(mu_guess), f64(gamma), f64(eta))


@eqx.filter_jit
def _fold_value(scene: Scene, along: str, lam_guess, mu_guess, gamma, eta):
    # every traced value is an argument of the custom_jvp function (none is closed over): the
    # growth (gamma, eta) is differentiated like the scene, the starting guess is not
    @jax.custom_jvp
    def solve(sc, g, e, guess):
        return _refine_fold(sc, along, guess, g, e)

    def G(yy, s, g, e):
        return fold_system(lambda lam, mu: F(s, along, lam, mu, g, e))(yy)

    @solve.defjvp
    def _jvp(primals, tangents):
        sc, g, e, guess = primals
        dsc, dg, de, _ = tangents
        y, ok = solve(sc, g, e, guess)
        Gy = jax.jacfwd(G, argnums=0)(y, sc, g, e)
        _, dG = jax.jvp(lambda s, gg, ee: G(y, s, gg, ee), (sc, g, e), (dsc, dg, de))
        dy = jnp.linalg.solve(Gy, -dG)
        return (y, ok), (jnp.where(ok, dy, jnp.nan), jax.custom_derivatives.zero_from_primal(ok))

    y, ok = solve(scene, gamma, eta, jnp.stack([lam_guess, mu_guess]))
    return y[0], y[1], ok
