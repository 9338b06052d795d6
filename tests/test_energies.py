"""Energies as objects: a material or dielectric written once runs through the whole pipeline
(base state, moduli by autodiff, critical search), with no modulus typed by hand in egjax.

Closed forms used here (written independently of egjax). For an incompressible isotropic material
on principal axes with W(l1, l2, l3) (the representation the energy uses: I1 = sum l_i^2,
I2 = sum_{i<j} l_i^2 l_j^2), W_i = dW/dl_i, W_ij = d2W/dl_i dl_j, the pushed-forward moduli are
(classical incremental theory, e.g. Ogden, Non-linear Elastic Deformations, Sec. 6.1)

    A0_iijj = l_i l_j W_ij,   A0_ijij = (l_i W_i - l_j W_j) l_i^2 / (l_i^2 - l_j^2),
    A0_ijji = A0_ijij - l_i W_i   (i != j),   A0_ijij -> (A0_iiii - A0_iijj + l_i W_i)/2 at l_i = l_j.
"""

import ast
import pathlib
import re

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate as si
import scipy.optimize as so
from helpers import principal_closed_form
from jaxtyping import Array, Float

import egjax
from egjax._constitutive import principal_components

SRC = pathlib.Path(__file__).resolve().parent.parent / "src" / "egjax"


class Yeoh(egjax.AbstractMaterial):
    """omega = (I1 - 3)/2 + c2 (I1 - 3)^2 (the example of docs/energies.md)."""

    c2: Float[Array, ""] = eqx.field(converter=jnp.asarray)

    def strain_energy(self, I1):
        return 0.5 * (I1 - 3.0) + self.c2 * (I1 - 3.0) ** 2


def test_a_user_material_reduces_to_neo_hookean_and_stiffens_away_from_it():
    common = dict(Ro=2.0, P=0.0, V=0.0, Gv=0.2)
    modes = [6, 8, 10]
    nh = egjax.critical_ratios(egjax.make_scene(**common, Jm=None), modes)
    y0 = egjax.critical_ratios(egjax.Scene(**common, material=Yeoh(0.0)), modes)
    y1 = egjax.critical_ratios(egjax.Scene(**common, material=Yeoh(0.05)), modes)
    assert all(egjax.status_name(c) == "ok" for c in np.asarray(y1.critical.result).ravel())
    np.testing.assert_allclose(np.asarray(y0.critical.ratio), np.asarray(nh.critical.ratio), rtol=1e-12)
    # the quartic term changes the stiffness at the large stretches of the critical states: the ratios move
    assert np.all(np.asarray(y1.critical.ratio) > np.asarray(nh.critical.ratio) + 1e-3)


# --- closed forms in principal stretches (l = (a^-2, a, a) in the base state, also unequal l2, l3)
def _mr_derivatives(c2, l):
    """W = ((1 - c2)(I1 - 3) + c2 (I2 - 3))/2 with I2 = sum_{i<j} l_i^2 l_j^2, by hand."""
    s = np.sum(l**2)
    W1 = (1 - c2) * l + c2 * l * (s - l**2)
    W2 = np.diag((1 - c2) + c2 * (s - l**2)) + 2 * c2 * np.outer(l, l) * (1 - np.eye(3))
    return W1, W2


def _ogden_derivatives(mu, al, l):
    W1 = np.array([np.sum(mu * li ** (al - 1)) for li in l])
    W2 = np.diag([np.sum(mu * (al - 1) * li ** (al - 2)) for li in l])
    return W1, W2


