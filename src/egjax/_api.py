"""The batched public entry point: critical ratios over voltages x modes in one compiled call.

`critical_ratios(scene, modes, voltages)` vmaps `critical_modes` over the voltages (and shares
the base state between all modes at each voltage). The scalar case is the same function with
one voltage and one mode. Parameters travel as arrays, so new values reuse the compiled code;
only the shapes, the scene's structure (material, electric or not, convention) and the solver
settings are compile-time constants.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from ._critical import Critical, Extreme, critical_modes, extreme
from ._impedance import AbstractImpedanceMethod, OuterRiccati
from ._scene import Scene

__all__ = ["CGRSolution", "critical_ratios"]


class CGRSolution(eqx.Module):
    """Critical states for voltages x modes and the extreme CGR per voltage (Eq. 63)."""

    voltages: Float[Array, " V"]
    modes: Int[Array, " M"]
    critical: Critical  # fields shaped (V, M)
    extreme: Extreme  # fields shaped (V,)


TRACE_COUNT = [0]  # incremented when `_solve` is traced (tests check that sweeps do not recompile)


@eqx.filter_jit
def _solve(scene, modes, voltages, method, n_scan, eta_max, chunk, rtol, batch):
    TRACE_COUNT[0] += 1
    def one(V):
        sc = eqx.tree_at(lambda s: s.V, scene, V)
        crit = critical_modes(sc, modes, method=method, n_scan=n_scan, eta_max=eta_max, chunk=chunk, rtol=rtol)
        return crit, extreme(sc, crit, modes)

    crit, ext = jax.lax.map(one, voltages, batch_size=batch)
    return CGRSolution(voltages=voltages, modes=modes, critical=crit, extreme=ext)


def critical_ratios(
    scene: Scene,
    modes,
    voltages=None,
    *,
    method: AbstractImpedanceMethod = OuterRiccati(),
    n_scan: int = 48,
    eta_max: float = 20.0,
    chunk: int = 4,
    rtol: float = 1e-11,
    batch: int | None = None,
) -> CGRSolution:
    """Critical growth ratio eta/gamma for every (voltage, mode), and the extreme CGR.

    **Arguments:**

    - `scene`: the `Scene` (its `V` is replaced by each of `voltages`).
    - `modes`: 1-D integer modes, each >= 2 (m = 1 is a rigid translation, NOTES.md).
    - `voltages`: 1-D array of Vbar; default `[scene.V]`.
    - `method`, `n_scan`, `eta_max`, `chunk`, `rtol`: see `critical_modes`.
    - `batch`: voltages vmapped together (`jax.lax.map(..., batch_size=batch)`); default 1 on
      CPU, all at once on an accelerator.

    **Returns:** a `CGRSolution`; `critical` fields have shape (len(voltages), len(modes)).
    """
    modes = jnp.atleast_1d(jnp.asarray(modes))
    if modes.ndim != 1 or not jnp.issubdtype(modes.dtype, jnp.integer):
        raise ValueError(f"modes must be a 1-D array of integers >= 2; got {modes!r}")
    if int(jnp.min(modes)) < 2:
        raise ValueError(
            "modes must be integers >= 2 (m = 1 is a rigid translation with det Z identically 0); "
            f"got min {int(jnp.min(modes))}"
        )
    if batch is None:
        # On a CPU a vmapped adaptive solve runs until its slowest lane finishes, so voltages are
        # taken one at a time (each stops its scan as soon as its modes are resolved: 2x faster
        # on the Section 5.2 map); accelerators prefer the whole batch at once.
        batch = 1 if jax.default_backend() == "cpu" else None
    if voltages is None:
        voltages = jnp.atleast_1d(scene.V)
    voltages = jnp.atleast_1d(jnp.asarray(voltages, jnp.float64))
    if voltages.ndim != 1:
        raise ValueError("voltages must be a 1-D array")
    if not bool(jnp.all(voltages >= 0)):
        raise ValueError(f"V must be >= 0; got {voltages}")
    if scene.electric is None and bool(jnp.any(voltages != 0)):
        raise ValueError("V must be 0 in a scene without electric coupling (give alpha/beta)")
    # Canonical dtypes (no weak types), so that new parameter values never retrace.
    scene = jax.tree.map(lambda x: jnp.asarray(x, jnp.result_type(x, jnp.float64)) if eqx.is_inexact_array_like(x)
                         and not isinstance(x, bool) else x, scene)
    return _solve(scene, modes, voltages, method, n_scan, eta_max, chunk, rtol, batch)
