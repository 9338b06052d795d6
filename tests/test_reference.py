"""egjax against the independent NumPy/SciPy reference model (`reference.py`).

The reference shares no function with egjax (checked below): closed-form moduli (Eq. 57), the
Stroh matrix typed from Eq. A1-A2, the base state by shooting the radial equilibrium in r with
solve_ivp, the Riccati equation in r (egjax: ln R) with DOP853, brentq for every root. Its
tolerances (1e-12 to 1e-13) make its values good to about 1e-10, so egjax is checked to 1e-8.
"""

import ast
import pathlib
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest
from reference import Model

import egjax

HERE = pathlib.Path(__file__).resolve().parent


def test_reference_shares_nothing_with_egjax():
    tree = ast.parse((HERE / "reference.py").read_text())
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert imported <= {"__future__", "dataclasses", "numpy", "scipy"}, imported
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); import reference; assert 'egjax' not in sys.modules"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def scene_of(md: Model, **kw):
    p = dict(Ro=md.Ro, P=md.P, V=md.V, Gv=md.Gv, Jm=md.Jm, alpha=md.alpha, beta=md.beta, convention=md.convention,
             electric=md.electric)
    if md.c2:
        p.update(Jm=None, material=egjax.MooneyRivlin(md.c2))
    p.update(kw)
    return egjax.make_scene(**p)


LOADED = [
    Model(Ro=1.6, P=0.04, V=0.15, Jm=8.0, alpha=0.4, beta=0.5, convention="consistent"),
    Model(Ro=1.6, P=0.04, V=0.15, Jm=None, alpha=0.2, beta=0.5, convention="consistent"),
    Model(Ro=1.6, P=0.04, V=0.15, Jm=8.0, alpha=0.3, beta=0.5, convention="paper"),
    Model(Ro=1.6, P=0.04, V=0.0, Jm=8.0, electric=False),
    Model(Ro=1.6, P=0.04, V=0.15, Jm=None, c2=0.3, alpha=0.2, beta=0.5, convention="consistent"),
]
G, E = 1.15, 1.05


@pytest.mark.parametrize("md", LOADED, ids=lambda m: f"{m.convention}-{m.Jm}-{m.electric}-c2{m.c2}")
def test_base_state_matches_shooting_of_the_radial_equilibrium(md):
    li_ref = md.follow(G, E, steps=12)
    st = egjax.base_state(scene_of(md), G, E)
    assert egjax.status_name(st.result) == "ok"
    assert abs(float(st.lam_i) - li_ref) <= 1e-11 * li_ref
    if md.electric:
        c_ref = md.field_constant(li_ref, G, E)
        assert abs(float(st.c) - c_ref) <= 1e-10 * abs(c_ref)


@pytest.mark.parametrize("md", LOADED, ids=lambda m: f"{m.convention}-{m.Jm}-{m.electric}-c2{m.c2}")
def test_stroh_matrix_entry_by_entry_at_loaded_states(md):
    """Eq. A1-A2 as typed in the reference, with Eq. 57 in closed form, against egjax's Stroh
    matrix from autodiff moduli, at states with D != 0, tau_rr != 0, alpha != 0 (both conventions)
    and at the inner face, mid-thickness and the outer face."""
    li = md.follow(G, E, steps=12)
    c = md.field_constant(li, G, E)
    sol = md.stress_ode(li, G, E, c, dense=True)
    sc = scene_of(md)
    ro = md.r_outer(li, G, E)
    st = egjax.BaseState(lam_i=jnp.asarray(li), lam_o=jnp.asarray(ro / md.Ro), gamma=jnp.asarray(G),
                         eta=jnp.asarray(E), c=jnp.asarray(c), locking=jnp.asarray(0.0), result=jnp.asarray(0))
    for R in (1.0, 1.3, md.Ro):
        r = np.cbrt(li**3 + G * E * E * (R**3 - 1))
        tau = float(sol.sol(min(r, ro))[0])
        assert R == 1.0 or abs(tau) > 1e-4 or R == md.Ro  # a loaded state
        for m in (2, 7):
            ref = md.stroh(r, li, G, E, c, tau, m)
            got, _ = egjax.stroh_matrix(sc, st, jnp.asarray(R), jnp.asarray(tau), jnp.sqrt(m * (m + 1.0)))
            np.testing.assert_allclose(np.asarray(got), ref, rtol=0, atol=1e-11 * np.abs(ref).max())
            if md.electric:  # the electric couplings are really there
                assert abs(ref[1, 5]) > 1e-3 and abs(ref[3, 2]) > 1e-3
    np.testing.assert_allclose(np.asarray(egjax.inner_impedance(sc, jnp.sqrt(42.0))), md.inner_impedance(6),
                               atol=1e-15)