@pytest.mark.parametrize("a", [0.8, 1.0, 1.3, 2.1])
def test_mooney_rivlin_and_ogden_moduli_equal_the_principal_axis_closed_forms(a):
    l = np.array([a**-2, a, a])
    got = principal_components(egjax.MooneyRivlin(0.3), None, jnp.asarray(l), None)
    want = principal_closed_form(*_mr_derivatives(0.3, l), l)
    for k, v in want.items():
        assert abs(float(got[k]) - v) <= 1e-12 * max(1.0, abs(v)), (k, float(got[k]), v)
    mu, al = np.array([1.2, -0.05]), np.array([1.6, -2.0])
    mu = mu * 2 / np.sum(mu * al)  # sum mu alpha = 2
    got = principal_components(egjax.Ogden(mu, al), None, jnp.asarray(l), None)
    want = principal_closed_form(*_ogden_derivatives(mu, al, l), l)
    for k, v in want.items():
        assert abs(float(got[k]) - v) <= 1e-11 * max(1.0, abs(v)), (k, float(got[k]), v)
    if a == 1.0:  # all stretches equal: the limit formula gives sum_p mu_p alpha_p / 2 = 1 (the shear modulus)
        assert abs(float(got["A1212"]) - 1.0) < 1e-12


def test_ogden_shear_modulus_is_continuous_through_equal_stretches():
    """The equal-stretch limit joins the general formula (no jump at l1 = l2)."""
    og = egjax.Ogden([1.5, 0.5 / 3.0], [1.0, 3.0])
    vals = [float(principal_components(og, None, jnp.asarray([a**-2, a, a]), None)["A1212"])
            for a in (1.0 - 1e-4, 1.0, 1.0 + 1e-4)]
    assert abs(vals[0] - vals[1]) < 1e-3 and abs(vals[2] - vals[1]) < 1e-3
    g = jax.grad(lambda a: principal_components(og, None, jnp.stack([a**-2, a, a]), None)["A1212"])(1.0)
    assert np.isfinite(float(g))


# --- reductions
MODES = [6, 8, 10]
THICK = dict(Ro=2.0, P=0.0, V=0.0, Gv=0.2)


def _ratios(material):
    return np.asarray(egjax.critical_ratios(egjax.Scene(**THICK, material=material), MODES).critical.ratio)


def test_reductions_mooney_rivlin_and_a_user_function():
    nh = _ratios(egjax.NeoHookean())
    np.testing.assert_allclose(_ratios(egjax.MooneyRivlin(0.0)), nh, rtol=1e-12)
    mr = _ratios(egjax.MooneyRivlin(0.2))
    user = egjax.energy_from_function(lambda I1, I2, c2: 0.5 * ((1 - c2) * (I1 - 3) + c2 * (I2 - 3)), c2=0.2)
    np.testing.assert_allclose(_ratios(user), mr, rtol=1e-12)
    assert np.all(np.abs(mr - nh) > 1e-3)  # the I2 term matters


@pytest.mark.slow  # 16 s (two more structures); the moduli-level reductions are in test_energy_closed_forms
def test_reductions_ogden_and_gent_gent():
    nh = _ratios(egjax.NeoHookean())
    np.testing.assert_allclose(_ratios(egjax.Ogden([1.0], [2.0])), nh, rtol=1e-10)
    np.testing.assert_allclose(_ratios(egjax.GentGent(20.0, 0.0)), _ratios(egjax.Gent(20.0)), rtol=1e-12)


def test_saturating_dielectric_in_its_small_field_limit_is_the_papers_coupling():
    """Omega_e = (beta/2) K5 (1 + K5/(2 d^2)) -> beta K5/2 as d -> inf; at d = 1e4 the critical
    ratios equal those of Electric(0, beta) to 1e-9 (the correction is O(D^2/d^2) ~ 1e-10), and at
    d = 0.05 they differ (the field is no longer linear in D: the consistent voltage is a root)."""
    kw = dict(V=0.05, P=0.0, Gv=0.2, Ro=2.0)
    lin = egjax.Scene(**kw, material=egjax.Gent(20.0), electric=egjax.Electric(0.0, 0.5))
    r_lin = np.asarray(egjax.critical_ratios(lin, MODES).critical.ratio)
    for d, close in ((1e4, True), (0.05, False)):
        sat = egjax.Scene(**kw, material=egjax.Gent(20.0), electric=egjax.SaturatingDielectric(0.5, d))
        r = np.asarray(egjax.critical_ratios(sat, MODES).critical.ratio)
        assert np.all(np.isfinite(r))
        if close:
            np.testing.assert_allclose(r, r_lin, rtol=1e-9)
        else:
            assert np.all(np.abs(r - r_lin) > 1e-6)


