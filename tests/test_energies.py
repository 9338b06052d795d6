"""A user's own energy: a material written as `strain_energy(I1)` runs through the whole
pipeline (base state, moduli by autodiff, critical search) with no modulus typed by hand."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

import egjax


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
