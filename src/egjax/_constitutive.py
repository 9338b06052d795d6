"""The constitutive layer: Omega(A, D_g) and every derivative of it (Eq. 8, 13, 40-43, 57).

This is the only module that differentiates the energy. The energy is the sum of a material's
W(A) and a dielectric's Omega_e(A, D_g) (`_energies/`); here it gives

- the stresses and field of the spherically symmetric state, tau + q I = A dOmega/dA (Eq. 8) and
  E = A^-T dOmega/dD_g (Eq. 13), by `jax.grad` (`stress_parts`);
- the moduli A*_aibk = d2 Omega/dA_ia dA_kb, Gamma*_aib = d2 Omega/dA_ia dD_gb,
  K*_ab = d2 Omega/dD_ga dD_gb by `jax.hessian`, pushed forward with the *elastic* deformation A
  (docs/conventions.md: the text under Eq. 43 writes F; with F the moduli are wrong by O(1)):

      A0_jilk = A_ja A_lb A*_aibk,  Gamma0_jik = A_ja (A^-1)_bk Gamma*_aib,
      K0_ij = (A^-1)_ai (A^-1)_bj K*_ab;

- for materials given in the principal stretches (`principal = True`, Ogden), the mechanical
  moduli at A = diag(l) by the classical principal-axis formulas of incremental elasticity
  (Ogden, Non-linear Elastic Deformations, Sec. 6.1), with W_i = dW/dl_i, W_ij = d2W/dl_i dl_j by
  autodiff of W(l1, l2, l3):

      A0_iijj = l_i l_j W_ij,
      A0_ijij = (l_i W_i - l_j W_j) l_i^2 / (l_i^2 - l_j^2)        (i != j, l_i != l_j),
      A0_ijij -> (A0_iiii - A0_iijj + l_i W_i) / 2                   (l_i = l_j),
      A0_ijji = A0_ijij - l_i W_i                                     (i != j),

  so no eigendecomposition is ever differentiated (the equibiaxial base state has repeated
  stretches, where `eigh` has NaN derivatives);
- the field constant of the consistent voltage for any dielectric: V = int E_r dr solved for c
  (a quotient when E is linear in D, Newton otherwise).

Closed forms (Eq. 57, the principal formulas for invariant-based energies) live in the tests.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._energies import AbstractDielectric, AbstractMaterial, family_invariants, invariants
from ._kinematics import growth_jacobian, stretches
from ._quadrature import TanhSinh, integrate

__all__ = [
    "invariants",
    "omega",
    "omega_elastic",
    "stress_parts",
    "hoop_stress",
    "radial_field",
    "elastic_moduli",
    "electroelastic_moduli",
    "moduli_principal",
    "principal_components",
    "components_from_tensors",
    "consistent_field_constant",
    "COMPONENTS",
]

# The components of the pushed-forward moduli that the Stroh matrix of Eq. A1-A2 uses (indices
# 1 = r, 2 = theta, 3 = phi as in the paper; 0-based in the code).
COMPONENTS = ("A1111", "A1122", "A2222", "A2233", "A1212", "A2121", "A1221", "G122", "G221", "G111", "K11", "K22")


def omega_elastic(material: AbstractMaterial, A: Float[Array, "3 3"]) -> Float[Array, ""]:
    """Mechanical energy W(A) of a scene without electric field."""
    return material.energy(A)


def omega(material: AbstractMaterial, electric: AbstractDielectric, A: Float[Array, "3 3"],
          Dg: Float[Array, " 3"]) -> Float[Array, ""]:
    """Omega(A, D_g) = W(A) + Omega_e(A, D_g) (Eq. 30, 31; the paper: W + (alpha K4 + beta K5)/2)."""
    return material.energy(A) + electric.energy(A, Dg)


# ------------------------------------------------------------------------ first derivatives
def stress_parts(material: AbstractMaterial, electric: AbstractDielectric | None, a: Float[Array, " 3"], D):
    """(tau_rr + q, tau_tt + q, E_r) at A = diag(a) and the Eulerian D (radial): the diagonal of
    A dOmega/dA (Eq. 8) and the radial component of E = A^-T dOmega/dD_g (Eq. 13).

    For a diagonal A, (A dOmega/dA^T)_ii = a_i dOmega/dA_ii and E_r = (dOmega/dD_g1)/a_1, so only
    four partial derivatives are needed: they are taken in forward mode along the diagonal family
    of `_family` (one pass of four tangents through the energy, all scalar operations)."""
    if material.principal:  # l_i dW/dl_i on principal axes
        T = a * jax.jacfwd(material.principal_energy)(a)
        if electric is None:
            return T[0], T[1], jnp.zeros_like(T[0])
        Dg = D / a
        g = jax.jacfwd(lambda z: _electric_on_family(electric, a, Dg, _diagonal(z)))(jnp.zeros(4, a.dtype))
        return T[0] + a[0] * g[0], T[1] + a[1] * g[1], g[3] / a[0]
    Dg = None if electric is None else D / a
    g = jax.jacfwd(lambda z: _on_family(material, electric, a, Dg, _diagonal(z)))(jnp.zeros(4, a.dtype))
    E = jnp.zeros_like(g[0]) if electric is None else g[3] / a[0]
    return a[0] * g[0], a[1] * g[1], E


def radial_field(material: AbstractMaterial, electric: AbstractDielectric, a: Float[Array, " 3"], D):
    """E_r = (dOmega/dD_g1)/a_1 at A = diag(a) and the Eulerian D (radial), the third output of
    `stress_parts`, as one forward-mode tangent along D_g1 (the field constant of the consistent
    voltage integrates it through the shell)."""
    Dg = D / a
    zero = jnp.zeros_like(a[0])
    if material.principal:
        f = lambda z5: _electric_on_family(electric, a, Dg, (0.0, 0.0, 0.0, 0.0, 0.0, z5, 0.0))
    else:
        f = lambda z5: _on_family(material, electric, a, Dg, (0.0, 0.0, 0.0, 0.0, 0.0, z5, 0.0))
    return jax.jvp(f, (zero,), (jnp.ones_like(zero),))[1] / a[0]


def hoop_stress(material: AbstractMaterial, electric: AbstractDielectric | None, a: Float[Array, " 3"], D):
    """tau_tt - tau_rr at A = diag(a) and the Eulerian D (radial): with `stress_parts`,
    a_2 dOmega/dA_22 - a_1 dOmega/dA_11, one directional derivative of the energy (a single
    forward-mode tangent along (-a_1, a_2) in (A_11, A_22) on the family, the other directions held
    at zero as constants, so that the traced program carries no operation on them)."""
    zero = jnp.zeros_like(a[0])
    if material.principal:
        hoop = jax.jvp(material.principal_energy, (a,), (jnp.stack([-a[0], a[1], zero]),))[1]
        if electric is None:
            return hoop
        Dg = D / a
        return hoop + jax.jvp(lambda z0, z1: _electric_on_family(electric, a, Dg, _diagonal((z0, z1, 0.0, 0.0))),
                              (zero, zero), (-a[0], a[1]))[1]
    Dg = None if electric is None else D / a
    return jax.jvp(lambda z0, z1: _on_family(material, electric, a, Dg, _diagonal((z0, z1, 0.0, 0.0))),
                   (zero, zero), (-a[0], a[1]))[1]


def _by_invariants(energy) -> bool:
    """Whether an energy is a function of the invariants (it defines `w`, not its own `energy`): then
    it is evaluated on the family with `family_invariants`, otherwise on the family's matrices."""
    base = AbstractMaterial if isinstance(energy, AbstractMaterial) else AbstractDielectric
    return type(energy).energy is base.energy


