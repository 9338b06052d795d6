"""The energy registry is the one place that names an energy: every registered material and
dielectric, built from the Python API (`make_scene(material=name, ...)`), from the command line's
flags and from a sweep's TOML tables, gives bitwise the same critical ratio at one scene; and the
policy the command line and sweeps take from the library (the default scene, the solver defaults)
is what the library does.

The scene: the thick shell of the reproduction report (Ro = 2, Gv = 0.2, no pressure; Vbar = 0 for
the materials, whose mechanics differ, Vbar = 0.05 with the Gent material for the dielectrics),
mode 8, rtol 1e-8. Each route builds the same scene through the registry, so it runs the same
compiled program with the same numbers: the results must be equal to the last bit, and different
energies must give different numbers (a route that dropped a parameter would not).
"""

import argparse
import json

import jax
import numpy as np
import pytest

import egjax
from egjax import cli

COMMON = dict(Ro=2.0, P=0.0, Gv=0.2)
MODE, RTOL = 8, 1e-8
# the default suite keeps one material with terms (Ogden), Gent and two dielectrics; the others
# (same code paths, other parameters) run with -m slow
_DEFAULT_CASES = {("material", "gent"), ("material", "ogden"), ("dielectric", "paper"), ("dielectric", "saturating")}
CASES = [c if c[:2] in _DEFAULT_CASES else pytest.param(*c, marks=pytest.mark.slow)
         for c in [("material", name, 0.0) for name in egjax.MATERIALS] + [("dielectric", name, 0.05)
                                                                           for name in egjax.DIELECTRICS]]


def _examples(entry) -> dict:
    return {p.key: p.example for p in entry.params}


def _api(kind, name, V):
    entry = (egjax.MATERIALS if kind == "material" else egjax.DIELECTRICS)[name]
    sc = egjax.make_scene(**COMMON, V=V, **{kind: name}, **_examples(entry))
    s = egjax.SolverSettings(rtol=RTOL)
    sol = egjax.critical_ratios(sc, [MODE], method=s.impedance_method([sc]), search=s.growth_search())
    return float(sol.critical.ratio[0, 0]), egjax.status_name(sol.critical.result[0, 0])


def _flags(kind, name, V):
    entry = (egjax.MATERIALS if kind == "material" else egjax.DIELECTRICS)[name]
    argv = ["cgr", "--Ro", "2", "--P", "0", "--Gv", "0.2", "--V", repr(V), "--modes", str(MODE), "--rtol", repr(RTOL),
            f"--{kind}", name, "--json", "-q"]
    terms = [p for p in entry.params if p.terms]
    for p in entry.params:
        if not p.terms:
            argv += [p.flag, repr(p.example)]
    if terms:  # one flag for all term lists: --ogden MU1:ALPHA1,MU2:ALPHA2
        groups = [":".join(repr(p.example[i]) for p in terms) for i in range(len(terms[0].example))]
        argv += [f"--{name}", ",".join(groups)]
    return argv


def _toml(kind, name, V, path):
    entry = (egjax.MATERIALS if kind == "material" else egjax.DIELECTRICS)[name]
    table = "\n".join(f"{p.field} = {json.dumps(p.example)}" for p in entry.params)
    path.write_text(f"[scene]\nRo = 2.0\nP = 0.0\nGv = 0.2\nV = {V!r}\n[grid]\nm = [{MODE}]\n[{kind}]\n"
                    f'name = "{name}"\n{table}\n[output]\npath = "{name}.nc"\n[solver]\nrtol = {RTOL!r}\n')
    return path


