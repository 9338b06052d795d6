"""Extreme-CGR derivatives (Eq. 63 at m_cr) and the (beta, J_m) sensitivity map.

Finite-difference steps: h = 1e-4 x |x|. The central difference's truncation error is ~h^2 f'''/6,
relative ~1e-9 here, and the forward solve's noise (~1e-11 relative at the default tolerances) adds
~1e-11/h ~ 1e-7 relative for beta ~ 0.1; 1e-6 relative agreement is therefore a real test.
J_m = 2 makes the Gent stiffening matter (d CGR/d J_m ~ 1e-6 at J_m = 20 on these states).
"""

import jax.numpy as jnp
import numpy as np
import pytest

import egjax

MODES = jnp.arange(3, 7)
BASE = dict(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=2.0, beta=0.1, convention="paper")


def _extreme(**kw):
    # the search of the sensitivities (the default method of `critical_ratios`), so that both sides
    # are the same residual
    sc = egjax.make_scene(**dict(BASE, **kw))
    return egjax.critical_ratios(sc, MODES).extreme


def test_extreme_gradient_matches_central_differences():
    es = egjax.extreme_sensitivity(egjax.make_scene(**BASE), MODES)
    assert egjax.status_name(es.result) == "ok"
    ext = _extreme()
    assert int(es.m) == int(ext.m[0])
    np.testing.assert_allclose(float(es.ratio), float(ext.ratio[0]), rtol=1e-12)
    for k in ("beta", "Jm", "V", "Gv"):
        h = 1e-4 * abs(BASE[k])
        fd = (float(_extreme(**{k: BASE[k] + h}).ratio[0]) - float(_extreme(**{k: BASE[k] - h}).ratio[0])) / (2 * h)
        assert abs(float(es.grad[k]) - fd) <= 1e-6 * abs(fd), (k, float(es.grad[k]), fd)


def test_gap_is_the_distance_to_the_runner_up_mode():
    sc = egjax.make_scene(**BASE)
    es = egjax.extreme_sensitivity(sc, MODES)
    ratios = np.sort(np.asarray(egjax.critical_ratios(sc, MODES).critical.ratio[0]))[::-1]
    np.testing.assert_allclose(float(es.gap), ratios[0] - ratios[1], rtol=1e-9)
    assert bool(es.near_tie) == (float(es.gap) < 1e-3 * float(es.ratio))
    tie = egjax.extreme_sensitivity(sc, MODES, tie_rtol=2 * float(es.gap) / float(es.ratio))
    assert bool(tie.near_tie)


def test_map_equals_pointwise_extreme_sensitivity():
    sc = egjax.make_scene(**BASE)
    betas, Jms = jnp.array([0.08, 0.12]), jnp.array([2.0])
    smap = egjax.sensitivity_map(sc, MODES, betas, Jms)
    assert smap.ratio.shape == (2, 1)
    for i, b in enumerate(betas):
        one = egjax.extreme_sensitivity(egjax.make_scene(**dict(BASE, beta=float(b))), MODES)
        # one batched search of the map's points against a search of this point alone: the points
        # of a batch share the Riccati solve's steps, so they agree to the solver's tolerance
        np.testing.assert_allclose(smap.ratio[i, 0], one.ratio, rtol=1e-10)
        np.testing.assert_allclose(smap.dratio_dbeta[i, 0], one.grad["beta"], rtol=1e-10)
        np.testing.assert_allclose(smap.dratio_dJm[i, 0], one.grad["Jm"], rtol=1e-10)
        assert int(smap.m[i, 0]) == int(one.m)


def test_map_without_bifurcation_is_nan_with_status():
    """Paper convention at Vbar = 0.1 (Gv = 0.5): no root up to eta = 20 for any mode."""
    smap = egjax.sensitivity_map(egjax.make_scene(**dict(BASE, V=0.1)), MODES, [0.08, 0.12], [2.0], eta_max=20.0)
    assert all(egjax.status_name(c) == "no_bifurcation" for c in np.asarray(smap.result).ravel())
    assert np.all(np.isnan(smap.dratio_dbeta)) and np.all(np.isnan(smap.dratio_dJm)) and np.all(np.isnan(smap.ratio))


def test_map_refuses_scenes_without_beta_or_Jm():
    with pytest.raises(ValueError, match="electric"):
        egjax.sensitivity_map(egjax.make_scene(**dict(BASE, V=0.0, convention="consistent"), electric=False), MODES,
                              [0.1], [2.0])
    with pytest.raises(ValueError, match="Gent"):
        egjax.sensitivity_map(egjax.make_scene(**dict(BASE, Jm=None)), MODES, [0.1], [2.0])
    with pytest.raises(ValueError, match="Jms"):
        egjax.sensitivity_map(egjax.make_scene(**BASE), MODES, [0.1], [-1.0])