def test_paper_convention_refuses_other_dielectrics():
    with pytest.raises(ValueError, match="convention 'paper' is defined for the paper's coupling"):
        egjax.Scene(Ro=1.5, P=0.0, V=0.1, Gv=0.5, material=egjax.NeoHookean(),
                    electric=egjax.SaturatingDielectric(0.5, 1.0), convention=egjax.Paper())


def test_mooney_rivlin_base_state_against_an_independent_radial_equilibrium():
    """P(lambda_i) = int_{r_i}^{r_o} 2 (tau_tt - tau_rr) dr / r (Eq. 27) with, for Mooney-Rivlin at the
    equibiaxial elastic stretch a = lambda/eta (radial a^-2),
    tau_tt - tau_rr = (1 - c2)(a^2 - a^-4) + c2 (a^4 - a^-2), integrated by SciPy quad in r."""
    c2, Ro, gamma, eta = 0.3, 1.6, 1.3, 1.15
    sc = egjax.Scene(Ro=Ro, P=0.0, V=0.0, Gv=0.5, material=egjax.MooneyRivlin(c2))
    Jg = gamma * eta**2
    for li in (1.0, 1.2, 1.6):
        ri, ro = li, np.cbrt(li**3 + Jg * (Ro**3 - 1))

        def f(r, ri=ri):
            R = np.cbrt(1 + (r**3 - ri**3) / Jg)
            a = r / R / eta
            return 2 * ((1 - c2) * (a**2 - a**-4) + c2 * (a**4 - a**-2)) / r

        ref = si.quad(f, ri, ro, epsabs=1e-14, epsrel=1e-13)[0]
        got = float(egjax.pressure_voltage(sc, jnp.asarray(li), gamma, eta))
        assert abs(got - ref) <= 1e-10 * max(1.0, abs(ref)), (li, got, ref)
    st = egjax.base_state(egjax.Scene(Ro=Ro, P=0.2, V=0.0, Gv=0.5, material=egjax.MooneyRivlin(c2)), gamma, eta)
    assert egjax.status_name(st.result) == "ok"
    assert abs(float(egjax.pressure_voltage(sc, st.lam_i, gamma, eta)) - 0.2) < 1e-10


def test_mooney_rivlin_critical_growth_by_two_methods():
    """The default outer Riccati and determinant shooting (a different formulation) agree (Ro = 1.5:
    at Ro = 2 shooting loses precision, as the failure atlas records)."""
    sc = egjax.Scene(**dict(THICK, Ro=1.5), material=egjax.MooneyRivlin(0.2))
    a = egjax.critical_ratios(sc, [8]).critical
    b = egjax.critical_ratios(sc, [8], method=egjax.DeterminantShooting(rtol=1e-10)).critical
    assert egjax.status_name(a.result[0, 0]) == "ok" and egjax.status_name(b.result[0, 0]) == "ok"
    assert abs(float(a.ratio[0, 0]) - float(b.ratio[0, 0])) <= 1e-8 * float(a.ratio[0, 0])


