"""A scene keeps the physics the call asks for (no silent model reduction): explicit electric
parameters keep the coupling at V = 0, and an operation that needs a field refuses a scene
without one instead of solving the mechanical problem."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import egjax
from egjax._scene import require_electric


def test_explicit_electric_parameters_keep_the_coupling_at_zero_voltage():
    assert isinstance(egjax.make_scene(Ro=2.0, V=0.0, beta=0.5).electric, egjax.Electric)
    assert isinstance(egjax.make_scene(Ro=2.0, V=0.0, alpha=0.2).electric, egjax.Electric)
    assert egjax.make_scene(Ro=2.0, V=0.0, dielectric="k6", gamma6=0.1).electric is not None
    assert float(egjax.make_scene(V=0.0, beta=0.5).electric.beta) == 0.5
    # nothing electric asked for: the mechanical model (4x4 Stroh system)
    assert egjax.make_scene(Ro=2.0, V=0.0).electric is None
    assert egjax.make_scene(Ro=2.0, V=0.0, beta=0.5, electric=False).electric is None
    # None decides by the voltage alone (the command line's and the sweeps' V = 0 points)
    assert egjax.make_scene(Ro=2.0, V=0.0, beta=0.5, electric=None).electric is None
    assert egjax.make_scene(Ro=2.0, V=0.1, electric=None).electric is not None
    with pytest.raises(ValueError, match="electric must be"):
        egjax.make_scene(electric="yes")


def test_the_kept_coupling_is_inert_at_zero_voltage_and_acts_above_it():
    """At V = 0 the field constant is 0, so the electric scene's pressure-stretch relation
    (Eq. 27) is the mechanical one; at V > 0 it is not."""
    lam = jnp.linspace(1.05, 2.0, 7)
    P = lambda sc: np.asarray(jax.vmap(lambda li: egjax.pressure_voltage(sc, li, 1.1, 1.2))(lam))
    mech, elec = egjax.make_scene(Ro=2.0, V=0.0), egjax.make_scene(Ro=2.0, V=0.0, beta=0.5)
    np.testing.assert_allclose(P(elec), P(mech), rtol=1e-13, atol=1e-15)
    assert np.max(np.abs(P(egjax.make_scene(Ro=2.0, V=0.3, beta=0.5)) - P(mech))) > 1e-3


def test_operations_that_need_a_field_refuse_a_mechanical_scene():
    mech = egjax.make_scene(Ro=2.0, V=0.0)
    with pytest.raises(ValueError, match="electric coupling"):
        require_electric(mech, 'branch(..., along="V")')
    require_electric(egjax.make_scene(Ro=2.0, V=0.0, beta=0.5), "a trace along V")  # no error
    with pytest.raises(ValueError, match="V must be 0 in a scene without electric coupling"):
        egjax.Scene(Ro=2.0, P=0.0, V=0.1, Gv=0.5)
    with pytest.raises(ValueError, match="electric coupling"):
        egjax.critical_ratios(mech, [3], voltages=[0.1])


def test_a_branch_along_the_voltage_refuses_a_mechanical_scene():
    with pytest.raises(ValueError, match="electric coupling"):
        egjax.limit_points(egjax.make_scene(Ro=2.0, V=0.0), along="V")


def test_a_reference_scene_is_taken_where_a_scene_is():
    """`egjax.DEFAULT_SCENE` (a named reference scene) goes where a Scene goes, as its `.scene()`:
    the same base state and critical ratio; anything else is a TypeError naming what is expected."""
    ref, sc = egjax.DEFAULT_SCENE, egjax.DEFAULT_SCENE.scene()
    a, b = egjax.base_state(ref, 1.2, 1.1), egjax.base_state(sc, 1.2, 1.1)
    assert float(a.lam_i) == float(b.lam_i) and int(a.result) == int(b.result) == 0
    ra, rb = egjax.critical_ratios(ref, [8]), egjax.critical_ratios(sc, [8])
    assert float(ra.critical.ratio[0, 0]) == float(rb.critical.ratio[0, 0])
    with pytest.raises(TypeError, match="scene must be an egjax.Scene"):
        egjax.critical_ratios(dict(Ro=2.0), [8])


def test_importing_egjax_keeps_a_callers_explicit_float32_and_switches_the_defaults():
    """What docs/api.md says `import egjax` changes (in a fresh process, whose JAX starts at
    float32): a caller's explicitly float32 arrays and the functions jitted on them stay float32,
    arrays without a dtype become float64, and egjax's own numbers are float64."""
    import subprocess
    import sys

    code = ("import jax, jax.numpy as jnp\n"
            "x = jnp.ones(3, jnp.float32); f = jax.jit(lambda v: 2 * v + 1.0)\n"
            "before = (str(jnp.ones(3).dtype), str(f(x).dtype))\n"
            "import egjax\n"
            "after = (str(jnp.ones(3).dtype), str(f(x).dtype), str(jnp.ones(2, jnp.float32).dtype),"
            " str(egjax.make_scene(Ro=1.5).Ro.dtype))\n"
            "print(before, after)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "('float32', 'float32') ('float64', 'float32', 'float32', 'float64')", out