def _on_family(material: AbstractMaterial, electric: AbstractDielectric | None, a, Dg, z):
    """Omega (W without field) on the family (A, D_g)(z) of `_family` around (diag(a), Dg)."""
    if _by_invariants(material) and (electric is None or _by_invariants(electric)):
        inv = family_invariants(a, Dg, z)  # the invariants once for both parts
        W = material.w(*inv[:2])
        return W if electric is None else W + electric.w(*inv)
    W = material.w(*family_invariants(a, None, z)[:2]) if _by_invariants(material) else \
        material.energy(_family(a, None, z)[0])
    return W if electric is None else W + _electric_on_family(electric, a, Dg, z)


def _electric_on_family(electric: AbstractDielectric, a, Dg, z):
    """Omega_e on the family (A, D_g)(z) of `_family` around (diag(a), Dg)."""
    if _by_invariants(electric):
        return electric.w(*family_invariants(a, Dg, z))
    return electric.energy(*_family(a, Dg, z))


def _diagonal(z4):
    """The 7 coordinates of `_family` from the 4 of its diagonal part (A_11, A_22, A_33, D_g1), as
    a tuple with constant zeros in the off-diagonal directions (`family_invariants` then traces no
    operation on them)."""
    return (z4[0], z4[1], z4[2], 0.0, 0.0, z4[3], 0.0)