def test_mooney_rivlin_large_m_trend_towards_the_surface_instability():
    """As m grows the wrinkles shrink to a surface mode of the compressed (inner) face, and the
    critical ratio tends to the ratio at which that face meets Biot's surface instability.

    Derivation. Locally the face is a half-space x2 < 0 (x2 = the radial direction, normal to the
    face) under the principal elastic stretches (l1 along the face, l2 normal, l3 = l1), perturbed
    in plane strain (the equibiaxial state is isotropic in the face, so the wave direction does
    not matter). With alpha = A0_1212 (= the paper's A0_2121), gamma = A0_2121 (the paper's A0_1212),
    2 beta = A0_1111 + A0_2222 - 2 A0_1122 - 2 A0_1221, the stream function psi (u1 = psi_2,
    u2 = -psi_1) obeys alpha psi_1111 + 2 beta psi_1122 + gamma psi_2222 = 0; with
    psi = exp(i k x1 + k s x2): gamma s^4 - 2 beta s^2 + alpha = 0, roots s1, s2 with Re s > 0.
    Zero incremental traction on the face (tau_22 = 0 there, so A0_2112 + q = gamma) gives
    psi_22 - psi_11 = 0 and (2 beta + gamma) psi_112 + gamma psi_222 = 0 at x2 = 0; the
    determinant of the two conditions, divided by s1 - s2 and with s1 s2 = sqrt(alpha/gamma),
    s1^2 + s2^2 = 2 beta/gamma, is

        2 alpha beta + 2 alpha gamma + sqrt(alpha gamma) (alpha - gamma) = 0.

    For Mooney-Rivlin at A = diag(a^-2, a, a) (b_i = l_i^2, closed forms of `reference.Model.moduli`)
    alpha = k b_1', gamma = k b_2', 2 beta = k (b_1' + b_2') with the common factor
    k = (1 - c2) + c2 a^2 (primes: the half-space labels), so c2 drops out: with x = a^3
    (the along/normal stretch ratio) the condition is x^3 + x^2 + 3 x - 1 = 0, x = 0.29559 and
    a_cr = x^(1/3) = 0.66614, Biot's neo-Hookean value (l = sqrt(x) = 0.5437 in plane strain).
    The material still matters through the base state: the growth eta at which the inner face
    reaches a_cr (here 1.4235 for c2 = 0.6 against 1.6223 for c2 = 0.2). Curvature and thickness
    corrections are O(1/m), so the gap halves as m doubles."""
    x = float(np.real([r for r in np.roots([1.0, 1.0, 3.0, -1.0]) if abs(r.imag) < 1e-12][0]))
    a_cr = x ** (1 / 3)
    c2 = 0.6
    b1, b2 = a_cr**-4, a_cr**2  # radial, hoop
    k = (1 - c2) + c2 * b2
    A = dict(A1111=(1 - c2) * b1 + 2 * c2 * b1 * b2, A2222=(1 - c2) * b2 + c2 * b2 * (b1 + b2),
             A1122=2 * c2 * b1 * b2, A1221=-c2 * b1 * b2, A1212=k * b1, A2121=k * b2)
    alp, gam = A["A2121"], A["A1212"]
    beta2 = A["A1111"] + A["A2222"] - 2 * A["A1122"] - 2 * A["A1221"]
    assert abs(alp * beta2 + 2 * alp * gam + np.sqrt(alp * gam) * (alp - gam)) < 1e-12 * alp * gam
    sc = egjax.Scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, material=egjax.MooneyRivlin(c2))
    path_gamma = lambda eta: (eta - 1.0) / 0.2 + 1.0

    def a_inner(eta):
        return float(egjax.base_state(sc, path_gamma(eta), eta).lam_i) / eta

    eta_s = so.brentq(lambda e: a_inner(e) - a_cr, 1.01, 3.0, xtol=1e-13)
    ratio_s = eta_s / path_gamma(eta_s)
    ms = [64, 128, 256, 512]
    crit = egjax.critical_ratios(sc, ms).critical
    assert all(egjax.status_name(r) == "ok" for r in crit.result[0])
    r = np.asarray(crit.ratio[0])
    gap = r - ratio_s
    assert np.all(gap > 0) and np.all(np.diff(r) < 0), (r, ratio_s)
    halving = gap[:-1] / gap[1:]
    assert np.all((halving > 1.6) & (halving < 2.1)) and np.all(np.diff(halving) > 0), halving
    assert abs(2 * r[-1] - r[-2] - ratio_s) < 2.5e-4, (2 * r[-1] - r[-2], ratio_s)
    assert abs(a_inner(float(crit.eta[0, -1])) / a_cr - 1) < 5e-3