@pytest.mark.parametrize("kind,name,V", CASES)
def test_api_flags_and_sweep_give_bitwise_equal_results(kind, name, V, tmp_path, capsys):
    ratio, status = _api(kind, name, V)
    assert status == "ok", (kind, name, status)
    assert cli.main(_flags(kind, name, V)) == 0
    out = json.loads(capsys.readouterr().out)
    by_flags = out["results"][0]["modes"][0]["ratio"]
    assert out["scene"][kind]["name"] == name  # the record says which energy it was
    ds = egjax.sweep(_toml(kind, name, V, tmp_path / "s.toml"), devices=jax.devices()[:1], progress=False)
    by_toml = float(ds["ratio"].values.ravel()[0])
    assert by_flags == ratio and by_toml == ratio, (kind, name, ratio, by_flags, by_toml)
    _SEEN[(kind, name)] = ratio


_SEEN: dict = {}


def test_every_energy_changes_the_answer():
    """The registered materials give different critical ratios (so do the dielectrics): a route
    that dropped an energy's parameters, or the energy, would show up as two equal numbers."""
    if len(_SEEN) < 2:  # the cases run (all with -m slow, four in the default suite)
        pytest.skip("needs the parametrised cases of this file first")
    mats = [v for (k, _), v in _SEEN.items() if k == "material"]
    diels = [v for (k, _), v in _SEEN.items() if k == "dielectric"]
    assert len(set(mats)) == len(mats) and len(set(diels)) == len(diels)


def test_every_flag_and_key_of_the_registry_is_offered():
    """Each scalar parameter is a flag of the scene's subcommands and a [scene]/[grid] key of a
    sweep; each energy with term lists has its own flag (`--ogden`); the docs' table lists every
    entry."""
    from egjax._energies._registry import table_markdown
    from egjax._sweep.config import scene_keys

    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    cgr = sub.choices["cgr"].format_help()
    for entry in (*egjax.MATERIALS.values(), *egjax.DIELECTRICS.values()):
        assert f"`{entry.name}`" in table_markdown()
        for p in entry.params:
            if p.terms:
                assert f"--{entry.name}" in cgr
            else:
                assert p.flag in cgr and p.key in scene_keys()


def test_solver_defaults_are_the_solvers_own():
    """`SolverSettings()` (the command line's and sweeps' defaults) builds the default method and
    the default search but for the root tolerance, which follows `refine_rtol`."""
    s = egjax.SolverSettings()
    search, default = s.growth_search(), egjax.GrowthSearch()
    assert s.impedance_method().rtol == egjax.OuterRiccati().rtol == egjax._settings.RTOL
    # "auto": the default method of the scenes solved (the table size from the thickest shell)
    assert s.method == "auto" and type(s.impedance_method()) is egjax.TabulatedRiccati
    thin, mid, thick = egjax.make_scene(Ro=1.1), egjax.make_scene(Ro=1.4), egjax.make_scene(Ro=2.0)
    assert s.impedance_method([thin]) == egjax.default_method([thin], rtol=s.rtol)
    nodes = [s.impedance_method(scs).nodes for scs in ([thin], [thin, mid], [thin, thick])]
    assert nodes == [17, 33, 65]
    assert type(egjax.SolverSettings(method="outer_riccati").impedance_method()) is egjax.OuterRiccati
    assert (search.n_scan, search.eta_max) == (default.n_scan, default.eta_max)
    assert search.rtol == egjax.refine_rtol(s.rtol) == min(s.rtol, 1e-9) / 10
    assert egjax.refine_rtol(1e-6) == 1e-10 and egjax.refine_rtol(1e-12) == 1e-13


def test_the_default_scene_bifurcates_at_its_documented_mode():
    """`egjax cgr` without flags computes the default scene: in the default convention every mode
    2-20 bifurcates, and the extreme is at `DEFAULT_SCENE.m_cr` (the reason it was chosen,
    `egjax._scenes`). (Its pull-in voltage, 0.48419, is checked against the reference model in
    `test_atlas.py`: `PULL_IN` there is this shell.)"""
    sc = egjax.DEFAULT_SCENE.scene()
    assert sc.convention.name == "consistent" and sc.electric is not None
    lo, hi = egjax.DEFAULT_SCENE.modes
    sol = egjax.critical_ratios(sc, list(range(lo, hi + 1)))
    assert {egjax.status_name(c) for c in np.asarray(sol.critical.result[0])} == {"ok"}
    assert int(sol.extreme.m[0]) == egjax.DEFAULT_SCENE.m_cr and float(sol.extreme.gap[0]) > 1e-4


