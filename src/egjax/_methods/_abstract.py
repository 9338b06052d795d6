"""What every impedance method shares: the residual record, the constructor (formulation
fields plus one `Integrator`), the pole bound and the end-of-solve bookkeeping."""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from .._base_state import BaseState
from .._impedance import riccati_field, stiffness
from .._results import RESULTS, status_code
from .._scene import Scene
from ._integrator import Integrator, succeeded

__all__ = ["AbstractImpedanceMethod", "Residual"]


def _as(dtype):
    return lambda x: jnp.asarray(x, dtype)


class Residual(eqx.Module):
    """Bifurcation residual per mode and its bookkeeping (fixed dtypes, so that the record of
    any method has a structure known without tracing it: `skipped`)."""

    value: Float[Array, " modes"] = eqx.field(converter=_as(jnp.float64))
    ok: Bool[Array, " modes"] = eqx.field(converter=_as(bool))
    num_steps: Int[Array, ""] = eqx.field(converter=_as(jnp.int32))
    result: Int[Array, " modes"] = eqx.field(converter=_as(jnp.int32))  # a status code (`RESULTS`): ok, else why

    @classmethod
    def skipped(cls, n: int) -> Residual:
        """The record of a solve not taken for n modes (zeros; the search's idle branch)."""
        return cls(jnp.zeros((n,)), jnp.zeros((n,), bool), jnp.zeros((), jnp.int32), jnp.zeros((n,), jnp.int32))


class AbstractImpedanceMethod(eqx.Module):
    """A way of evaluating the bifurcation residual for one base state: a formulation (the
    subclass) and an `Integrator` (the Diffrax solve).

    **Arguments:**

    - `integrator`: the `Integrator` (default: the class's `default_solver` with rtol 1e-10,
      scan_rtol 1e-6, 4096 steps). For convenience its fields can be given directly:
      `OuterRiccati(rtol=1e-8)` is `OuterRiccati(Integrator("Dopri8", rtol=1e-8))`.
    - `blowup`: |Z| / ((1 + |P|)(1 + kappa^2) max(1, stiffness)) above which the impedance has a
      pole inside the shell (`pole_bound`).
    - the formulation's own fields (`LambdaRiccati.singular_tol`, `DeterminantShooting.max_loss`).
    """

    integrator: Integrator
    blowup: float = eqx.field(static=True, default=1e2)
    default_solver: ClassVar[str] = "Tsit5"  # a Diffrax solver's name (resolved at trace time)

    def __init__(self, integrator: Integrator | None = None, *, solver=None, rtol=None, scan_rtol=None,
                 max_steps=None, **fields):
        integ = Integrator(solver=self.default_solver) if integrator is None else integrator
        over = {k: v for k, v in dict(solver=solver, rtol=rtol, scan_rtol=scan_rtol, max_steps=max_steps).items()
                if v is not None}
        if over:
            integ = Integrator(**{**{k: getattr(integ, k) for k in ("solver", "rtol", "scan_rtol", "max_steps")},
                                  **over})
        self.integrator = integ
        names = {f for c in type(self).__mro__ for f in getattr(c, "__annotations__", {})} - {"integrator"}
        for k, v in fields.items():
            if k not in names or k == "default_solver":
                raise TypeError(f"{type(self).__name__} got an unexpected argument {k!r}")
            setattr(self, k, v)

    @property
    def quadrature(self):
        """The through-thickness rule of the base states a search computes for this method
        (`_quadrature`): None, the tanh-sinh default of every base state."""
        return None

    # the integrator's settings, read through the method
    @property
    def rtol(self):
        return self.integrator.rtol

    @property
    def scan_rtol(self):
        return self.integrator.scan_rtol

    @property
    def solver(self):
        return self.integrator.solver

    @property
    def max_steps(self):
        return self.integrator.max_steps

    def _riccati(self, scene, state, kappa, t0, t1, Z0, tau0, scan, active):
        """Z from Z0 at t0 to t1 (Eq. 54 in t = ln R) with the pole bound of this method."""
        bound = pole_bound(self, scene, state, kappa)
        active = jnp.ones(kappa.shape, bool) if active is None else active
        sol = self.integrator.solve(riccati_field, t0, t1, (Z0, tau0), (scene, state, kappa, bound, active),
                                    self.integrator.tolerance(scan), active)
        return sol, bound

    def prepare_batch(self, scenes: Scene, states: BaseState, used) -> dict:
        """What `residual_prepared` needs of B base states besides the states themselves
        (`scenes`, `states`: array leaves with a leading axis B; `used`: (B,) the states that will
        be evaluated), as a dict of arrays: nothing by default; `TabulatedRiccati`: their Stroh
        tables. A search prepares each state once (a kernel of its own, `_kernels.prepare`) and
        evaluates residuals of it for the modes it needs."""
        return {}

    def prepared_like(self, scenes: Scene, B: int) -> dict:
        """Zero arrays shaped like `prepare_batch`'s output for B states of `scenes`' structure (to
        build the residual's program before any state is prepared)."""
        return {}

    def residual_prepared(self, scenes: Scene, states: BaseState, prepared: dict, m, active, *,
                          scan=False) -> Residual:
        """Residuals of B base states (and what `prepare_batch` made of them) for modes `m` and
        `active` (B, M): per-mode fields (B, M), `num_steps` the largest of the batch. By default each
        state is its own `residual` solve, vmapped (each with its own steps); `TabulatedRiccati`
        integrates the whole batch as one ODE."""
        del prepared
        one = lambda sc, st, mm, act: self.residual(sc, st, mm, scan=scan, active=act)
        r = jax.vmap(one)(scenes, states, m, active)
        return Residual(r.value, r.ok, jnp.max(r.num_steps), r.result)

    def residual_batch(self, scenes: Scene, states: BaseState, m, active, *, scan=False) -> Residual:
        """`residual_prepared` of `prepare_batch`: the residuals of B base states at once."""
        prepared = self.prepare_batch(scenes, states, jnp.any(active, axis=1))
        return self.residual_prepared(scenes, states, prepared, m, active, scan=scan)

    @abc.abstractmethod
    def residual(self, scene: Scene, state: BaseState, m, *, scan: bool = False, active=None) -> Residual:
        """det of the boundary impedance mismatch for modes `m` (1-D array).

        `scan=True` uses `scan_rtol` (`scan` may be a traced boolean); modes where `active` is False
        are not integrated (their value is meaningless), which lets a batched scan skip modes it
        has already resolved.
        """