def test_only_the_constitutive_layer_differentiates_the_energy():
    """No module but `_constitutive.py` applies jax.grad / jax.hessian / jacfwd / jacrev to the energy."""
    offenders = []
    for path in SRC.rglob("*.py"):
        if path.name == "_constitutive.py":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                    node.func.attr in ("grad", "hessian", "jacfwd", "jacrev") and node.args:
                text = ast.unparse(node.args[0])
                if any(w in text for w in ("omega", "energy", "strain_energy", ".w(")):
                    offenders.append(f"{path.name}: {ast.unparse(node)[:80]}")
    assert offenders == []


def test_the_cli_imports_only_public_names():
    """cli.py imports egjax's public names (`egjax.__all__`, `__version__`) and public modules
    (`egjax.programs`, `egjax.report`, `egjax.plot`, `egjax.records`) only: no `._private` module,
    no `_name`."""
    tree = ast.parse((SRC / "cli.py").read_text())
    bad = []
    public_modules = ("programs", "report", "plot", "records")
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level >= 1:
            if node.module and node.module.split(".")[0].startswith("_"):
                bad.append(f"from .{node.module} import ...")
            for a in node.names:
                if a.name == "__version__":
                    continue
                if node.module is None and a.name not in egjax.__all__ and a.name not in public_modules:
                    bad.append(f"from . import {a.name}")
                if a.name.startswith("_"):
                    bad.append(f"import of {a.name}")
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "egjax" \
                and node.attr.startswith("_"):
            bad.append(f"egjax.{node.attr}")
    assert bad == []


def test_status_codes_are_the_results_items():
    """Every status code is the position of its `RESULTS` item: `status_code` and `status_name`
    invert each other and `CODES` is derived from them; the first ten codes, stored in sweep files
    and JSON since the first release, never move; no module but `_results.py` reads the
    enumeration's internals."""
    names = egjax._results.STATUS_NAMES
    for i, name in enumerate(names):
        item = getattr(egjax.RESULTS, name)
        assert int(item._value) == i  # the test may look inside
        assert int(egjax.status_code(item)) == i and egjax.status_name(i) == name and getattr(egjax.CODES, name) == i
    assert names[:10] == ("ok", "no_equilibrium", "gent_locking", "no_bifurcation", "riccati_blowup", "root_failed",
                          "no_differential_growth", "singular_coordinate", "precision_loss", "ode_failed")
    readers = [p.name for p in SRC.rglob("*.py") if p.name != "_results.py"
               and ("._value" in p.read_text() or "_name_to_item" in p.read_text())]
    assert readers == []


def test_the_program_key_covers_every_source_file(monkeypatch):
    """The disk cache's key hashes every .py file of the package, subpackages included (an edit of
    `_methods/outer_riccati.py` must never load a stale program)."""
    from egjax import _programs

    read = []
    orig = pathlib.Path.read_bytes
    monkeypatch.setattr(pathlib.Path, "read_bytes", lambda self: read.append(self.resolve()) or orig(self))
    saved = _programs._STATE.pop("source", None)
    try:
        _programs._source_hash()
    finally:
        _programs._STATE.pop("source", None)
        if saved is not None:
            _programs._STATE["source"] = saved
    files = {p.resolve() for p in SRC.rglob("*.py")}
    assert set(read) == files and any(p.parent.name == "_methods" for p in files)


