"""The one Diffrax solve every impedance method (and the mode shapes) uses."""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax.numpy as jnp

from .._defaults import RTOL

__all__ = ["Integrator", "succeeded"]


class Integrator(eqx.Module):
    """Diffrax solver, step-size controller and step budget, shared by every method.

    **Arguments:**

    - `solver`: a Diffrax solver with an error estimate, or the name of one (default `"Tsit5"`;
      `OuterRiccati` defaults to `"Dopri8"`). A name is resolved when the program is traced, so
      that building methods (and loading a compiled program in a later process) never imports
      Diffrax.
    - `rtol`: relative tolerance of the `PIDController` for the refinement of a root (its
      absolute tolerance is rtol/100: the impedance is O(1) in units of the moduli).
    - `scan_rtol`: tolerance while bracketing along the path (only signs are needed there).
      (Python floats are compile-time constants; pass JAX arrays to vary tolerances without
      recompiling, as the work-precision benchmark does.)
    - `max_steps`: Diffrax step budget; exhausting it is reported as not ok, never raised.
    """

    solver: Any = eqx.field(static=True, default="Tsit5")
    rtol: float = RTOL
    scan_rtol: float = 1e-6
    max_steps: int = eqx.field(static=True, default=4096)

    def tolerance(self, scan):
        """`scan_rtol` while scanning (`scan` may be traced), `rtol` otherwise."""
        return jnp.where(scan, self.scan_rtol, self.rtol)

    def solve(self, field, t0, t1, y0, args, rtol, active=None, saveat=None, norm=None):
        """One solve of dy/dt = field(t, y, args) from t0 to t1 (forward-mode differentiable,
        never raising: failures come back in `sol.result`).

        With `active` (a boolean per mode) the step-size controller measures the error over the
        active modes only (`masked_rms`): frozen or inactive modes have zero error, and counting
        them in an RMS would loosen the tolerance of a one-mode solve by the square root of the
        mode count. `norm` (a function of the scaled error) replaces that measure."""
        import diffrax

        if norm is not None:
            norm = dict(norm=norm)
        else:
            norm = {} if active is None else dict(norm=eqx.Partial(masked_rms, jnp.asarray(active)))
        return diffrax.diffeqsolve(
            diffrax.ODETerm(field),
            self.diffrax_solver(),
            t0,
            t1,
            None,
            y0,
            args=args,
            saveat=diffrax.SaveAt(t1=True) if saveat is None else saveat,
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * 1e-2, **norm),
            adjoint=diffrax.ForwardMode(),
            max_steps=self.max_steps,
            throw=False,
        )

    def diffrax_solver(self):
        """The Diffrax solver instance (`solver`, or the solver class it names)."""
        if not isinstance(self.solver, str):
            return self.solver
        import diffrax

        cls = getattr(diffrax, self.solver, None)
        if not (isinstance(cls, type) and issubclass(cls, diffrax.AbstractAdaptiveSolver)):
            raise ValueError(f"solver must be a Diffrax adaptive solver or the name of one (e.g. 'Tsit5', "
                             f"'Dopri8'); got {self.solver!r}")
        return cls()


def succeeded(sol):
    """Whether a Diffrax solve of `Integrator.solve` succeeded (per solve: a boolean array)."""
    import diffrax

    return sol.result == diffrax.RESULTS.successful


def masked_rms(active, err):
    """RMS of the error over the active modes: `err` is (per-mode array (M, ...), the rest)."""
    per_mode, *rest = err
    w = active.reshape(active.shape + (1,) * (per_mode.ndim - active.ndim))
    count = jnp.sum(active) * (per_mode[0].size if per_mode.ndim > active.ndim else 1) + 1
    rest_sq = sum(jnp.sum(r**2) for r in rest)
    return jnp.sqrt((jnp.sum(jnp.where(w, per_mode**2, 0.0)) + rest_sq) / count)