def codes(ok, failure: int):
    return jnp.where(ok, status_code(RESULTS.ok), failure).astype(jnp.int32)


def pole_bound(method, scene, state, kappa):
    """|Z| above which the impedance of a mode has a pole inside the shell: `blowup` times the
    natural size of an impedance, (1 + |P|)(1 + kappa^2) times the stiffness scale of the state
    (so that a stiff state near Gent locking, with moduli of 1e6, is not mistaken for a pole)."""
    return method.blowup * (1.0 + jnp.abs(scene.P)) * (1.0 + kappa**2) * jnp.maximum(1.0, stiffness(scene, state))


def finish(sol, bound, D, Zfar):
    solved = succeeded(sol)
    bounded = jnp.max(jnp.abs(Zfar), axis=(-2, -1)) <= bound
    det = jnp.linalg.det(D)
    ok = solved & bounded & jnp.isfinite(det)
    # A frozen (blown-up) mode is a pole; a failed solve of a bounded impedance is the ODE's failure.
    result = jnp.where(ok, status_code(RESULTS.ok), jnp.where(bounded, status_code(RESULTS.ode_failed),
                                                               status_code(RESULTS.riccati_blowup)))
    return Residual(det, ok, sol.stats["num_steps"], result.astype(jnp.int32))


def outer_frame(n: int, shape) -> Float[Array, "... 2n n"]:
    """[U; S] = [I; 0]: the n solutions with a traction-free outer face (S(r_o) = 0), per mode."""
    return jnp.broadcast_to(jnp.concatenate([jnp.eye(n), jnp.zeros((n, n))]), shape + (2 * n, n))
