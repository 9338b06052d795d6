"""Input checks shared by the parameter bundles: a ValueError names the parameter and its range."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

__all__ = ["RANGES", "ParameterError", "concrete", "check", "check_range", "f64"]

# The one table of parameters and their allowed ranges: name -> (allowed, predicate). `Scene`, the
# energies, the command line (`--Ro`, ...) and sweep configs (`scene.Ro`, `solver.rtol`, ...) all
# check against it, so a range is stated once. Predicates take floats and NumPy arrays alike.
RANGES = {
    "Ro": ("a number > 1 (R_o/R_i)", lambda x: x > 1),
    "P": ("a finite number", np.isfinite),
    "V": ("a number >= 0", lambda x: x >= 0),
    "Gv": ("a number > 0", lambda x: x > 0),
    "alpha": ("a number >= 0", lambda x: x >= 0),
    "beta": ("a number >= 0", lambda x: x >= 0),
    "Jm": ("a number > 0, or inf for neo-Hookean", lambda x: x > 0),
    "c2": ("a number in [0, 1) (the I2 share of the shear modulus)", lambda x: (x >= 0) & (x < 1)),
    "gamma6": ("a number >= 0", lambda x: x >= 0),
    "d_sat": ("a number > 0 (the saturation displacement)", lambda x: x > 0),
    # the growth of a base state, and the settings of a solve
    "gamma": ("a number > 0", lambda x: x > 0),
    "eta": ("a number > 0", lambda x: x > 0),
    "lambda_i": ("a number > 0", lambda x: x > 0),
    "rtol": ("a number in (0, 1e-3]", lambda x: (x > 0) & (x <= 1e-3)),
    "eta_max": ("a number > 1, or inf (to within 1 % of the eta/gamma asymptote)", lambda x: x > 1),
    "n_scan": ("an integer >= 4", lambda x: (x >= 4) & (np.floor(x) == x)),
    "chunk": ("an integer >= 1 (points per chunk)", lambda x: (x >= 1) & (np.floor(x) == x)),
    "m": ("an integer >= 2 (m = 1 is a rigid translation)", lambda x: (x >= 2) & (np.floor(x) == x)),
    # outputs
    "points": ("an integer >= 2 (radii through the thickness)", lambda x: (x >= 2) & (np.floor(x) == x)),
    "dpi": ("an integer from 20 to 600", lambda x: (x >= 20) & (x <= 600) & (np.floor(x) == x)),
}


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


class ParameterError(ValueError):
    """A parameter outside its allowed range. `name` is what the message names (`Ro`, `ogden
    sum(mu*alpha)`), `key` the flat parameter it belongs to (a key of `RANGES` or of the energy
    registry, e.g. `ogden_mu`), so that the command line and sweep configs can name their own flag
    or key instead (`named`)."""

    def __init__(self, name: str, allowed: str, got, key: str | None = None):
        self.name, self.allowed, self.got, self.key = name, allowed, got, key or name
        super().__init__(self._text(name))

    def _text(self, label: str) -> str:
        if self.got is None:  # a required parameter that was not given
            return f"{label} is required: {self.allowed}"
        return f"{label} must be {self.allowed}; got {self.got!r}"

    def named(self, label: str) -> str:
        """The message with `label` (a flag, a config key) for the parameter."""
        return self._text(label) if self.name == self.key else f"{label}: {self}"


def check(name: str, x, ok, allowed: str, *, key: str | None = None) -> None:
    """Raise a `ParameterError` naming the parameter and its allowed range (concrete values only)."""
    if isinstance(x, jax.core.Tracer):
        return
    try:
        a = np.asarray(x)
    except jax.errors.ConcretizationTypeError:
        return
    if not bool(np.all(np.isfinite(a))) or not bool(np.all(ok(a))):
        shown = float(a) if a.ndim == 0 else a.tolist()
        raise ParameterError(name, allowed, shown, key)


def check_range(name: str, x) -> None:
    """`check` against the `RANGES` entry of `name`."""
    allowed, ok = RANGES[name]
    check(name, x, ok, allowed)


def f64(x) -> Float[Array, "..."]:
    return jnp.asarray(x, dtype=jnp.float64)