def test_one_table_of_parameter_ranges():
    """`egjax.RANGES` is the table `Scene`, the energies, the CLI and sweep configs check against:
    the same entries, and the same words in every refusal."""
    from egjax import cli
    from egjax._sweep import config

    R = egjax.RANGES
    for k in ("Ro", "P", "V", "Gv", "alpha", "beta", "Jm", "c2", "gamma6"):
        assert cli._allowed(k) is R[k]
    assert cli._allowed("d-sat") is R["d_sat"]
    assert all(config.numbers()[k] is R[k] for k in config.numbers())
    for make, name in ((lambda: egjax.make_scene(Ro=0.9), "Ro"), (lambda: egjax.MooneyRivlin(1.5), "c2"),
                       (lambda: egjax.ElectricK6(0.1, 0.1, -1.0), "gamma6"),
                       (lambda: egjax.SaturatingDielectric(0.1, 0.0), "d_sat")):
        with pytest.raises(ValueError, match=re.escape(f"{name} must be {R[name][0]}")):
            make()


def test_one_registry_of_names():
    """The command line's --material, --dielectric and --convention choices and every energy flag
    are the registry's (`egjax.MATERIALS`, `egjax.DIELECTRICS`, `egjax.CONVENTIONS`), and so are
    the sweep's names."""
    import argparse

    from egjax import cli
    from egjax._sweep.config import CONVENTIONS, energy_keys

    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name in ("base", "limits", "events", "cgr", "sensitivity"):
        acts = {a.dest: a for a in sub.choices[name]._actions}
        assert acts["material"].choices == list(egjax.MATERIALS)
        assert acts["dielectric"].choices == list(egjax.DIELECTRICS)
        assert acts["convention"].choices == list(egjax.CONVENTIONS)
        keys = {p.key for e in (*egjax.MATERIALS.values(), *egjax.DIELECTRICS.values()) for p in e.params
                if not p.terms}
        assert keys <= set(acts) and {e.name for e in egjax.MATERIALS.values() if e.terms} <= set(acts)
    assert set(CONVENTIONS) == set(egjax.CONVENTIONS) and set(energy_keys()) == keys


@pytest.mark.slow  # 40 s; sweeps against direct calls: test_sweep, names of energies: test_registry
def test_a_mooney_rivlin_sweep_and_a_users_energy_by_name_equal_direct_calls(tmp_path):
    """`[material] name = "mooney-rivlin"` and `energy = "helpers:mooney_rivlin"` (a function of this
    test folder): every stored ratio equals the API's on the same scene (1e-12)."""
    grid = dict(V=[0.01, 0.02], m=[7, 8])  # one structure (several: test_sweep)
    base = dict(scene=dict(Gv=0.2, Ro=2.0, P=0.0, beta=0.5), grid=grid, solver=dict(rtol=1e-8, chunk=2))
    a = egjax.sweep(dict(base, material=dict(name="mooney-rivlin", c2=0.2), output=dict(path=str(tmp_path / "a.nc"))),
                    progress=False)
    b = egjax.sweep(dict(base, material=dict(energy="helpers:mooney_rivlin", params=dict(c2=0.2)),
                         output=dict(path=str(tmp_path / "b.nc"))), progress=False)
    np.testing.assert_allclose(b.ratio.values, a.ratio.values, rtol=1e-12)
    for V in grid["V"]:
        sc = egjax.Scene(Ro=2.0, P=0.0, V=V, Gv=0.2, material=egjax.MooneyRivlin(0.2),
                         electric=egjax.Electric(0.0, 0.5) if V else None)
        from egjax import GrowthSearch

        # the sweep's method ("auto") on this point alone: another batch than the sweep's chunk,
        # so equal to the solver's accuracy (the root to 1e-10 at rtol 1e-8), not bitwise
        direct = egjax.critical_ratios(sc, [7, 8], method=egjax.default_method([sc], rtol=1e-8),
                                       search=GrowthSearch(rtol=1e-10))
        np.testing.assert_allclose(a.ratio.sel(V=V).values, np.asarray(direct.critical.ratio[0]), rtol=2e-9)
    with pytest.raises(egjax.ConfigError, match="grid.Jm does not apply"):
        egjax.load_sweep_config(dict(base, grid=dict(grid, Jm=[5.0, 10.0]), material=dict(name="ogden", mu=[1.0],
                                     alpha=[2.0]), output=dict(path=str(tmp_path / "c.nc"))))
    with pytest.raises(egjax.ConfigError, match="material.energy 'nowhere:f' cannot be imported"):
        egjax.load_sweep_config(dict(base, material=dict(energy="nowhere:f"), output=dict(path=str(tmp_path / "d.nc"))))


