"""Input checks shared by the parameter bundles: a ValueError names the parameter and its range."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

__all__ = ["concrete", "check", "f64"]


def concrete(x) -> float | None:
    """The Python value of a concrete scalar, or None under tracing / for arrays."""
    if isinstance(x, jax.core.Tracer):
        return None
    if isinstance(x, (int, float, np.number)):
        return float(x)
    try:
        a = np.asarray(x)  # numpy, not jnp: inside jit jnp.asarray of a constant is a tracer
    except (TypeError, jax.errors.ConcretizationTypeError):
        return None
    if a.ndim != 0 or not np.issubdtype(a.dtype, np.number):
        return None
    return float(a)


def check(name: str, x, ok, allowed: str) -> None:
    """Raise a ValueError naming the parameter and its allowed range (concrete values only)."""
    if isinstance(x, jax.core.Tracer):
        return
    try:
        a = np.asarray(x)
    except jax.errors.ConcretizationTypeError:
        return
    if not bool(np.all(np.isfinite(a))) or not bool(np.all(ok(a))):
        shown = float(a) if a.ndim == 0 else a.tolist()
        raise ValueError(f"{name} must be {allowed}; got {shown!r}")


def f64(x) -> Float[Array, "..."]:
    return jnp.asarray(x, dtype=jnp.float64)