def test_a_new_energy_is_one_class_and_one_registry_entry(monkeypatch, tmp_path, capsys):
    """The recipe of docs/energies.md: a Yeoh material (a class) and its entry in `MATERIALS` are
    all it takes for `make_scene`, the command line (`--material yeoh --yeoh-c`) and sweep configs
    (`[material] name = "yeoh"`, `yeoh_c` in [grid]) to know it. At c = 0 its energy is the
    neo-Hookean one: the base state from the command line equals the neo-Hookean one to 1e-12."""
    import equinox as eqx
    import jax.numpy as jnp
    from jaxtyping import Array, Float

    from egjax._energies import Energy, Parameter
    from egjax._sweep.points import point_scene

    class Yeoh(egjax.AbstractMaterial):
        c: Float[Array, ""] = eqx.field(converter=jnp.asarray)

        def strain_energy(self, I1):
            return 0.5 * (I1 - 3.0) + self.c * (I1 - 3.0) ** 2

    entry = Energy("yeoh", Yeoh, "Yeoh", "(I1 - 3)/2 + c (I1 - 3)^2",
                   (Parameter("yeoh_c", "the quartic coefficient c", field="c", allowed="a number >= 0",
                              ok=lambda x: x >= 0, example=0.05),))
    monkeypatch.setitem(egjax.MATERIALS, "yeoh", entry)
    sc = egjax.make_scene(Ro=1.5, material="yeoh", yeoh_c=0.05)
    assert isinstance(sc.material, Yeoh) and float(sc.material.c) == 0.05
    assert cli.main(["base", "--material", "yeoh", "--yeoh-c", "-1"]) == 2
    assert "--yeoh-c must be a number >= 0" in capsys.readouterr().err
    assert cli.main(["base", "--material", "yeoh"]) == 2 and "needs --yeoh-c" in capsys.readouterr().err
    common = ["base", "--Ro", "1.5", "--P", "0.05", "--V", "0", "--gamma", "1.2", "--eta", "1.1", "--json", "-q"]
    assert cli.main([*common, "--material", "yeoh", "--yeoh-c", "0"]) == 0
    yeoh = json.loads(capsys.readouterr().out)
    assert cli.main([*common, "--material", "neo-hookean"]) == 0
    nh = json.loads(capsys.readouterr().out)
    assert yeoh["scene"]["material"] == {"name": "yeoh", "yeoh_c": 0.0}
    assert abs(yeoh["lambda_i"] - nh["lambda_i"]) <= 1e-12 * nh["lambda_i"]
    cfg = egjax.load_sweep_config(dict(grid=dict(m=[8], yeoh_c=[0.0, 0.05]), material=dict(name="yeoh"),
                                       output=dict(path=str(tmp_path / "y.nc"))))
    assert [float(point_scene(p).material.c) for p in cfg.points()] == [0.0, 0.05]
    with pytest.raises(egjax.ConfigError, match="grid.yeoh_c must be a number >= 0"):
        egjax.load_sweep_config(dict(grid=dict(m=[8], yeoh_c=[-1.0]), material=dict(name="yeoh"),
                                     output=dict(path=str(tmp_path / "y.nc"))))


