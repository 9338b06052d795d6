"""The tabulated Riccati method and the batched search (the fast path of maps and sweeps).

- the Stroh matrix from the reduced quantities equals the dense assembly, and with the sign of
  r D_r flipped its blocks have the symmetry that keeps Z symmetric (G12, G21 symmetric,
  G22 = -G11^T - I) for any moduli, electric or not;
- the forward-over-forward restricted Hessian of the constitutive layer equals `jax.hessian` of the
  same energy, and the one-tangent hoop stress equals the stresses' difference;
- on states the table resolves, `TabulatedRiccati` gives `OuterRiccati`'s residual (a different
  coordinate, ln r instead of ln R, a table instead of the moduli at every stage, a symmetric
  impedance): agreement at tight tolerance is a test of all three; where the table does not
  resolve the shell (near Gent locking) it says `coarse_table` instead of a number;
- the table's own quadrature of Eq. 27 returns the inner pressure of the state it tabulates;
- `solve_points` falls back to a finer table where a table is coarse, with the reference's root;
- a batch of points gives each point's critical ratio as the point alone does, to the solver's
  tolerance (the batch shares the Riccati step size), with identical statuses, and the statuses and
  ratios of a Section 5.2 map equal those of the reference method.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scenes import SECTION_52

import egjax
from egjax import _constitutive as C
from egjax._stroh import REDUCED, reduced, stroh_at, stroh_from_components, stroh_lists

NAMES = ("A1111", "A1122", "A2222", "A2233", "A1212", "A2121", "A1221", "G122", "G221", "G111", "K11", "K22")


def _dense(G):
    return np.array([[0.0 if x is None else float(x) for x in row] for row in G])


@pytest.mark.parametrize("electric", [False, True])
def test_stroh_from_reduced_quantities_and_its_flip_symmetry(electric):
    rng = np.random.default_rng(1)
    for _ in range(4):
        c = {k: jnp.asarray(rng.uniform(0.3, 3.0)) for k in (NAMES if electric else NAMES[:7])}
        tau = jnp.asarray(rng.uniform(-1.0, 1.0))
        kappa = rng.uniform(1.0, 30.0)
        r = reduced(c, tau)
        assert set(r) == set(REDUCED if electric else REDUCED[:7])
        G = _dense(stroh_lists(r, kappa))
        np.testing.assert_allclose(G, np.asarray(stroh_at(stroh_from_components(c, tau), kappa)), rtol=1e-14, atol=0)
        Gf = _dense(stroh_lists(r, kappa, flip=True))
        n = G.shape[0] // 2
        t = np.diag([1.0, 1.0, -1.0, 1.0, 1.0, 1.0] if electric else [1.0] * 4)
        np.testing.assert_allclose(Gf, t @ G @ t, rtol=0, atol=0)
        G11, G12, G21, G22 = Gf[:n, :n], Gf[:n, n:], Gf[n:, :n], Gf[n:, n:]
        assert np.array_equal(G12, G12.T) and np.array_equal(G21, G21.T)
        np.testing.assert_allclose(G22, -G11.T - np.eye(n), rtol=0, atol=1e-14 * np.abs(G).max())


ENERGIES = [
    (egjax.Gent(5.0), egjax.Electric(0.3, 0.2)),
    (egjax.MooneyRivlin(0.3), egjax.ElectricK6(0.1, 0.2, 0.4)),
    (egjax.GentGent(4.0, 0.4), egjax.SaturatingDielectric(0.5, 0.3)),
    (egjax.NeoHookean(), None),
    (egjax.Ogden(mu=[0.8, -0.2], alpha=[2.0, -2.0]), egjax.Electric(0.0, 0.7)),
]


@pytest.mark.parametrize("material,electric", ENERGIES)
def test_forward_hessian_and_hoop_stress_equal_reverse_mode(material, electric):
    a = jnp.array([0.7**-2, 0.7, 0.7])
    D = jnp.array([0.4, 0.0, 0.0])
    Dg = D / a
    n = 5 if electric is None else 7
    f = (lambda A, d: material.energy(A)) if electric is None else (lambda A, d: C.omega(material, electric, A, d))
    if not material.principal:
        # the family's invariants (`family_invariants`) against the general ones on its matrices
        H = C._restricted_hessian(lambda z: C._on_family(material, electric, a, None if electric is None else Dg, z), n)
        fz = lambda z: f(*C._family(a, None if electric is None else Dg, z))
        H0 = jax.hessian(fz)(jnp.zeros(7))
        for i, j in C._PAIRS:
            if i < n and j < n:
                assert abs(float(H[i, j] - H0[i, j])) <= 1e-13 * max(1.0, abs(float(H0[i, j]))), (i, j)
    srr, stt, _ = C.stress_parts(material, electric, a, D)
    hoop = C.hoop_stress(material, electric, a, D)
    # the reverse-mode stresses of the energy (jax.grad), independently of `_family`
    if material.principal:  # l_i dW/dl_i on principal axes, plus the dielectric's a_i dOmega_e/dA_ii
        gl = jax.grad(material.principal_energy)(a)
        ge = jax.grad(lambda X: electric.energy(X, Dg))(jnp.diag(a))
        expected = a[1] * (gl[1] + ge[1, 1]) - a[0] * (gl[0] + ge[0, 0])
    else:
        W = (lambda X: material.energy(X)) if electric is None else (lambda X: C.omega(material, electric, X, Dg))
        g = jax.grad(W)(jnp.diag(a))
        expected = a[1] * g[1, 1] - a[0] * g[0, 0]
    np.testing.assert_allclose(float(hoop), float(expected), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(float(stt - srr), float(hoop), rtol=1e-12, atol=1e-13)


SCENES = {
    "paper, thin": (egjax.make_scene(**SECTION_52),
                    [1.5, 3.0], 17),
    "consistent, alpha": (egjax.make_scene(Ro=1.5, P=0.05, V=0.3, Gv=3.0, Jm=20.0, alpha=0.2, beta=0.5),
                          [1.5, 3.0], 33),
    "mechanical, neo-Hookean": (egjax.make_scene(Ro=1.1, P=0.01, V=0.0, Gv=0.5, Jm=None), [1.5, 3.0], 17),
    "thick, compressed inner face": (egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=20.0), [1.5, 3.0], 65),
}


@pytest.mark.parametrize("name", list(SCENES))
def test_tabulated_residual_equals_outer_riccati(name):
    scene, etas, nodes = SCENES[name]
    m = jnp.array([2.0, 8.0, 20.0])
    ref = jax.jit(lambda s, st: egjax.OuterRiccati(rtol=1e-12).residual(s, st, m))
    tab = egjax.TabulatedRiccati(rtol=1e-12, nodes=nodes)
    fast = jax.jit(lambda s, st: tab.residual(s, st, m))
    for eta in etas:
        st = egjax.base_state(scene, float(egjax.path_gamma(scene, eta)), eta)
        r0, r1 = ref(scene, st), fast(scene, st)
        assert np.all(np.asarray(r0.ok)) and np.all(np.asarray(r1.ok)), (name, eta)
        np.testing.assert_allclose(np.asarray(r1.value), np.asarray(r0.value), rtol=1e-10)
        table = jax.jit(tab.table)(scene, st)
        # the table's Clenshaw-Curtis quadrature of Eq. 27 returns the state's inner pressure
        assert abs(float(table.pressure) - float(scene.P)) <= 1e-12 * max(1.0, float(table.stiffness))


def test_coarse_table_near_gent_locking_is_a_status_not_a_number():
    sc = egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.1, Jm=3.0)
    st = egjax.base_state(sc, float(egjax.path_gamma(sc, 1.5)), 1.5)
    assert float(st.locking) > 0.9
    m = jnp.array([2.0, 8.0])
    r = jax.jit(lambda s, t: egjax.TabulatedRiccati(nodes=17).residual(s, t, m))(sc, st)
    assert {egjax.status_name(c) for c in np.asarray(r.result)} == {"coarse_table"}
    assert not np.any(np.asarray(r.ok))
    ref = jax.jit(lambda s, t: egjax.OuterRiccati().residual(s, t, m))(sc, st)
    assert np.all(np.asarray(ref.ok))


def test_a_coarse_table_falls_back_to_a_finer_one_with_the_reference_root():
    sc = egjax.make_scene(Ro=2.0, P=-0.001, V=0.0, Gv=0.2, Jm=20.0)
    out = egjax.solve_points([sc], [8], method=egjax.TabulatedRiccati(nodes=17))
    assert out["stats_fallback"][0] == 1  # the 17-node table did not resolve this shell: 33 nodes did
    ref = egjax.solve_points([sc], [8], method=egjax.OuterRiccati())
    assert egjax.status_name(out["result"][0, 0]) == "ok" == egjax.status_name(ref["result"][0, 0])
    np.testing.assert_allclose(out["ratio"][0, 0], ref["ratio"][0, 0], rtol=1e-9)
    np.testing.assert_allclose(out["ratio"][0, 0], 0.40981, atol=5e-6)  # the thick shell's printed value


def test_batch_equals_points_alone_and_the_reference_method():
    sc = egjax.make_scene(**SECTION_52)
    Vs = np.array([0.1, 0.4, 0.7, 1.0])
    modes = np.arange(2, 13)
    batch = egjax.critical_ratios(sc, modes, Vs)
    ref = egjax.critical_ratios(sc, modes, Vs, method=egjax.OuterRiccati())
    np.testing.assert_array_equal(np.asarray(batch.critical.result), np.asarray(ref.critical.result))
    np.testing.assert_allclose(np.asarray(batch.critical.ratio), np.asarray(ref.critical.ratio), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(batch.critical.eta_end), np.asarray(ref.critical.eta_end), rtol=0)
    np.testing.assert_array_equal(np.asarray(batch.extreme.m), np.asarray(ref.extreme.m))
    for i, V in enumerate(Vs):
        one = egjax.critical_ratios(eqx.tree_at(lambda s: s.V, sc, jnp.asarray(V)), modes)
        np.testing.assert_array_equal(np.asarray(one.critical.result[0]), np.asarray(batch.critical.result[i]))
        np.testing.assert_allclose(np.asarray(one.critical.ratio[0]), np.asarray(batch.critical.ratio[i]), rtol=1e-10)


@pytest.mark.parametrize("n", [2, 3])
def test_the_error_norm_is_the_rms_over_the_full_symmetric_matrices(n):
    """The step control of the symmetric solve measures what a solve of the full Z would: for each
    state the RMS over its active modes of all n^2 entries of the error matrix (an off-diagonal
    entry counted twice), the largest over the states. Full matrices built here with NumPy."""
    from egjax._methods.tabulated_riccati import _norm, norm_weights

    rng = np.random.default_rng(n)
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    M, B = 5, 4
    err = rng.normal(size=(len(upper), M, B))
    active = rng.random((M, B)) < 0.6
    active[0] = True  # every state has an active mode
    per_state = []
    for b in range(B):
        total = 0.0
        for k in range(M):
            E = np.zeros((n, n))
            for t, (i, j) in enumerate(upper):
                E[i, j] = E[j, i] = err[t, k, b]
            total += np.sum(E**2) if active[k, b] else 0.0
        per_state.append(total / (n * n * active[:, b].sum() + 1.0))  # the norm's guard against no active mode
    expected = np.sqrt(max(per_state))
    got = float(_norm(norm_weights(n), jnp.asarray(active), jnp.asarray(err)))
    assert abs(got - expected) <= 1e-14 * expected, (got, expected)


def test_the_table_tail_estimates_its_interpolation_error_both_ways():
    """`StrohTable.tail` (the last two Chebyshev coefficients over the stiffness scale) is what
    decides `coarse_table`: it must follow the true interpolation error of the table in both
    directions (an estimate too small accepts a thick shell's coarse table, too large refuses a
    fine one). The true error: the n-node table against a 129-node table of the same state,
    evaluated with NumPy's Chebyshev series at 200 points. For geometric decay |c_k| ~ r^k the
    error is 2 r^2 / (1 - r^2) times the tail (0.02 ... 4 for r = 0.1 ... 0.8): asserted within
    [1e-3, 10]. The thick shell's 17- and 33-node tables are coarse (above the 1e-12 of
    `table_tol`), its 65-node table and the thin shell's 17-node table resolve their states."""
    x = np.linspace(-1.0, 1.0, 200)
    cases = [(egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=20.0), 3.0, (17, 33, 65), (True, True, False)),
             (egjax.make_scene(Ro=1.1, P=0.0, V=0.0, Gv=0.5, Jm=20.0), 3.0, (17,), (False,))]
    for sc, eta, ns, coarse in cases:
        st = egjax.base_state(sc, float(egjax.path_gamma(sc, eta)), eta)
        ref = jax.jit(egjax.TabulatedRiccati(nodes=129).table)(sc, st)
        exact = np.polynomial.chebyshev.chebval(x, np.asarray(ref.coef))  # (F, 200)
        for n, is_coarse in zip(ns, coarse, strict=True):
            t = jax.jit(egjax.TabulatedRiccati(nodes=n).table)(sc, st)
            err = np.max(np.abs(np.polynomial.chebyshev.chebval(x, np.asarray(t.coef)) - exact))
            err /= max(1.0, float(t.stiffness))
            tail = float(t.tail)
            assert (tail > 1e-12) == is_coarse, (float(sc.Ro), n, tail)
            if tail > 1e-13:  # above rounding: the estimate and the error within their band
                assert 1e-3 * tail <= err <= 10.0 * tail, (float(sc.Ro), n, tail, err)
            else:
                assert err <= 1e-12, (float(sc.Ro), n, tail, err)


