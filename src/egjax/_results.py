"""Outcomes reported per point, so that a vmapped sweep reports a status instead of raising.

`RESULTS` is the one enumeration of outcomes (an `equinox.Enumeration`, as `optimistix.RESULTS`):
the solvers choose outcomes with `RESULTS.where(pred, RESULTS.ok, RESULTS.no_equilibrium)`, and
every array of results, sweep file and JSON output holds an outcome as its integer *code*, the
position of its item in `RESULTS` (`status_code(RESULTS.gent_locking)` is 2); `status_name(code)` is the
way back to its name. The codes are part of the stored format (sweep stores, JSON): they are
stable, and a new outcome is appended to `RESULTS`, never inserted.
"""

from __future__ import annotations

import types

import equinox as eqx
import jax.numpy as jnp
import numpy as np

__all__ = ["CODES", "METHOD_FAILURES", "RESULTS", "STATUS", "STATUS_NAMES", "as_outcome", "status_code", "status_name"]


class RESULTS(eqx.Enumeration):
    """The outcome of a base state, a critical search, an extreme over modes or a fold location.
    Physics outcomes (`ok`, `no_equilibrium`, `gent_locking`, `no_bifurcation`,
    `no_differential_growth`) are answers; the others (`METHOD_FAILURES`) say that the method
    could not answer there."""

    ok = "ok"
    no_equilibrium = (
        "no spherically symmetric equilibrium on the branch from the unloaded state "
        "(beyond a limit point such as electric pull-in)"
    )
    gent_locking = "the base state reaches Gent locking (I1 - 3 -> J_m)"
    no_bifurcation = "no bifurcation up to the end of the growth path"
    riccati_blowup = "the impedance blew up inside the shell before a root was bracketed"
    root_failed = (
        "a root refinement did not converge: the critical growth of a mode (or it converged to a pole), "
        "a fold on the extended system F = F_lambda = 0, or the continuation of a branch"
    )
    no_differential_growth = "Gv = 1 is isotropic growth: there is no differential growth"
    singular_coordinate = (
        "lambda is (nearly) constant through the thickness: the lambda form of the Riccati equation "
        "(Eq. 54) divides by zero there"
    )
    precision_loss = "the shooting solutions lost linear independence: the determinant would be noise"
    ode_failed = "the through-thickness ODE solve failed (step budget exhausted or a non-finite value)"
    budget_exhausted = (
        "the search ran out of continuation steps (GrowthSearch.max_path) before the end of the growth path"
    )
    coarse_table = (
        "the Chebyshev table of the Stroh coefficients does not resolve the shell (its last coefficients "
        "are above the table tolerance): more nodes or the reference method are needed"
    )
    no_fold = "no fold (limit point) on the traced branch up to the end of its range (egjax.limit_points)"


# The names in the order of their codes. equinox keeps an enumeration's items by name in the order
# they were defined and gives no public way to list them or to read an item's index: this module is
# the one place that reads them (`_name_to_item`, `_value`).
STATUS_NAMES: tuple[str, ...] = tuple(RESULTS._name_to_item)


def status_code(item: RESULTS):
    """The integer code of an outcome (an int32 array, traced inside a compiled program), e.g.
    `status_code(RESULTS.where(converged, RESULTS.ok, RESULTS.no_equilibrium))`."""
    return jnp.asarray(item._value, jnp.int32)


def as_outcome(codes) -> RESULTS:
    """The `RESULTS` item(s) of integer codes (an array of codes gives a batched item), so that
    stored codes can enter `RESULTS.where`."""
    return type(RESULTS.ok)(jnp.asarray(codes, jnp.int32), RESULTS)


def status_name(c) -> str:
    """The name of an integer status code (as stored in arrays, sweeps and JSON output)."""
    return STATUS_NAMES[int(c)]


# The codes by name, for comparing arrays of stored codes (`result == CODES.ok`); derived from
# RESULTS, not a second table.
CODES = types.SimpleNamespace(**{name: i for i, name in enumerate(STATUS_NAMES)})

# The names by name, for the records' statuses (`rec["status"] == STATUS.ok`): a status is never a
# string literal outside this module, so a misspelt one fails where it is written (AttributeError),
# not silently in a comparison. Derived from RESULTS.
STATUS = types.SimpleNamespace(**{name: name for name in STATUS_NAMES})

# Failures of a numerical method (not physics outcomes): the method could not answer there.
METHOD_FAILURES = (STATUS.riccati_blowup, STATUS.root_failed, STATUS.singular_coordinate, STATUS.precision_loss,
                   STATUS.ode_failed, STATUS.budget_exhausted, STATUS.coarse_table)
METHOD_FAILURE_CODES = np.asarray([STATUS_NAMES.index(n) for n in METHOD_FAILURES], np.int32)


def at_edge(m_cr, modes) -> bool:
    """Whether an extreme's mode m_cr is an end of the searched modes where more modes could change
    it: the highest mode searched, or the lowest when it is above m = 2 (the lowest mode there is).
    Such an m_cr is the extreme of the modes searched only, not necessarily of the shell: the
    default shell's extreme over 2-20 is 0.41028 at m = 8, over 2-5 it would be 0.40199 at m = 5."""
    if m_cr is None:
        return False
    ms = [int(m) for m in modes]
    return int(m_cr) == max(ms) or (int(m_cr) == min(ms) and int(m_cr) > 2)


EDGE_NOTE = "an end of the modes searched: the extreme over more modes may lie beyond it"
