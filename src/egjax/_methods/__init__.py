"""Bifurcation methods: each evaluates the residual whose sign change along the growth path is a
bifurcation (Eq. 59), for all requested modes in one ODE (Z has shape (modes, n, n): the moduli
depend on the base state only, so they are evaluated once per step for all modes).

A method is a formulation (one file each) plus one shared `Integrator` (the Diffrax solver,
step-size controller and step budget, `_integrator.py`):

- `OuterRiccati` (default): Z(r_o) = 0 integrated inwards, residual det(Z(r_i) - Z_i);
- `InnerRiccati`: the paper's route, Z(r_i) = Z_i (Eq. 58) outwards, residual det Z(r_o) (Eq. 59);
- `OuterOrthonormal`: the outer start in homogeneous coordinates (no poles);
- `LambdaRiccati`: Eq. 54 in the paper's coordinate lambda (singular where lambda is constant);
- `DeterminantShooting`: direct shooting of the Stroh system (loses precision at large m);
- `TabulatedRiccati`: `OuterRiccati` on a Chebyshev table of the Stroh coefficients in ln r, with a
  symmetric impedance and many base states in one solve (the fast method of the batched search).

Blow-up: once |Z| of a mode exceeds `blowup` (scaled by (1 + |P|)(1 + kappa^2) and the stiffness) that mode
is frozen and reported `ok = False` (a pole inside the shell), never as a number; the other modes
go on. The failure atlas (docs/methods.md) maps where each formulation fails and how it says so.
"""

from ._abstract import AbstractImpedanceMethod, Residual
from ._integrator import Integrator
from .determinant_shooting import DeterminantShooting
from .inner_riccati import InnerRiccati
from .lambda_riccati import LambdaRiccati
from .outer_orthonormal import OuterOrthonormal
from .outer_riccati import OuterRiccati
from .tabulated_riccati import TabulatedRiccati

__all__ = [
    "METHOD_NAMES",
    "AbstractImpedanceMethod",
    "DeterminantShooting",
    "InnerRiccati",
    "Integrator",
    "LambdaRiccati",
    "OuterOrthonormal",
    "OuterRiccati",
    "Residual",
    "TabulatedRiccati",
]

# Names used by configuration files and the CLI (`[solver] method = "outer_riccati"`).
METHOD_NAMES = {
    "outer_riccati": "OuterRiccati",
    "inner_riccati": "InnerRiccati",
    "outer_orthonormal": "OuterOrthonormal",
    "lambda_riccati": "LambdaRiccati",
    "determinant_shooting": "DeterminantShooting",
    "tabulated_riccati": "TabulatedRiccati",
}
