"""Alternative bifurcation residuals behind the same interface agree where they work."""

import jax.numpy as jnp
import numpy as np

import egjax


def test_orthonormal_frame_agrees_with_outer_riccati():
    """The continuous-orthonormalisation frame is the outer-face impedance in homogeneous coordinates:
    same roots (to the refinement tolerance), no poles."""
    sc = egjax.make_scene(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1, convention="paper")
    modes = jnp.array([4, 5])
    a = egjax.critical_ratios(sc, modes)
    b = egjax.critical_ratios(sc, modes, method=egjax.OuterOrthonormal())
    assert np.all(np.asarray(b.critical.result) == 0)
    np.testing.assert_allclose(b.critical.eta, a.critical.eta, rtol=1e-8)
