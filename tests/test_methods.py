"""Alternative bifurcation residuals behind the same interface agree where they work."""

import jax.numpy as jnp
import numpy as np
from scenes import SECTION_52

import egjax


def test_orthonormal_frame_agrees_with_outer_riccati():
    """The continuous-orthonormalisation frame is the outer-face impedance in homogeneous coordinates:
    same roots (to the refinement tolerance), no poles."""
    sc = egjax.make_scene(**SECTION_52)
    modes = jnp.array([4, 5])
    a = egjax.critical_ratios(sc, modes)
    b = egjax.critical_ratios(sc, modes, method=egjax.OuterOrthonormal())
    assert np.all(np.asarray(b.critical.result) == 0)
    np.testing.assert_allclose(b.critical.eta, a.critical.eta, rtol=1e-8)


def test_solver_by_name_is_the_solver_instance():
    """`Integrator(solver="Dopri8")` (the default's form: resolved when the program is traced) and
    `Integrator(solver=diffrax.Dopri8())` give the same residual to the last bit; an unknown name is
    refused, naming the argument and examples of what it accepts."""
    import diffrax
    import jax
    import pytest

    sc = egjax.make_scene(**SECTION_52)
    st = egjax.base_state(sc, egjax.path_gamma(sc, 1.3), 1.3)
    m = jnp.array([4.0, 5.0])
    by_name, by_object = (egjax.OuterRiccati(egjax.Integrator(solver=s, rtol=1e-9))
                          for s in ("Dopri8", diffrax.Dopri8()))
    assert egjax.OuterRiccati().integrator.solver == "Dopri8" and egjax.InnerRiccati().integrator.solver == "Tsit5"
    f = jax.jit(lambda meth: meth.residual(sc, st, m).value)
    np.testing.assert_array_equal(f(by_name), f(by_object))
    with pytest.raises(ValueError, match="solver must be a Diffrax adaptive solver or the name of one"):
        f(egjax.OuterRiccati(solver="Dopri9"))


def test_building_a_job_imports_no_solver_library():
    """Scenes, methods and searches are built, and a warm process loads its compiled program,
    without importing Diffrax or Optimistix (0.5 s of a warm command's start-up): they are imported
    only when a program is traced."""
    import subprocess
    import sys

    code = ("import sys, jax; jax.config.update('jax_enable_x64', True); import egjax, egjax.cli, egjax._api, "
            "egjax._sensitivity, egjax._sweep; egjax.make_scene(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=20.0, beta=0.1); "
            "egjax.OuterRiccati(rtol=1e-8); egjax.GrowthSearch(); egjax.InnerRiccati(); egjax.DeterminantShooting(); "
            "print(sorted(k for k in ('diffrax', 'optimistix', 'lineax') if k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
