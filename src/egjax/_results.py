"""Outcomes reported per point, so that a vmapped sweep reports status instead of raising."""

import types

import equinox as eqx

__all__ = ["CODES", "RESULTS", "STATUS_NAMES", "status_name"]


class RESULTS(eqx.Enumeration):
    ok = "ok"
    no_equilibrium = (
        "no spherically symmetric equilibrium on the branch from the unloaded state "
        "(beyond a limit point such as electric pull-in)"
    )
    gent_locking = "the base state reaches Gent locking (I1 - 3 -> J_m)"
    no_bifurcation = "no bifurcation up to the end of the growth path"
    riccati_blowup = "the impedance blew up inside the shell before a root was bracketed"
    root_failed = "the root refinement did not converge (or converged to a pole)"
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


# The integer code of each outcome, in RESULTS' order (0 = ok): results are stored as these
# int32 codes in every vmapped array, sweep file and JSON output. `CODES.name` is the code of
# `RESULTS.name`; `status_name(code)` the way back.
STATUS_NAMES = {
    0: "ok",
    1: "no_equilibrium",
    2: "gent_locking",
    3: "no_bifurcation",
    4: "riccati_blowup",
    5: "root_failed",
    6: "no_differential_growth",
    7: "singular_coordinate",
    8: "precision_loss",
    9: "ode_failed",
    10: "budget_exhausted",
    11: "coarse_table",
}
CODES = types.SimpleNamespace(**{name: code for code, name in STATUS_NAMES.items()})


def status_name(code) -> str:
    """Short string for an integer status code (as stored in sweeps and JSON output)."""
    return STATUS_NAMES[int(code)]

# Failures of a numerical method (not physics outcomes): the method could not answer there.
METHOD_FAILURES = ("riccati_blowup", "root_failed", "singular_coordinate", "precision_loss", "ode_failed",
                   "budget_exhausted", "coarse_table")
METHOD_FAILURE_CODES = tuple(k for k, v in STATUS_NAMES.items() if v in METHOD_FAILURES)
