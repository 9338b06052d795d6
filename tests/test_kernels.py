"""The compiled kernels of the search and the constitutive fast path they rely on.

- the invariants of the differentiation family (`family_invariants`) are the general invariants
  of the family's matrices (`invariants(*_family(...))`), for random points of the family;
- `prepared_like` (the shapes the residual kernel is built for before any state is prepared) is
  what `prepare_batch` makes;
- one trace of each kernel serves every lane count (the exported programs are shape-polymorphic):
  a search of one point and one of three points of the same structure trace each kernel at most
  once between them, and build more than one executable;
- a point searched in a batch of three agrees with the point searched alone, to the solver's
  tolerance (the batch shares the Riccati solve's steps), with the same statuses.
"""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scenes import SECTION_52

import egjax
from egjax import _constitutive as C, _programs
from egjax._energies import family_invariants, invariants


@pytest.mark.parametrize("electric", [False, True])
def test_family_invariants_are_the_invariants_of_the_familys_matrices(electric):
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = jnp.asarray(rng.uniform(0.5, 2.0, 3))
        Dg = jnp.asarray(np.r_[rng.normal(size=1), 0.0, rng.normal(size=1) * 0.1]) if electric else None
        z = jnp.asarray(rng.normal(size=7) * 0.3)
        fast = family_invariants(a, Dg, z)
        general = invariants(*C._family(a, Dg, z))
        for f, g in zip(fast, general, strict=True):
            if f is None:
                assert not electric
                continue
            np.testing.assert_allclose(float(f), float(g), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("V", [0.0, 0.3])
def test_prepared_like_is_what_prepare_batch_makes(V):
    sc = egjax.make_scene(Ro=1.5, V=V, Jm=20.0, beta=0.5, electric=V > 0)
    method = egjax.TabulatedRiccati(nodes=17)
    scenes = jax.tree.map(lambda x: jnp.stack([x, x, x]), egjax._api.canonical_scene(sc))
    st = egjax.base_state(sc, 1.0, 1.0)
    states = jax.tree.map(lambda x: jnp.stack([x, x, x]), st)
    made = jax.eval_shape(lambda: method.prepare_batch(scenes, states, jnp.ones(3, bool)))
    like = method.prepared_like(scenes, 3)
    assert set(made) == set(like)
    for k in made:
        assert made[k].shape == like[k].shape and made[k].dtype == like[k].dtype, k


def test_one_trace_per_kernel_serves_every_lane_count(monkeypatch):
    sc = egjax.make_scene(**SECTION_52)
    names = ("base_step", "stroh_tables", "residual")
    before = {k: _programs.TRACES.get(k, 0) for k in names}
    used: dict[str, set] = {k: set() for k in names}  # per kernel: the (program, lane shape) pairs the calls ran
    call = _programs.Bound.__call__

    def spy(self, *args, progress=None):
        prog, shapes = self.program(*args)
        used[self.name].add((prog.key, shapes))
        return call(self, *args, progress=progress)

    monkeypatch.setattr(_programs.Bound, "__call__", spy)
    one = egjax.critical_ratios(sc, [4, 5, 6], [0.8])
    three = egjax.critical_ratios(sc, [4, 5, 6], [0.7, 0.8, 0.9])
    for k in names:
        assert _programs.TRACES.get(k, 0) - before[k] <= 1, k  # traced here at most once (or loaded)
        # one program (one trace) per kernel ran every lane count: the single point on 4 bracket
        # lanes (a mode bucket of 4), the three points on 4 point lanes and 16 bracket lanes
        assert len({key for key, _ in used[k]}) == 1, k
        assert len({shapes for _, shapes in used[k]}) >= 2, k
    np.testing.assert_array_equal(np.asarray(one.critical.result[0]), np.asarray(three.critical.result[1]))
    np.testing.assert_allclose(np.asarray(one.critical.ratio[0]), np.asarray(three.critical.ratio[1]), rtol=1e-10)
    assert int(one.extreme.m[0]) == int(three.extreme.m[1]) == 4


def test_warmup_prepares_every_executable_the_solve_then_runs(monkeypatch):
    """`prepare_points` (`egjax warmup`) builds, without solving, every (kernel program, lane shape)
    that `solve_points` of the same scenes and modes then calls: a single point and a batch of
    three points (point lanes and bracket lanes)."""
    from egjax._api import prepare_points, solve_points

    prepared, ran = set(), set()
    program, call = _programs.Bound.program, _programs.Bound.__call__

    def spy_program(self, *args):
        prog, shapes = program(self, *args)
        prepared.add((self.name, prog.key, shapes))
        return prog, shapes

    def spy_call(self, *args, progress=None):
        prog, shapes = program(self, *args)
        ran.add((self.name, prog.key, shapes))
        return call(self, *args, progress=progress)

    sc = [egjax.make_scene(Ro=1.1, P=-0.001, V=V, Gv=0.5, Jm=20.0, beta=0.1, convention="paper")
          for V in (0.7, 0.8, 0.9)]
    for scenes in (sc[:1], sc):
        prepared.clear()
        ran.clear()
        monkeypatch.setattr(_programs.Bound, "program", spy_program)
        prepare_points(scenes, [4, 5, 6])
        monkeypatch.setattr(_programs.Bound, "program", program)
        monkeypatch.setattr(_programs.Bound, "__call__", spy_call)
        solve_points(scenes, [4, 5, 6])
        monkeypatch.setattr(_programs.Bound, "__call__", call)
        assert ran and ran <= prepared, (len(scenes), ran - prepared)


def test_show_progress_reports_the_building_of_programs_in_api_calls(capsys):
    """The Python API is silent by default; `egjax.programs.show_progress()` (or EGJAX_PROGRESS=1)
    reports each program it builds on stderr, and a caller's own callback still takes its place."""
    from egjax import programs

    def double(x):
        return {"y": 2.0 * x}

    x = jnp.arange(3.0)
    programs.run("progress_probe_silent", double, x)
    assert capsys.readouterr().err == ""
    try:
        programs.show_progress(True)
        out = programs.run("progress_probe_shown", double, x)
        err = capsys.readouterr().err
        assert "egjax: tracing progress_probe_shown" in err and np.array_equal(out["y"], 2.0 * np.arange(3.0))
        seen = []
        programs.run("progress_probe_own", double, x, progress=seen.append)
        assert capsys.readouterr().err == "" and any("progress_probe_own" in s for s in seen)
    finally:
        programs.show_progress(False)
    env = dict(os.environ, EGJAX_PROGRESS="1", EGJAX_CACHE="")
    code = ("import jax.numpy as jnp; from egjax import programs; "
            "programs.run('env_probe', lambda x: {'y': x}, jnp.ones(2))")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "egjax: tracing env_probe" in p.stderr, p.stderr