def test_a_dielectric_table_builds_the_scenes_it_names(tmp_path):
    """`[dielectric]`: each point's scene carries the named dielectric with the point's alpha/beta
    and the table's parameter (V = 0 points no field), and the table is refused where it cannot
    apply. (The solve of such scenes is the API's; `test_a_dielectric_sweep_equals_direct_calls`,
    slow, compares the stored numbers.)"""
    from egjax._sweep.points import point_scene

    out = dict(path=str(tmp_path / "b.nc"))
    base = dict(scene=dict(Gv=0.2, Ro=2.0, P=0.0, beta=0.4), grid=dict(V=[0.0, 0.1], alpha=[0.0, 0.3], m=[8]),
                output=out)
    cfg = egjax.load_sweep_config(dict(base, dielectric=dict(name="k6", gamma6=0.25)))
    for p in cfg.points():
        sc = point_scene(p)
        if p["V"] == 0.0:
            assert sc.electric is None
        else:
            assert isinstance(sc.electric, egjax.ElectricK6)
            el = sc.electric
            assert (float(el.alpha), float(el.beta), float(el.gamma6)) == (p["alpha"], 0.4, 0.25)
    assert cfg.digest() != egjax.load_sweep_config(dict(base, dielectric=dict(name="k6", gamma6=0.3))).digest()
    no_alpha = dict(base, grid=dict(V=[0.1], m=[8]))
    with pytest.raises(egjax.ConfigError, match=r"grid.alpha must be 0 for \[dielectric\] saturating \(its"):
        egjax.load_sweep_config(dict(base, dielectric=dict(name="saturating", d_sat=0.5)))
    with pytest.raises(egjax.ConfigError, match="paper convention is defined"):
        egjax.load_sweep_config(dict(no_alpha, scene=dict(base["scene"], convention="paper"),
                                     dielectric=dict(name="k6", gamma6=0.1)))
    with pytest.raises(egjax.ConfigError, match=r"\[dielectric\] k6 needs dielectric.gamma6"):
        egjax.load_sweep_config(dict(no_alpha, dielectric=dict(name="k6")))
    with pytest.raises(egjax.ConfigError, match="dielectric.d_sat must be a number > 0"):
        egjax.load_sweep_config(dict(no_alpha, dielectric=dict(name="saturating", d_sat=0)))
    with pytest.raises(egjax.ConfigError, match="dielectric.name must be one of"):
        egjax.load_sweep_config(dict(no_alpha, dielectric=dict(name="k5")))


@pytest.mark.slow
def test_a_dielectric_sweep_equals_direct_calls(tmp_path):
    """`[dielectric] name = "saturating"`: stored ratios equal the API's on the same scenes (1e-12)."""
    grid = dict(V=[0.0, 0.1], m=[8])
    base = dict(scene=dict(Gv=0.2, Ro=2.0, P=0.0, beta=0.4), grid=grid, solver=dict(rtol=1e-8, chunk=2))
    a = egjax.sweep(dict(base, dielectric=dict(name="saturating", d_sat=0.5), output=dict(path=str(tmp_path / "a.nc"))),
                    progress=False)
    from egjax import GrowthSearch

    for V in grid["V"]:
        sc = egjax.Scene(Ro=2.0, P=0.0, V=V, Gv=0.2, material=egjax.Gent(20.0),
                         electric=egjax.SaturatingDielectric(0.4, 0.5) if V else None)
        # the sweep's method ("auto") on this point alone: another batch than the sweep's chunk,
        # so equal to the solver's accuracy (the root to 1e-10 at rtol 1e-8), not bitwise
        direct = egjax.critical_ratios(sc, [8], method=egjax.default_method([sc], rtol=1e-8),
                                       search=GrowthSearch(rtol=1e-10))
        np.testing.assert_allclose(a.ratio.sel(V=V).values, np.asarray(direct.critical.ratio[0]), rtol=2e-9)


