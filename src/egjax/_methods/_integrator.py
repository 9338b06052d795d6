"""The one Diffrax solve every impedance method (and the mode shapes) uses."""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax.numpy as jnp

__all__ = ["Integrator"]


class Integrator(eqx.Module):
    """Diffrax solver, step-size controller and step budget, shared by every method.

    **Arguments:**

    - `solver`: a Diffrax solver with an error estimate (default `Tsit5()`; `OuterRiccati`
      defaults to `Dopri8()`).
    - `rtol`: relative tolerance of the `PIDController` for the refinement of a root (its
      absolute tolerance is rtol/100: the impedance is O(1) in units of the moduli).
    - `scan_rtol`: tolerance while bracketing along the path (only signs are needed there).
      (Python floats are compile-time constants; pass JAX arrays to vary tolerances without
      recompiling, as the work-precision benchmark does.)
    - `max_steps`: Diffrax step budget; exhausting it is reported as not ok, never raised.
    """

    solver: diffrax.AbstractAdaptiveSolver = diffrax.Tsit5()
    rtol: float = 1e-10
    scan_rtol: float = 1e-6
    max_steps: int = eqx.field(static=True, default=4096)

    def tolerance(self, scan):
        """`scan_rtol` while scanning (`scan` may be traced), `rtol` otherwise."""
        return jnp.where(scan, self.scan_rtol, self.rtol)

    def solve(self, field, t0, t1, y0, args, rtol, active=None, saveat=None):
        """One solve of dy/dt = field(t, y, args) from t0 to t1 (forward-mode differentiable,
        never raising: failures come back in `sol.result`).

        With `active` (a boolean per mode) the step-size controller measures the error over the
        active modes only (`masked_rms`): frozen or inactive modes have zero error, and counting
        them in an RMS would loosen the tolerance of a one-mode solve by the square root of the
        mode count."""
        norm = {} if active is None else dict(norm=eqx.Partial(masked_rms, jnp.asarray(active)))
        return diffrax.diffeqsolve(
            diffrax.ODETerm(field),
            self.solver,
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


def masked_rms(active, err):
    """RMS of the error over the active modes: `err` is (per-mode array (M, ...), the rest)."""
    per_mode, *rest = err
    w = active.reshape(active.shape + (1,) * (per_mode.ndim - active.ndim))
    count = jnp.sum(active) * (per_mode[0].size if per_mode.ndim > active.ndim else 1) + 1
    rest_sq = sum(jnp.sum(r**2) for r in rest)
    return jnp.sqrt((jnp.sum(jnp.where(w, per_mode**2, 0.0)) + rest_sq) / count)
