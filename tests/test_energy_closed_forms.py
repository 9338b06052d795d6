"""Every built-in energy against its own closed form, at loaded states.

The reductions (Mooney-Rivlin c2 = 0 = neo-Hookean, Gent-Gent c2 = 0 = Gent, the saturating
dielectric's small-field limit) leave the parts of an energy that vanish there untested. Here the
stress, the field and the moduli of each material and dielectric are typed from the energy's
documented definition (docs/energies.md), derived by hand below, and compared with what egjax
derives by autodiff, at large stretch (a = 1.8), large D (|D| comparable to d_sat) and
parameters away from the values where terms vanish (c2 = 0.5, J_m = 8, gamma6 = 0.3, ...).

Notation: A the elastic deformation (det A = 1), b = A A^T, I1 = tr b, I2 = (I1^2 - tr b^2)/2,
B = I1 b - b^2; D the Eulerian displacement, D_g = A^-1 D; K4 = D_g.D_g = D.b^-1 D,
K5 = (c_a D_g).D_g = D.D, K6 = (c_a^2 D_g).D_g = D.b D (Eq. 10). W_1 = dW/dI1 etc.

**Materials W(I1, I2).** Stress (Eq. 8) tau + q I = A dW/dA^T = 2 W_1 b + 2 W_2 B. The
pushed-forward moduli A0_jilk = A_ja A_lb d2W/dA_ia dA_kb follow from dI1/dA_ia = 2 A_ia,
dI2/dA_ia = 2 (I1 A - A c_a)_ia and their second derivatives:

    A0_jilk = 2 W_1 d_ik b_jl + 4 W_11 b_ij b_kl + 4 W_12 (b_ij B_kl + B_ij b_kl) + 4 W_22 B_ij B_kl
              + 2 W_2 (2 b_ij b_kl + I1 d_ik b_jl - d_ik (b^2)_jl - b_jk b_il - b_ik b_jl).

At A = I (b = I, I1 = I2 = 3) A0_1212 = 2 (W_1 + W_2): the ground-state shear modulus, 1 for
every built-in material and every parameter value (docs/energies.md: energies per unit
ground-state shear modulus). On the equibiaxial state b = diag(a^-4, a^2, a^2) the hoop stress is
tau_tt - tau_rr = 2 W_1 (a^2 - a^-4) + 2 W_2 (a^4 - a^-2).

**Dielectrics Omega_e = phi(K4, K5, K6).** With phi_n = dphi/dK_n, the pushed first derivatives
are, in the A slot (A_ja dK/dA_ia at fixed D_g), P4 = 0, P5 = 2 D D, P6 = 2 (D bD + bD D), and in
the D slot ((A^-1)_bk dK/dD_gb), Q4 = 2 b^-1 D, Q5 = 2 D, Q6 = 2 b D. Hence the field (Eq. 13)
E = A^-T dOmega/dD_g = sum_n phi_n Q_n and the electric stress sum_n phi_n P_n. The pushed second
derivatives are

    A0_jilk: K5: 2 d_ik D_j D_l;
             K6: 2 (b_jl D_i D_k + b_jk D_i D_l + d_ik (bD)_j D_l + d_ik D_j (bD)_l + b_il D_j D_k
                    + b_ik D_j D_l);
    Gamma0_jik: K5: 2 (d_ik D_j + d_jk D_i);  K6: 2 (b_jk D_i + d_ik (bD)_j + b_ik D_j + d_jk (bD)_i);
    K0_ij: K4: 2 b^-1;  K5: 2 I;  K6: 2 b,

plus phi_mn P_m P_n, P_m Q_n and Q_m Q_n for an energy not linear in the K's. For the three
dielectrics: Electric(alpha, beta) phi4 = alpha/2, phi5 = beta/2; ElectricK6 adds phi6 = gamma6/2;
SaturatingDielectric(beta, d) phi = beta K5/2 + beta K5^2/(4 d^2), so phi5 = beta (1 + K5/d^2)/2,
phi55 = beta/(2 d^2) and E = beta (1 + |D|^2/d^2) D: at |D| = d the field is twice the linear one.

For Ogden (given in the principal stretches) the moduli are the principal-axis formulas of
test_energies.py with W_i = sum_p mu_p l_i^(alpha_p - 1), W_ij = d_ij sum_p mu_p (alpha_p - 1)
l_i^(alpha_p - 2), the stress l_i W_i, so the hoop stress sum_p mu_p (a^alpha_p - a^(-2 alpha_p)).
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate as si
import scipy.optimize as so
from helpers import principal_closed_form

import egjax

d3 = np.eye(3)
# egjax's public functions, compiled once per energy structure (eager evaluation of the Hessians
# and quadratures dispatches thousands of small operations)
elastic_moduli = eqx.filter_jit(egjax.elastic_moduli)
electroelastic_moduli = eqx.filter_jit(egjax.electroelastic_moduli)
principal_components = eqx.filter_jit(egjax.principal_components)
profile = eqx.filter_jit(egjax.profile)
pressure_voltage = eqx.filter_jit(egjax.pressure_voltage)
base_state_at = eqx.filter_jit(egjax.base_state_at)
base_state_for_stretch = eqx.filter_jit(egjax.base_state_for_stretch)


# ------------------------------------------------------------------------- the closed forms
def material_derivatives(name, p, I1, I2):
    """(W_1, W_2, W_11, W_12, W_22) typed from the documented energies."""
    if name == "neo-hookean":  # (I1 - 3)/2
        return 0.5, 0.0, 0.0, 0.0, 0.0
    if name == "gent":  # -(Jm/2) ln(1 - (I1 - 3)/Jm)
        x = 1 - (I1 - 3) / p["Jm"]
        return 0.5 / x, 0.0, 0.5 / (p["Jm"] * x**2), 0.0, 0.0
    if name == "mooney-rivlin":  # ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2
        return 0.5 * (1 - p["c2"]), 0.5 * p["c2"], 0.0, 0.0, 0.0
    if name == "gent-gent":  # -(1 - c2)(Jm/2) ln(1 - (I1 - 3)/Jm) + (3 c2/2) ln(I2/3)
        x = 1 - (I1 - 3) / p["Jm"]
        c2 = p["c2"]
        return 0.5 * (1 - c2) / x, 1.5 * c2 / I2, 0.5 * (1 - c2) / (p["Jm"] * x**2), 0.0, -1.5 * c2 / I2**2
    if name == "user":  # (I1 - 3)/2 + k (I1 - 3)(I2 - 3) + q (I2 - 3)^2
        k, q = p["k"], p["q"]
        return 0.5 + k * (I2 - 3), k * (I1 - 3) + 2 * q * (I2 - 3), 0.0, k, 2 * q
    raise KeyError(name)


def user_energy(I1, I2, k, q):
    return 0.5 * (I1 - 3.0) + k * (I1 - 3.0) * (I2 - 3.0) + q * (I2 - 3.0) ** 2


MATERIALS = {
    "neo-hookean": ({}, lambda p: egjax.NeoHookean()),
    "gent": ({"Jm": 8.0}, lambda p: egjax.Gent(p["Jm"])),
    "mooney-rivlin": ({"c2": 0.5}, lambda p: egjax.MooneyRivlin(p["c2"])),
    "gent-gent": ({"Jm": 8.0, "c2": 0.5}, lambda p: egjax.GentGent(p["Jm"], p["c2"])),
    "user": ({"k": 0.07, "q": 0.02}, lambda p: egjax.energy_from_function(user_energy, **p)),
}


def material_tensor(name, p, A):
    """The mechanical A0_jilk and tau + q I (formulas of the module docstring)."""
    b = A @ A.T
    I1 = np.trace(b)
    I2 = 0.5 * (I1**2 - np.trace(b @ b))
    B = I1 * b - b @ b
    W1, W2, W11, W12, W22 = material_derivatives(name, p, I1, I2)
    e = np.einsum
    A0 = (2 * W1 * e("ik,jl->jilk", d3, b) + 4 * W11 * e("ij,kl->jilk", b, b)
          + 4 * W12 * (e("ij,kl->jilk", b, B) + e("ij,kl->jilk", B, b)) + 4 * W22 * e("ij,kl->jilk", B, B)
          + 2 * W2 * (2 * e("ij,kl->jilk", b, b) + I1 * e("ik,jl->jilk", d3, b) - e("ik,jl->jilk", d3, b @ b)
                      - e("jk,il->jilk", b, b) - e("ik,jl->jilk", b, b)))
    return A0, 2 * W1 * b + 2 * W2 * B


def phi_derivatives(name, p, K5):
    """(phi4, phi5, phi6, phi55) of the documented dielectrics (the other second derivatives are 0)."""
    if name == "paper":
        return p["alpha"] / 2, p["beta"] / 2, 0.0, 0.0
    if name == "k6":
        return p["alpha"] / 2, p["beta"] / 2, p["gamma6"] / 2, 0.0
    if name == "saturating":
        return 0.0, p["beta"] * (1 + K5 / p["d_sat"] ** 2) / 2, 0.0, p["beta"] / (2 * p["d_sat"] ** 2)
    raise KeyError(name)


DIELECTRICS = {
    "paper": ({"alpha": 0.3, "beta": 0.6}, lambda p: egjax.Electric(p["alpha"], p["beta"])),
    "k6": ({"alpha": 0.3, "beta": 0.6, "gamma6": 0.3}, lambda p: egjax.ElectricK6(p["alpha"], p["beta"], p["gamma6"])),
    "saturating": ({"beta": 0.6, "d_sat": 1.1}, lambda p: egjax.SaturatingDielectric(p["beta"], p["d_sat"])),
}


def dielectric_tensors(name, p, A, D):
    """Electric parts of (A0, Gamma0, K0), the field E and the electric stress (module docstring)."""
    b = A @ A.T
    binv = np.linalg.inv(b)
    bD = b @ D
    f4, f5, f6, f55 = phi_derivatives(name, p, D @ D)
    e = np.einsum
    A0 = (f5 * 2 * e("ik,j,l->jilk", d3, D, D)
          + f6 * 2 * (e("jl,i,k->jilk", b, D, D) + e("jk,i,l->jilk", b, D, D) + e("ik,j,l->jilk", d3, bD, D)
                      + e("ik,j,l->jilk", d3, D, bD) + e("il,j,k->jilk", b, D, D) + e("ik,j,l->jilk", b, D, D)))
    G0 = (f5 * 2 * (e("ik,j->jik", d3, D) + e("jk,i->jik", d3, D))
          + f6 * 2 * (e("jk,i->jik", b, D) + e("ik,j->jik", d3, bD) + e("ik,j->jik", b, D) + e("jk,i->jik", d3, bD)))
    K0 = f4 * 2 * binv + f5 * 2 * d3 + f6 * 2 * b
    P5, Q5 = 2 * np.outer(D, D), 2 * D
    A0 = A0 + f55 * e("ij,kl->jilk", P5, P5)
    G0 = G0 + f55 * e("ij,k->jik", P5, Q5)
    K0 = K0 + f55 * np.outer(Q5, Q5)
    E = f4 * 2 * binv @ D + f5 * 2 * D + f6 * 2 * bD
    T = f5 * P5 + f6 * 2 * (np.outer(D, bD) + np.outer(bD, D))
    return A0, G0, K0, E, T


def rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    return q * np.sign(np.diag(r))


def loaded_A(seed):
    """A general (non-symmetric) deformation with principal stretches 1.8, 0.95, 1/(1.8 x 0.95)."""
    return rotation(seed) @ np.diag([1.8, 0.95, 1 / (1.8 * 0.95)]) @ rotation(seed + 1)


def close(got, want, tol=1e-11):
    got, want = np.asarray(got), np.asarray(want)
    scale = max(1.0, float(np.max(np.abs(want))))
    assert np.max(np.abs(got - want)) <= tol * scale, (np.max(np.abs(got - want)), scale)


# ----------------------------------------------------------------------------- the moduli
@pytest.mark.parametrize("name", list(MATERIALS))
def test_material_moduli_at_a_general_loaded_state(name):
    p, make = MATERIALS[name]
    for seed in (1, 7):
        A = loaded_A(seed)
        want, _ = material_tensor(name, p, A)
        close(elastic_moduli(make(p), jnp.asarray(A)), want)


@pytest.mark.parametrize("diel", list(DIELECTRICS))
def test_electroelastic_moduli_at_a_general_loaded_state(diel):
    """Gent-Gent (both invariants) with each dielectric, |D| = 1.4 (K5/d_sat^2 = 1.6 for the
    saturating dielectric: its cubic term dominates)."""
    name = "gent-gent"
    p, make = MATERIALS[name]
    q, dmake = DIELECTRICS[diel]
    A = loaded_A(3)
    D = 1.4 * np.array([0.6, -0.64, 0.48])
    A0m, _ = material_tensor(name, p, A)
    A0e, G0, K0, _, _ = dielectric_tensors(diel, q, A, D)
    got = electroelastic_moduli(make(p), dmake(q), jnp.asarray(A), jnp.asarray(D))
    close(got[0], A0m + A0e)
    close(got[1], G0)
    close(got[2], K0)


def ogden_components(mu, al, l):
    """The Stroh components of an Ogden material at stretches l (principal-axis formulas)."""
    W1 = np.array([np.sum(mu * li ** (al - 1)) for li in l])
    W2 = np.diag([np.sum(mu * (al - 1) * li ** (al - 2)) for li in l])
    return principal_closed_form(W1, W2, l)


# the component names of the Stroh matrix (1 = r, 2 = theta, 3 = phi) and their tensor entries
ENTRIES = dict(A1111=(0, 0, 0, 0), A1122=(0, 0, 1, 1), A2222=(1, 1, 1, 1), A2233=(1, 1, 2, 2), A1212=(0, 1, 0, 1),
               A2121=(1, 0, 1, 0), A1221=(0, 1, 1, 0))
OGDEN = (np.array([1.2, 0.4, -0.05]), np.array([1.6, 3.0, -2.0]))


def _ogden():
    mu, al = OGDEN
    mu = mu * 2 / np.sum(mu * al)  # sum mu alpha = 2
    return mu, al


@pytest.mark.parametrize("name,diel", [(name, None) for name in [*MATERIALS, "ogden"]]
                         + [("ogden", diel) for diel in DIELECTRICS] + [("mooney-rivlin", "saturating")])
def test_stroh_components_on_principal_axes(name, diel):
    """`principal_components` (the solver's seven-direction Hessian) at A = diag(l) with three
    different stretches and a radial D = 1.3: every material alone, every dielectric with Ogden
    (whose mechanical part comes from the principal-axis formulas, the electric one from the
    Hessian) and the saturating one with an invariant-based material."""
    l = np.array([1.8, 0.95, 1 / (1.8 * 0.95)])
    A, D = np.diag(l), np.array([1.3, 0.0, 0.0])
    if name == "ogden":
        mu, al = _ogden()
        mat, want = egjax.Ogden(mu, al), ogden_components(mu, al, l)
    else:
        p, make = MATERIALS[name]
        mat = make(p)
        A0, _ = material_tensor(name, p, A)
        want = {k: A0[ix] for k, ix in ENTRIES.items()}
    el = None
    if diel is not None:
        q, dmake = DIELECTRICS[diel]
        el = dmake(q)
        A0e, G0, K0, _, _ = dielectric_tensors(diel, q, A, D)
        want = {k: v + A0e[ENTRIES[k]] for k, v in want.items()}
        want.update(G122=G0[0, 1, 1], G221=G0[1, 1, 0], G111=G0[0, 0, 0], K11=K0[0, 0], K22=K0[1, 1])
    got = principal_components(mat, el, jnp.asarray(l), None if el is None else jnp.asarray(D))
    for k, v in want.items():
        assert abs(float(got[k]) - v) <= 1e-11 * max(1.0, abs(v)), (k, float(got[k]), v)


# the parameter values at which each material is checked to have ground-state shear modulus 1
GROUND = {
    "neo-hookean": [{}],
    "gent": [{"Jm": J} for J in (0.3, 2.0, 97.0)],
    "mooney-rivlin": [{"c2": c} for c in (0.0, 0.3, 0.5, 0.9)],
    "gent-gent": [{"Jm": J, "c2": c} for J in (0.5, 20.0) for c in (0.2, 0.5, 0.9)],
}


def test_the_ground_state_shear_modulus_is_one_for_every_parameter_value():
    """A0_1212 = A0_2121 = 2 (W_1 + W_2) = 1 at A = I for every built-in material (docs/energies.md);
    for Gent-Gent (1 - c2) + 3 c2 / I2 = 1 at I2 = 3, whatever c2, and Ogden sum mu_p alpha_p / 2 = 1."""
    ones = jnp.ones(3)
    for name, params in GROUND.items():
        for p in params:
            mat = MATERIALS[name][1](p)
            comp = principal_components(mat, None, ones, None)
            assert abs(float(comp["A1212"]) - 1.0) < 1e-13 and abs(float(comp["A2121"]) - 1.0) < 1e-13, (name, p)
            W1, W2, *_ = material_derivatives(name, p, 3.0, 3.0)
            assert abs(2 * (W1 + W2) - 1.0) < 1e-15  # the closed form agrees with the documented normalisation
            A0 = np.asarray(elastic_moduli(mat, jnp.eye(3)))
            assert abs(A0[0, 1, 0, 1] - 1.0) < 1e-13 and abs(A0[1, 2, 1, 2] - 1.0) < 1e-13, (name, p)
    for mu, al in (_ogden(), (np.array([0.5, 0.5]), np.array([1.0, 3.0])), (np.array([-1.0]), np.array([-2.0]))):
        comp = principal_components(egjax.Ogden(mu, al), None, ones, None)
        assert abs(float(comp["A1212"]) - 1.0) < 1e-13, (mu, al)


# ------------------------------------------------------------------- the stress and the field
RO, GAMMA, ETA, LAM_I = 1.6, 2.2, 1.15, 2.0


def _radii(lam_i):
    Jg = GAMMA * ETA**2
    return lam_i, np.cbrt(lam_i**3 + Jg * (RO**3 - 1)), Jg


def _a_of_r(r, lam_i):
    ri, _, Jg = _radii(lam_i)
    R = np.cbrt(1 + (r**3 - ri**3) / Jg)
    return r / R / ETA


def mech_hoop(name, p, a):
    if name == "ogden":
        mu, al = _ogden()
        return float(np.sum(mu * (a**al - a ** (-2 * al))))
    I1, I2 = a**-4 + 2 * a**2, 2 * a**-2 + a**4
    W1, W2, *_ = material_derivatives(name, p, I1, I2)
    return 2 * W1 * (a**2 - a**-4) + 2 * W2 * (a**4 - a**-2)


def electric_hoop(diel, q, a, Dr):
    """tau_tt - tau_rr of the dielectric for a radial D at b = diag(a^-4, a^2, a^2): the electric
    stress phi5 P5 + phi6 P6 has the rr component (2 phi5 + 4 phi6 a^-4) D_r^2 and no tt part."""
    _, f5, f6, _ = phi_derivatives(diel, q, Dr * Dr)
    return -(2 * f5 + 4 * f6 * a**-4) * Dr * Dr


def field_r(diel, q, a, Dr):
    """E_r = (2 phi4 b^-1_rr + 2 phi5 + 2 phi6 b_rr) D_r for a radial D."""
    f4, f5, f6, _ = phi_derivatives(diel, q, Dr * Dr)
    return (2 * f4 * a**4 + 2 * f5 + 2 * f6 * a**-4) * Dr


def test_the_radial_forms_are_the_tensor_forms():
    """`field_r` and `electric_hoop` (used in the integrals below) are the radial components of
    the tensor closed forms."""
    for diel, (q, _) in DIELECTRICS.items():
        for a, Dr in ((1.7, 0.4), (0.8, 1.6)):
            _, _, _, E, T = dielectric_tensors(diel, q, np.diag([a**-2, a, a]), np.array([Dr, 0.0, 0.0]))
            assert abs(field_r(diel, q, a, Dr) - E[0]) < 1e-14 * max(1, abs(E[0]))
            assert abs(electric_hoop(diel, q, a, Dr) - (T[1, 1] - T[0, 0])) < 1e-14 * max(1, abs(T[0, 0]))


def closed_form_c(diel, q, V, lam_i):
    """c in D_r = c/r^2 with V (Ro - 1) = int_{r_i}^{r_o} E_r dr (the consistent voltage, Eq. 31),
    by quad and brentq on the closed-form field."""
    ri, ro, _ = _radii(lam_i)

    def volts(c):
        return si.quad(lambda r: field_r(diel, q, _a_of_r(r, lam_i), c / r**2), ri, ro, epsabs=1e-14,
                       epsrel=1e-13)[0] - V * (RO - 1)

    return so.brentq(volts, 0.0, 50.0, xtol=1e-15, rtol=1e-15)


def closed_form_pressure(name, p, diel, q, c, lam_i):
    """Eq. 27: P = int 2 (tau_tt - tau_rr) dr/r with the closed-form stresses."""
    ri, ro, _ = _radii(lam_i)

    def f(r):
        a = _a_of_r(r, lam_i)
        h = mech_hoop(name, p, a) + (0.0 if diel is None else electric_hoop(diel, q, a, c / r**2))
        return 2 * h / r

    return si.quad(f, ri, ro, epsabs=1e-14, epsrel=1e-13)[0]


def _material(name):
    if name == "ogden":
        mu, al = _ogden()
        return {}, egjax.Ogden(mu, al)
    p, make = MATERIALS[name]
    return p, make(p)


@pytest.mark.parametrize("name", [*MATERIALS, "ogden"])
def test_hoop_stress_of_every_material_on_a_grown_shell(name):
    """The profile of a state at lambda_i = 2 (inner elastic stretch a = 1.74, strongly
    stretched; Gent's J_m = 8 is then 39 % of the way to locking) against the closed-form hoop
    stress at each radius, and the pressure that holds it (Eq. 27) against SciPy quad."""
    p, mat = _material(name)
    sc = egjax.Scene(Ro=RO, P=0.0, V=0.0, Gv=0.5, material=mat)
    ri, ro, _ = _radii(LAM_I)
    st = egjax.BaseState(lam_i=jnp.asarray(LAM_I), lam_o=jnp.asarray(ro / RO), gamma=jnp.asarray(GAMMA),
                         eta=jnp.asarray(ETA), c=jnp.asarray(0.0), locking=jnp.asarray(0.0),
                         result=jnp.asarray(0, jnp.int32))
    prof = profile(sc, st, 9)
    hoop = np.asarray(prof["tau_tt"]) - np.asarray(prof["tau_rr"])
    want = np.array([mech_hoop(name, p, a) for a in np.asarray(prof["a"])])
    np.testing.assert_allclose(hoop, want, rtol=1e-11, atol=1e-12)
    assert np.all(np.abs(want) > 0.3)  # a loaded state, not one where the terms vanish
    P = float(pressure_voltage(sc, jnp.asarray(LAM_I), GAMMA, ETA))
    ref = closed_form_pressure(name, p, None, None, 0.0, LAM_I)
    assert abs(P - ref) <= 1e-10 * abs(ref), (P, ref)


@pytest.mark.parametrize("diel", list(DIELECTRICS))
def test_field_and_electric_stress_of_every_dielectric(diel):
    """Consistent convention at Vbar = 1.1: D_r = c/r^2 runs from 0.72 to 1.18 d_sat through the
    shell for the saturating dielectric (the cubic term of its field law is 0.5 - 1.4 times the
    linear one). egjax's field constant and pressure (Eq. 27, 31: V (Ro - 1) = int E_r dr with
    E = A^-T dOmega/dD_g) against the closed-form field and stress, integrated by SciPy; a factor
    slip in the saturation term moves c by per cents."""
    name = "gent-gent"
    p, mat = _material(name)
    q, dmake = DIELECTRICS[diel]
    V = 1.1
    sc = egjax.Scene(Ro=RO, P=0.0, V=V, Gv=0.5, material=mat, electric=dmake(q))
    c = closed_form_c(diel, q, V, LAM_I)
    P_ref = closed_form_pressure(name, p, diel, q, c, LAM_I)
    P = float(pressure_voltage(sc, jnp.asarray(LAM_I), GAMMA, ETA))
    assert abs(P - P_ref) <= 1e-10 * abs(P_ref), (P, P_ref)
    if diel == "saturating":  # E not linear in D: egjax's field constant is a root (Newton) itself
        sc_P = egjax.Scene(Ro=RO, P=P_ref, V=V, Gv=0.5, material=mat, electric=dmake(q))
        st = base_state_at(sc_P, GAMMA, ETA, LAM_I * 1.001)  # the state egjax solves at that pressure
        assert egjax.status_name(st.result) == "ok"
        assert abs(float(st.lam_i) - LAM_I) < 1e-10
        assert abs(float(st.c) - c) <= 1e-10 * c, (float(st.c), c)
        ri, ro, _ = _radii(LAM_I)
        d = q["d_sat"]
        assert c / ro**2 < d < c / ri**2  # D = d_sat inside the shell: the saturating regime
        # the closed-form field at |D| = d_sat is twice the linear one (E = beta (1 + D^2/d^2) D)
        assert abs(field_r(diel, q, 1.0, d) - 2 * q["beta"] * d) < 1e-14


def test_the_voltage_that_holds_a_prescribed_stretch_for_every_dielectric():
    """`base_state_for_stretch` (`egjax base --lambda-i`): the Vbar that holds lambda_i = 2 at
    Pbar = 0.5 must satisfy the closed-form equilibrium - its field constant from the closed-form
    field, and Eq. 27 with the closed-form stresses giving back Pbar. (For the saturating
    dielectric the pressure is not quadratic in V: taking it so gave a voltage that does not hold
    the state, P off by 0.07 here.)"""
    name = "gent-gent"
    p, mat = _material(name)
    for diel, (q, dmake) in DIELECTRICS.items():
        sc = egjax.Scene(Ro=RO, P=0.5, V=1.0, Gv=0.5, material=mat, electric=dmake(q))
        V, st = base_state_for_stretch(sc, LAM_I, GAMMA, ETA)
        assert egjax.status_name(st.result) == "ok" and float(V) > 0.3, (diel, float(V))
        P = closed_form_pressure(name, p, diel, q, closed_form_c(diel, q, float(V), LAM_I), LAM_I)
        assert abs(P - 0.5) <= 1e-10, (diel, float(V), P)
