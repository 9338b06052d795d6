"""Energies as objects: the elastic part W(A) and the electric part of Omega(A, D_g) (Eq. 30).

Omega(A, D_g) = W(A) + Omega_e(A, D_g), dimensionless by the ground-state shear modulus mu (and
eps for the electric part, Eq. 31). A user writes only the energy; every derivative (stress,
field, moduli) is taken in `_constitutive.py`.

Materials (incompressible, det A = 1, normalised so that the ground-state shear modulus is 1):

- `AbstractMaterial`: override `energy(A)`, or `w(I1, I2)` (isotropic, I3 = 1), or
  `strain_energy(I1)`; optionally `locking_fraction(I1)` (1 = locked).
- `NeoHookean`: W = (I1 - 3)/2.
- `Gent(Jm)`: W = -(J_m/2) ln(1 - (I1 - 3)/J_m).
- `MooneyRivlin(c2)`: W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2, 0 <= c2 < 1.
- `GentGent(Jm, c2)`: W = -(1 - c2)(J_m/2) ln(1 - (I1 - 3)/J_m) + (c2/2)... with the I2 term
  3 c2/2 ln(I2/3) (Pucci-Saccomandi), ground-state shear modulus 1.
- `Ogden(mu, alpha)`: W = sum_p mu_p/alpha_p (l1^a_p + l2^a_p + l3^a_p - 3) with
  sum_p mu_p alpha_p = 2. It is given in the principal stretches (`principal = True`): the
  constitutive layer differentiates W(l1, l2, l3) by autodiff and builds the shear moduli by the
  classical principal-axis formulas with their equal-stretch limit; no eigendecomposition is
  ever differentiated.
- `energy_from_function(f, **params)`: a user's plain function f(I1, I2, **params).

Electric parts (`AbstractDielectric`: override `energy(A, Dg)` or `w(I1, I2, K4, K5, K6)`):

- `Electric(alpha, beta)`: (alpha K4 + beta K5)/2, the paper's coupling.
- `ElectricK6(alpha, beta, gamma6)`: (alpha K4 + beta K5 + gamma6 K6)/2, K6 = (c_a^2 D_g).D_g.
- `SaturatingDielectric(beta, d_sat)`: (beta/2) K5 (1 + K5/(2 d_sat^2)): the field grows faster
  than linearly with D (the polarisation saturates); beta K5/2 in the small-field limit.

K4 = D_g.D_g, K5 = (c_a D_g).D_g, K6 = (c_a^2 D_g).D_g with c_a = A^T A (Eq. 10).

One file per family: `_abstract.py` (the two abstract energies, the invariants), `neo_hookean.py`,
`gent.py` (Gent, Gent-Gent), `mooney_rivlin.py`, `ogden.py`, `user.py` (`energy_from_function`),
`dielectrics.py`; `_registry.py` registers each built-in energy once (`MATERIALS`, `DIELECTRICS`:
its name, parameters, defaults, ranges, label), and everything that names an energy - `make_scene`,
the command line, sweep configs, derivative labels, result records, the docs - reads it there.
"""

from ._abstract import AbstractDielectric, AbstractMaterial, family_invariants, invariants
from ._registry import (
    DIELECTRICS,
    MATERIALS,
    ChoiceError,
    Energy,
    Parameter,
    check_choice,
    describe,
    energy_of,
    keys_taken,
    parameters_of,
    record,
)
from .dielectrics import Electric, ElectricK6, SaturatingDielectric
from .gent import Gent, GentGent
from .mooney_rivlin import MooneyRivlin
from .neo_hookean import NeoHookean
from .ogden import Ogden
from .user import FunctionMaterial, energy_from_function

__all__ = [
    "AbstractMaterial",
    "NeoHookean",
    "Gent",
    "MooneyRivlin",
    "GentGent",
    "Ogden",
    "FunctionMaterial",
    "energy_from_function",
    "AbstractDielectric",
    "Electric",
    "ElectricK6",
    "SaturatingDielectric",
    "invariants",
    "family_invariants",
    "MATERIALS",
    "DIELECTRICS",
    "ChoiceError",
    "Energy",
    "Parameter",
    "check_choice",
    "describe",
    "keys_taken",
    "energy_of",
    "parameters_of",
    "record",
]