def test_the_fallback_keeps_the_users_table_settings_and_refines_any_coarse_point():
    """The chain after a coarse table keeps the table tolerance and pole bound the user set (a
    finer table at the default 1e-12 would refuse what the user accepts), and `Auto.solve` redoes
    every point with a coarse mode, also where only one of its modes is coarse; points without
    one are not solved again (a solver stub that records what it is asked)."""
    first = egjax.TabulatedRiccati(nodes=17, table_tol=1e-9, blowup=50.0, rtol=1e-8)
    chain = egjax.Auto.chain(first)
    assert [type(m).__name__ for m in chain] == ["TabulatedRiccati", "TabulatedRiccati", "OuterRiccati"]
    assert [m.nodes for m in chain[:2]] == [33, 65]
    assert all(m.table_tol == 1e-9 for m in chain[:2]) and all(m.blowup == 50.0 for m in chain)
    assert all(m.integrator.rtol == 1e-8 for m in chain)
    assert egjax.Auto(table_tol=1e-9).choose([egjax.make_scene(Ro=2.0)]).table_tol == 1e-9
    coarse, ok = egjax.CODES.coarse_table, egjax.CODES.ok
    asked = []

    def solve(method, points):
        asked.append((getattr(method, "nodes", None), list(points)))
        res = np.full((len(points), 19), ok, np.int32)
        if method.nodes == 17:  # the first table: point 1 has one coarse mode of 19, point 2 all
            res[[i for i, p in enumerate(points) if p == 1], 7] = coarse
            res[[i for i, p in enumerate(points) if p == 2], :] = coarse
        return dict(result=res, ratio=np.full((len(points), 19), float(method.nodes)), stats_steps=np.ones(1))

    out = egjax.Auto.solve(first, 3, solve)
    assert asked == [(17, [0, 1, 2]), (33, [1, 2])]
    assert np.all(out["result"] == ok) and list(out["stats_fallback"]) == [2, 0, 0]
    np.testing.assert_array_equal(out["ratio"][:, 0], [17.0, 33.0, 33.0])