CRITICAL = {
    # (model, mode): Section 5.2 in the paper's convention; an electric consistent state with alpha;
    # a neo-Hookean pressurised shell (no field); the thick shell of the README.
    "paper_5.2": (Model(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1, convention="paper"), 4),
    "consistent_alpha": (Model(Ro=2.0, P=0.0, V=0.02, Gv=0.2, Jm=20.0, alpha=0.3, beta=0.5), 6),
    "neo_hookean_P": (Model(Ro=2.0, P=0.05, V=0.0, Gv=0.2, Jm=None, electric=False), 5),
    "thick_Ro2": (Model(Ro=2.0, P=-0.001, V=0.0, Gv=0.2, Jm=20.0, electric=False), 8),
    # Mooney-Rivlin (closed-form moduli in the reference, autodiff of W(I1, I2) in egjax)
    "mooney_rivlin": (Model(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=None, c2=0.2, electric=False), 8),
    "mooney_rivlin_field": (Model(Ro=1.6, P=0.02, V=0.1, Gv=0.3, Jm=None, c2=0.3, alpha=0.2, beta=0.5), 6),
}


def reference_ratio(md, m, eta, li, width=2e-3):
    """The reference root in [eta (1 - width), eta (1 + width)] (brentq raises without a sign change)."""
    lo = eta * (1 - width)
    return md.critical_ratio(m, lo, eta * (1 + width), li * (1 - width))


@pytest.mark.parametrize("case", list(CRITICAL))
def test_critical_ratio_matches_the_reference(case):
    md, m = CRITICAL[case]
    sol = egjax.critical_ratios(scene_of(md), [m])
    assert egjax.status_name(sol.critical.result[0, 0]) == "ok"
    eta, li = float(sol.critical.eta[0, 0]), float(sol.critical.lam_i[0, 0])
    ref = reference_ratio(md, m, eta, li)
    assert abs(float(sol.critical.ratio[0, 0]) - ref) <= 1e-8 * ref, (float(sol.critical.ratio[0, 0]), ref)


def test_mooney_rivlin_critical_growth_by_direct_shooting_with_closed_form_moduli():
    """A Mooney-Rivlin shell (c2 = 0.2, Ro = 1.5, Gv = 0.2, m = 8): egjax's critical ratio (autodiff
    moduli of W(I1, I2), the outer Riccati method) against the root of the reference's
    determinant method (direct shooting, closed-form moduli, SciPy), 1e-8. (The reference method
    itself, not the default: the other cases here check the default's tables, this one the
    method every fallback ends at.)"""
    md = Model(Ro=1.5, P=0.0, V=0.0, Gv=0.2, Jm=None, c2=0.2, electric=False)
    sol = egjax.critical_ratios(scene_of(md), [8], method=egjax.OuterRiccati())
    assert egjax.status_name(sol.critical.result[0, 0]) == "ok"
    eta, li = float(sol.critical.eta[0, 0]), float(sol.critical.lam_i[0, 0])
    w = 2e-3
    eta_ref = md.critical_eta_shooting(8, eta * (1 - w), eta * (1 + w), li * (1 - w))
    ref = eta_ref / md.gamma_of(eta_ref)
    assert abs(float(sol.critical.ratio[0, 0]) - ref) <= 1e-8 * ref, (float(sol.critical.ratio[0, 0]), ref)