def test_sensitivity_of_a_mooney_rivlin_shell_reports_its_c2_derivative():
    """`egjax.sensitivity(m, material=MooneyRivlin(c2))` (what `egjax sensitivity --material
    mooney-rivlin` calls): d(ratio)/d c2 equals a central difference of the critical ratio
    (h = 1e-4, truncation ~ h^2 |r'''|), and no electric names appear without a field."""
    kw = dict(Ro=2.0, P=0.0, V=0.0, Gv=0.2, electric=False)
    out = egjax.sensitivity(8, material=egjax.MooneyRivlin(0.2), **kw)
    assert egjax.status_name(out["result"]) == "ok" and "beta" not in out["grad"] and "Jm" not in out["grad"]
    h = 1e-4

    def r(c2):
        sc = egjax.Scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, material=egjax.MooneyRivlin(c2))
        return float(egjax.critical_ratios(sc, [8]).critical.ratio[0, 0])

    fd = (r(0.2 + h) - r(0.2 - h)) / (2 * h)
    g = float(out["grad"]["c2"])
    assert abs(g - fd) <= 1e-6 * max(1.0, abs(fd)) and abs(g) > 1e-3, (g, fd)
    assert abs(float(out["ratio"]) - r(0.2)) <= 1e-12


@pytest.mark.slow  # the default suite checks the same derivative in notebooks/your_own_energy (Yeoh's c2)
def test_the_gradient_in_a_material_parameter_is_the_finite_difference():
    """d(critical ratio)/d c2 of a Mooney-Rivlin shell by forward-mode autodiff through the
    implicit function theorem, against a central difference (h = 1e-4: truncation ~ h^2 |r'''|)."""
    sc = egjax.Scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, material=egjax.MooneyRivlin(0.2))

    def r(c2):
        return egjax.critical_ratio(eqx.tree_at(lambda s: s.material.c2, sc, c2), 8)[0]

    g = float(jax.jacfwd(r)(jnp.asarray(0.2)))
    h = 1e-4
    fd = (float(r(jnp.asarray(0.2 + h))) - float(r(jnp.asarray(0.2 - h)))) / (2 * h)
    assert abs(g - fd) <= 1e-6 * max(1.0, abs(fd)), (g, fd)
    assert abs(g) > 1e-3


def test_programs_with_user_code_are_never_saved_to_or_loaded_from_disk():
    """The disk key covers egjax's source and the library versions, not a user's code: an edited
    user energy keeps its tree structure, so its program must be traced again in every process
    (XLA's own cache, keyed by the traced HLO, still avoids recompiling an unchanged one)."""
    from egjax import OuterRiccati, _programs
    from egjax._search import GrowthSearch

    ours = egjax.make_scene(Ro=2.0, Jm=20.0, V=0.1)
    assert not _programs._foreign((ours, OuterRiccati(), GrowthSearch()))
    assert _programs._foreign((egjax.Scene(**THICK, material=Yeoh(0.05)), OuterRiccati()))
    user = egjax.energy_from_function(lambda I1, I2: 0.5 * (I1 - 3.0))
    assert _programs._foreign(egjax.Scene(**THICK, material=user))
    before = set(_programs._MEMO)
    egjax.critical_ratios(egjax.Scene(**THICK, material=user), [8])
    new = [p for k, p in _programs._MEMO.items() if k not in before]  # the search's kernels
    assert {p.name for p in new} >= {"base_step", "stroh_tables", "residual"}
    assert new and all(not p.disk and p.info.get("source") == "traced" for p in new), \
        [(p.name, p.disk, p.info.get("source")) for p in new]
    # and no program kept off the disk, built by any earlier test of this process, came from it
    assert not [p for p in _programs._MEMO.values() if not p.disk and p.info.get("source") == "disk"]