def _family(a, Dg, z):
    """A = diag(a) + z_3 E_21 + z_4 E_12 + diag(z_0, z_1, z_2) and D_g = D_g0 + z_5 e_1 + z_6 e_2,
    built entry by entry (`jnp.stack` of scalars, no matrix products), so that derivatives in z
    are elementwise operations that XLA fuses into a few loops even when vmapped over thousands of
    radii. `Dg = None`: no field (D_g is None)."""
    zero = jnp.zeros_like(a[0])
    A = jnp.stack([jnp.stack([a[0] + z[0], z[4], zero]), jnp.stack([z[3], a[1] + z[1], zero]),
                   jnp.stack([zero, zero, a[2] + z[2]])])
    if Dg is None:
        return A, None
    return A, jnp.stack([Dg[0] + z[5], Dg[1] + z[6], Dg[2] + zero])


# ----------------------------------------------------------------------- second derivatives
def elastic_moduli(material: AbstractMaterial, A: Float[Array, "3 3"], push=None) -> Float[Array, "3 3 3 3"]:
    """A0 of a purely mechanical scene (no electric unknowns), pushed forward with A (or, to show
    what the misprint below Eq. 43 would give, with the matrix `push`)."""
    H = jax.hessian(material.energy)(A)  # H[i,a,k,b]
    P = A if push is None else push
    return jnp.einsum("ja,lb,iakb->jilk", P, P, H)


def electroelastic_moduli(material: AbstractMaterial, electric: AbstractDielectric, A: Float[Array, "3 3"],
                          D: Float[Array, " 3"]):
    """(A0, Gamma0, K0) at the elastic deformation A and the Eulerian displacement D = A D_g."""
    Ainv = jnp.linalg.inv(A)
    Dg = Ainv @ D
    f = lambda a, d: omega(material, electric, a, d)
    (HAA, HAD), (_, HDD) = jax.hessian(f, argnums=(0, 1))(A, Dg)
    A0 = jnp.einsum("ja,lb,iakb->jilk", A, A, HAA)
    G0 = jnp.einsum("ja,bk,iab->jik", A, Ainv, HAD)
    K0 = jnp.einsum("ai,bj,ab->ij", Ainv, Ainv, HDD)
    return A0, G0, K0


def _hessians(material, electric, A, Dg):
    if electric is None:
        return jax.hessian(material.energy)(A), None, None
    f = lambda a, d: omega(material, electric, a, d)
    (HAA, HAD), (_, HDD) = jax.hessian(f, argnums=(0, 1))(A, Dg)
    return HAA, HAD, HDD


def moduli_principal(material: AbstractMaterial, electric: AbstractDielectric | None, a: Float[Array, " 3"], D):
    """The same push-forward for a diagonal A = diag(a) (the spherically symmetric base state).

    The Hessians are still those of Omega by `jax.hessian`; only the push-forward uses that A is
    diagonal, A0_jilk = a_j a_l A*_jilk-shaped products. Returns A0 (and Gamma0, K0 when
    `electric` is given). Not for principal-stretch materials (use `principal_components`)."""
    A = jnp.diag(a)
    Dg = None if electric is None else D / a
    HAA, HAD, HDD = _hessians(material, electric, A, Dg if Dg is not None else jnp.zeros(3))
    A0 = jnp.transpose(HAA * a[None, :, None, None] * a[None, None, None, :], (1, 0, 3, 2))
    if electric is None:
        return A0
    G0 = jnp.transpose(HAD * a[None, :, None] / a[None, None, :], (1, 0, 2))
    K0 = HDD / (a[:, None] * a[None, :])
    return A0, G0, K0


def components_from_tensors(A0, G0=None, K0=None) -> dict:
    """The `COMPONENTS` read off full moduli tensors (G0 = K0 = None: a mechanical scene)."""
    out = dict(A1111=A0[0, 0, 0, 0], A1122=A0[0, 0, 1, 1], A2222=A0[1, 1, 1, 1], A2233=A0[1, 1, 2, 2],
               A1212=A0[0, 1, 0, 1], A2121=A0[1, 0, 1, 0], A1221=A0[0, 1, 1, 0])
    if G0 is not None:
        out.update(G122=G0[0, 1, 1], G221=G0[1, 1, 0], G111=G0[0, 0, 0], K11=K0[0, 0], K22=K0[1, 1])
    return out