def test_a_default_changed_in_its_one_place_reaches_every_reader():
    """The default scene is written once (`egjax._defaults.SCENE`). Changed there (in a fresh
    process, before egjax reads it), every reader follows: `make_scene()`, `egjax.sensitivity`'s
    keyword default, `DEFAULT_SCENE`, the `--help` of every subcommand with scene flags, a sweep
    config's `[scene]`, and the registry's default beta; and so does the default tolerance
    (`_defaults.RTOL`: every method's `Integrator`, `SolverSettings`, `cgr --rtol`); here, in
    this process, docs/sweeps.md's table of `[scene]` defaults is the scene's."""
    import pathlib
    import re
    import subprocess
    import sys

    code = """
import egjax._defaults as d
d.SCENE.update(Ro=3.25, beta=0.375)
d.RTOL = 2.5e-9
import inspect, json, egjax
from egjax import cli
from egjax._settings import SolverSettings
from egjax._sweep.config import load_sweep_config
subs = cli.build_parser()._subparsers._group_actions[0].choices
helps = {n: " ".join(s.format_help().split()) for n, s in subs.items()}
cfg = load_sweep_config(dict(grid=dict(V=[0.1], m=[8]), output=dict(path="x.nc")))
print(json.dumps(dict(make=float(egjax.make_scene().Ro), beta=float(egjax.make_scene().electric.beta),
    sens=inspect.signature(egjax.sensitivity).parameters["Ro"].default, ref=egjax.DEFAULT_SCENE.params["Ro"],
    sweep=cfg.scene["Ro"], registry=egjax.DIELECTRICS["paper"].params[1].default,
    rtol=[egjax.Integrator().rtol, SolverSettings().rtol, egjax.OuterRiccati().integrator.rtol],
    rtol_help="(default: 2.5e-09)" in helps["cgr"].split("--rtol RTOL")[-1][:300],
    helps={n: ("(default: 3.25)" in h) for n, h in helps.items() if "--Ro RO" in h})))
"""
    import json

    out = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    helps = out.pop("helps")
    assert out == dict(make=3.25, beta=0.375, sens=3.25, ref=3.25, sweep=3.25, registry=0.375,
                       rtol=[2.5e-9] * 3, rtol_help=True), out
    assert set(helps) == {"base", "limits", "critical", "events", "cgr", "sensitivity"} and all(helps.values()), helps
    # the docs' table of sweep defaults: the default scene's values
    text = (pathlib.Path(__file__).resolve().parent.parent / "docs" / "sweeps.md").read_text()
    rows = dict(re.findall(r"^\| (?:`\[scene\]`)? *\| `(\w+)` \| [^|]+ \| `?\"?([\w.]+)\"?`? \|$", text, re.M))
    for k, v in egjax.DEFAULT_SCENE.params.items():
        assert rows[k] == str(v), (k, rows.get(k), v)


# one choice per rule of `check_choice`: (material, dielectric, flags, config patch, the key refused)
CHOICES = [
    ("rule 1: a key the energies do not take", ["--c2", "0.2"], dict(scene=dict(c2=0.2)), "c2"),
    ("rule 2: a required parameter missing", ["--material", "mooney-rivlin"], dict(material=dict(name="mooney-rivlin")),
     "c2"),
    ("rule 3: J_m = inf for Gent", ["--material", "gent", "--Jm", "inf"],
     dict(material=dict(name="gent"), scene=dict(Jm="inf")), "Jm"),
    ("rule 4: paper convention, another coupling", ["--dielectric", "k6", "--gamma6", "0.1", "--convention", "paper"],
     dict(dielectric=dict(name="k6", gamma6=0.1), scene=dict(convention="paper")), "convention"),
    ("rule 5: alpha without K4", ["--dielectric", "saturating", "--d-sat", "0.5", "--alpha", "0.1"],
     dict(dielectric=dict(name="saturating", d_sat=0.5), scene=dict(alpha=0.1)), "alpha"),
]