def test_thick_shell_extreme_and_first_root():
    """Gv = 0.2, Ro = 2: the extreme CGR 0.40981 at m = 8, to 1e-8 against the reference, and the
    reference residual of m = 8 keeps its sign on a grid from eta = 1 to just below the root
    (so egjax's root is the first one along the path)."""
    md, m = CRITICAL["thick_Ro2"]
    sol = egjax.critical_ratios(scene_of(md), np.arange(2, 13))
    assert int(sol.extreme.m[0]) == 8
    eta, li = float(sol.critical.eta[0, 6]), float(sol.critical.lam_i[0, 6])
    ref = reference_ratio(md, m, eta, li)
    assert abs(float(sol.extreme.ratio[0]) - ref) <= 1e-8 * ref
    assert abs(ref - 0.40981) < 5e-6
    signs = []
    li_k, e_prev = 1.0, 1.0
    for e in np.linspace(1.0, eta * (1 - 2e-3), 10):
        li_k = md.base_state(md.gamma_of(e), e, li_k * e / e_prev, width=0.01)
        e_prev = e
        signs.append(np.sign(md.residual(li_k, md.gamma_of(e), e, m, rtol=1e-10)))
    assert len(set(signs)) == 1


@pytest.mark.parametrize("case,start", [("paper_5.2", "inner"), ("thick_Ro2", "outer")])
def test_mode_shape_by_independent_integration(case, start):
    """Integrate dY/dr = G Y / r (reference Stroh matrix, SciPy) from egjax's mode at one face:
    from Y(r_i) = [U; Z_i U] (the inner boundary condition, Eq. 58) or from Y(r_o) = [U; 0] (the
    traction-free outer face). U, V and r D_r agree with egjax's mode at all radii, the boundary
    condition at the other face holds, and K_uv agrees. With the field, the third component obeys
    Eq. 62 with the sign r D_r = -(Z31/Z33 + Z32/(Z33 K_uv)) U (the paper prints +Z32).
    (The thick shell's mode lives at the inner face, 2500 times smaller at the outer one; shooting
    it outwards would amplify round-off by the growing r^(m+1) solutions, so it starts outside.)"""
    md, m = CRITICAL[case]
    sc = scene_of(md)
    sol = egjax.critical_ratios(sc, [m])
    eta = float(sol.critical.eta[0, 0])
    ms = egjax.mode_shape(sc, eta, m, n=21, rtol=1e-12)
    Y = np.asarray(ms.Y)
    g = md.gamma_of(eta)
    li = md.base_state(g, eta, float(sol.critical.lam_i[0, 0]), width=1e-4)
    n = Y.shape[1] // 2
    r = np.cbrt(li**3 + g * eta**2 * (np.asarray(ms.R) ** 3 - 1))
    r[0], r[-1] = li, md.r_outer(li, g, eta)
    Zi = md.inner_impedance(m)
    if start == "inner":
        Yr = md.integrate_stroh(li, g, eta, m, np.concatenate([Y[0, :n], Zi @ Y[0, :n]]), r).T
        assert np.abs(Yr[-1, n:]).max() < 1e-6 * np.abs(Yr).max()  # traction-free outer face
    else:
        Yr = md.integrate_stroh(li, g, eta, m, np.concatenate([Y[-1, :n], np.zeros(n)]), r[::-1]).T[::-1]
        assert np.abs(Yr[0, n:] - Zi @ Yr[0, :n]).max() < 1e-6 * np.abs(Yr).max()  # inner condition
    for k in range(Y.shape[0]):  # each radius to 1e-6 of the local size of the mode
        np.testing.assert_allclose(Yr[k, :n], Y[k, :n], rtol=0, atol=1e-6 * np.abs(Y[k, :n]).max())
    assert abs(Yr[-1, 0] / Yr[-1, 1] - float(ms.K_uv)) < 1e-6 * abs(float(ms.K_uv))
    if n == 3:
        Zo = md.inner_start_impedance(li, g, eta, m)
        K = Yr[-1, 0] / Yr[-1, 1]
        right = -(Zo[2, 0] / Zo[2, 2] + Zo[2, 1] / (Zo[2, 2] * K)) * Yr[-1, 0]
        printed = (Zo[2, 1] / (Zo[2, 2] * K) - Zo[2, 0] / Zo[2, 2]) * Yr[-1, 0]
        assert abs(Yr[-1, 2] - right) < 1e-5 * abs(Yr[-1, 2])
        assert abs(Yr[-1, 2] - printed) > 1e-2 * abs(Yr[-1, 2])