# the 7 directions of (A, D_g) the Stroh matrix needs: A_00, A_11, A_22, A_10, A_01, D_g0, D_g1
_DIRS = ((0, 0), (1, 1), (2, 2), (1, 0), (0, 1))


# The entries of the restricted Hessian that the components use (`_components_of_hessian`); the
# others vanish at the spherically symmetric state or are not needed.
_PAIRS = ((0, 0), (0, 1), (1, 1), (1, 2), (3, 3), (4, 4), (3, 4), (3, 6), (1, 5), (0, 5), (5, 5), (6, 6))


def _restricted_hessian(f, n, dtype=jnp.float64):
    """Hessian of f(z), an energy on the family A = diag(a) + sum z_k E_k, D_g = D_g0 + z_5 e_0 +
    z_6 e_1 (`_family`, `_on_family`; n = 5 without field), at z = 0, by automatic
    differentiation of the energy.

    Only the entries the Stroh matrix needs (`_PAIRS`) are formed, each as the second directional
    derivative u^T H v = d/ds d/dt f(z + s v + t u) by forward over forward mode, all of them in one
    vmapped pass (the primal energy once, the tangents batched): the same numbers as `jax.hessian`
    (a test checks it), in a form that XLA compiles to a few fused elementwise loops when vmapped
    over thousands of radii, where forward over reverse mode is an order of magnitude slower and
    `jax.jacfwd(jax.jacfwd(.))` compiles one loop per entry (benchmarks/README.md)."""
    pairs = [(i, j) for i, j in _PAIRS if i < n and j < n]
    U = np.zeros((len(pairs), 7))
    V = np.zeros((len(pairs), 7))
    for k, (i, j) in enumerate(pairs):
        U[k, i] = V[k, j] = 1.0
    z0 = jnp.zeros(7, dtype)

    def second(u, v):
        return jax.jvp(lambda z: jax.jvp(f, (z,), (u,))[1], (z0,), (v,))[1]

    h = jax.vmap(second)(jnp.asarray(U, dtype), jnp.asarray(V, dtype))
    H = jnp.zeros((7, 7), h.dtype).at[tuple(np.asarray(pairs).T)].set(h)
    return H + jnp.triu(H, 1).T


def _components_of_hessian(H, a, electric: bool) -> dict:
    a0, a1, a2 = a[0], a[1], a[2]
    out = dict(
        A1111=H[0, 0] * a0 * a0,  # HAA[0,0,0,0] a_0^2
        A1122=H[0, 1] * a0 * a1,  # HAA[0,0,1,1] a_0 a_1
        A2222=H[1, 1] * a1 * a1,
        A2233=H[1, 2] * a1 * a2,
        A1212=H[3, 3] * a0 * a0,  # A0[0,1,0,1] = HAA[1,0,1,0] a_0^2
        A2121=H[4, 4] * a1 * a1,  # A0[1,0,1,0] = HAA[0,1,0,1] a_1^2
        A1221=H[3, 4] * a0 * a1,  # A0[0,1,1,0] = HAA[1,0,0,1] a_0 a_1
    )
    if electric:
        out.update(
            G122=H[3, 6] * a0 / a1,  # G0[0,1,1] = HAD[1,0,1] a_0/a_1
            G221=H[1, 5] * a1 / a0,  # G0[1,1,0] = HAD[1,1,0] a_1/a_0
            G111=H[0, 5],  # G0[0,0,0] = HAD[0,0,0]
            K11=H[5, 5] / (a0 * a0),
            K22=H[6, 6] / (a1 * a1),
        )
    return out