@pytest.mark.parametrize("what, flags, patch, key", CHOICES, ids=[c[0] for c in CHOICES])
def test_each_energy_rule_is_stated_once_and_both_fronts_refuse_by_it(what, flags, patch, key, capsys, monkeypatch,
                                                                      tmp_path):
    """The command line and a sweep's config refuse the same choice of energies through the one
    `check_choice` (each naming the parameter its own way): a spy on it sees both refusals, by
    the same key (the fronts refuse through it, not through a rule of their own)."""
    from egjax._energies import _registry

    assert cli.main(["base", *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    cfg = dict(scene=dict(Gv=0.5), grid=dict(V=[0.1], m=[3]), output=dict(path=str(tmp_path / "x.nc")))
    for k, v in patch.items():
        cfg[k] = dict(cfg.get(k, {}), **v)
    with pytest.raises(egjax.ConfigError) as e:
        egjax.load_sweep_config(cfg)
    seen = []
    real = _registry.check_choice

    def spy(*a, **kw):
        try:
            return real(*a, **kw)
        except egjax.ChoiceError as err:
            seen.append(err.key)
            raise

    monkeypatch.setattr(_registry, "check_choice", spy)
    monkeypatch.setattr(egjax, "check_choice", spy)
    monkeypatch.setattr("egjax._sweep.config.check_choice", spy)
    cli.main(["base", *flags])
    with pytest.raises(egjax.ConfigError):
        egjax.load_sweep_config(cfg)
    assert seen == [key, key], (seen, err, e.value)


def _same_tree(a, b) -> bool:
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    if jax.tree.structure(a) != jax.tree.structure(b):
        return False
    return all(np.array_equal(x, y) for x, y in zip(la, lb, strict=True))


def test_scene_params_is_the_inverse_of_make_scene_for_every_energy():
    """`make_scene(**scene_params(s))` rebuilds s (same tree, equal leaves) for every registered
    material and dielectric (their example values), without field, under both conventions, and
    for a user's own energy (kept as the object); the flat form names the energies as the
    registry does."""
    scenes = [egjax.make_scene(V=0.0), egjax.make_scene(Jm=None), egjax.make_scene(convention="paper", V=0.3)]
    for entry in egjax.MATERIALS.values():
        scenes.append(egjax.make_scene(material=entry.name, **{p.key: p.example for p in entry.params}))
    for entry in egjax.DIELECTRICS.values():
        scenes.append(egjax.make_scene(dielectric=entry.name, V=0.2, **{p.key: p.example for p in entry.params}))
    user = egjax.energy_from_function(lambda I1, I2, c: (I1 - 3.0) / 2 + c * (I2 - 3.0), c=0.0)
    scenes.append(egjax.make_scene(material=user, V=0.0))
    for s in scenes:
        flat = egjax.scene_params(s)
        assert _same_tree(egjax.make_scene(**flat), s), flat
    flat = egjax.scene_params(egjax.make_scene(material="mooney-rivlin", c2=0.2, dielectric="k6", gamma6=0.1))
    assert (flat["material"], flat["c2"], flat["dielectric"], flat["gamma6"], flat["Jm"]) == (
        "mooney-rivlin", 0.2, "k6", 0.1, None)
    assert egjax.scene_params(egjax.DEFAULT_SCENE)["material"] == "gent"


def test_a_key_s_values_come_from_the_table_of_the_energy_that_takes_it(tmp_path):
    """Ogden's exponents (`[material] alpha = [...]`) and the coupling's alpha (`[dielectric]
    alpha`) share a field name: the energy rules read each from its own table (the dielectric's
    alpha was once read from the Ogden table, a list, and the config ended in a TypeError)."""
    cfg = dict(scene=dict(Gv=0.5), grid=dict(V=[0.1], m=[3]), output=dict(path=str(tmp_path / "o.nc")),
               material=dict(name="ogden", mu=[1.0], alpha=[2.0]), dielectric=dict(name="paper", alpha=0.1, beta=0.2))
    assert egjax.load_sweep_config(cfg).dielectric == dict(name="paper", alpha=0.1, beta=0.2)
    cfg["dielectric"] = dict(name="k6", alpha=0.1, gamma6=0.1)
    cfg["scene"]["convention"] = "paper"  # rule 4 still holds with the Ogden table beside it
    with pytest.raises(egjax.ConfigError, match=r"\[dielectric\] k6: the paper convention"):
        egjax.load_sweep_config(cfg)