def _principal_axis_moduli(material: AbstractMaterial, l: Float[Array, " 3"]) -> dict:
    """The mechanical `COMPONENTS` of a principal-stretch material at A = diag(l) (formulas above)."""
    W1 = jax.jacfwd(material.principal_energy)(l)
    W2 = jax.jacfwd(jax.jacfwd(material.principal_energy))(l)
    lW = l * W1

    def shear(i, j):  # A0_ijij, with the equal-stretch limit; a where that keeps gradients finite
        d = l[i] ** 2 - l[j] ** 2
        close = jnp.abs(d) <= 1e-7 * l[i] ** 2
        limit = 0.5 * (l[i] ** 2 * W2[i, i] - l[i] * l[j] * W2[i, j] + lW[i])
        return jnp.where(close, limit, (lW[i] - lW[j]) * l[i] ** 2 / jnp.where(close, 1.0, d))

    A1212 = shear(0, 1)
    return dict(A1111=l[0] ** 2 * W2[0, 0], A1122=l[0] * l[1] * W2[0, 1], A2222=l[1] ** 2 * W2[1, 1],
                A2233=l[1] * l[2] * W2[1, 2], A1212=A1212, A2121=shear(1, 0), A1221=A1212 - lW[0])


def principal_components(material: AbstractMaterial, electric: AbstractDielectric | None, a: Float[Array, " 3"],
                         D) -> dict:
    """`COMPONENTS` at A = diag(a) and the displacement D (radial) the convention chose.

    The Stroh matrix needs second derivatives of Omega(A, D_g) in seven directions only: the
    diagonal entries A_11, A_22, A_33, the shear entries A_12, A_21 and D_g1, D_g2. So the Hessian
    is taken of Omega restricted to that 7-dimensional family at z = 0 (a 7 x 7 Hessian instead of
    12 x 12, 5 x 5 without field; it is the solver's hot path), and pushed forward as in
    `moduli_principal`. Equal to the full tensors' components (tested). For a principal-stretch
    material the mechanical part comes from the principal-axis formulas and only the dielectric
    is differentiated on the family."""
    n = 5 if electric is None else 7
    Dg = None if electric is None else D / a
    if not material.principal:
        H = _restricted_hessian(lambda z: _on_family(material, electric, a, Dg, z), n, a.dtype)
        return _components_of_hessian(H, a, electric is not None)
    out = _principal_axis_moduli(material, a)
    if electric is not None:
        el = _components_of_hessian(_restricted_hessian(lambda z: _electric_on_family(electric, a, Dg, z), n, a.dtype),
                                    a, True)
        out = {k: out.get(k, 0.0) + v for k, v in el.items()}
    return out


# ---------------------------------------------------------------------- the consistent voltage
def consistent_field_constant(scene, lam_i, gamma, eta, rule=None):
    """c in D_r = c/r^2 such that the potential difference int_{r_i}^{r_o} E_r dr (the constitutive
    field, Eq. 13) equals the scene's V (Eq. 31: V = Vbar (Ro - 1) in units of R_i). With E linear in
    D this is V / int e dr, e = E_r(c = 1); otherwise Newton from that quotient (the derivative by
    forward-mode autodiff), 30 steps at most."""
    if scene.electric is None:
        return jnp.zeros_like(lam_i)
    Jg = growth_jacobian(gamma, eta)
    V = scene.V * (scene.Ro - 1.0)

    def potential(c):
        if rule is not None and not isinstance(rule, TanhSinh):  # the rule's radii (`_quadrature.Lobatto`)
            R, w = rule.shell(scene.Ro, lam_i, Jg)

            def e_r(Rk):  # E_r r (dr = r d ln r)
                r, lam = stretches(Rk, lam_i, Jg)
                a = lam / eta
                return radial_field(scene.material, scene.electric, jnp.stack([a**-2, a, a]),
                                    jnp.stack([c / r**2, 0.0 * r, 0.0 * r])) * r

            return jnp.sum(w * jax.vmap(e_r)(R))

        def e_dr(t):  # E_r dr/dt
            def one(Rk):
                r, lam = stretches(Rk, lam_i, Jg)
                a = lam / eta
                return radial_field(scene.material, scene.electric, jnp.stack([a**-2, a, a]),
                                    jnp.stack([c / r**2, 0.0 * r, 0.0 * r])) * r * Jg / lam**3

            return jax.vmap(one)(jnp.exp(t))

        return integrate(e_dr, jnp.log(scene.Ro))

    if type(scene.electric).linear:
        return V / potential(jnp.ones_like(lam_i))
    slope0 = jax.jvp(potential, (jnp.zeros_like(lam_i),), (jnp.ones_like(lam_i),))[1]
    c0 = V / slope0

    def step(_, c):
        g, dg = jax.jvp(potential, (c,), (jnp.ones_like(c),))
        return c - (g - V) / dg

    return jax.lax.fori_loop(0, 30, step, c0)
