"""The notebooks: each `.ipynb` is paired with its jupytext percent script (one source of truth,
the cells must agree), and each executes in a Jupyter kernel at its small size (EGJAX_NB_SMALL=1),
drawing its figures inline (image/png outputs); the numbers behind each picture, as the notebook
prints them, are recomputed here through the API (`CHECKS`: at least one per picture), and the
committed outputs carry no warnings, machine paths or progress bars."""

import pathlib
import re

import jax.numpy as jnp
import jupytext
import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient
from scenes import SECTION_52

DIR = pathlib.Path(__file__).resolve().parent.parent / "notebooks"
NAMES = ("quickstart", "phase_diagram", "sensitivity_inverse_design", "your_own_energy", "load_paths")


def _cells(nb):
    return [(c.cell_type, c.source.strip()) for c in nb.cells]


def test_every_script_has_its_notebook():
    assert {p.stem for p in DIR.glob("*.py")} == {p.stem for p in DIR.glob("*.ipynb")} >= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_notebook_and_script_agree(name):
    """`jupytext --sync notebooks/NAME.ipynb` restores the pairing after an edit of either file."""
    script = jupytext.read(DIR / f"{name}.py")
    notebook = nbformat.read(DIR / f"{name}.ipynb", as_version=4)
    assert _cells(script) == _cells(notebook), f"notebooks/{name}.ipynb and .py differ: run jupytext --sync"
    assert "py:percent" in notebook.metadata.get("jupytext", {}).get("formats", "")


def _stdout(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                   if o.get("output_type") == "stream" and o.get("name") == "stdout")


def _num(pattern: str, text: str) -> list[tuple[float, ...]]:
    """Every match of `pattern` (groups: numbers) in `text`, as float tuples; at least one."""
    found = [tuple(float(g) for g in m.groups()) for m in re.finditer(pattern, text)]
    assert found, f"no line matching {pattern!r} in the notebook's output"
    return found


def _close(printed: float, fresh: float, rtol: float = 1e-9):
    assert abs(printed - fresh) <= rtol * abs(fresh) + 1e-12, (printed, fresh)


def _check_quickstart(out: str):
    import egjax

    scene = egjax.make_scene(**SECTION_52)
    # picture 1, the base state through the thickness
    (li, lo), = _num(r"lambda_i = ([\d.]+) lambda_o = ([\d.]+)", out)
    st = egjax.base_state(scene, 1.2, 1.1)
    _close(li, float(st.lam_i), rtol=1e-10)
    _close(lo, float(st.lam_o), rtol=1e-10)
    # picture 2, the voltage branch of an electric scene at V = 0 and its pull-in fold
    (V, lam), = _num(r"pull-in fold: Vbar = ([\d.]+) at lambda_i = ([\d.]+)", out)
    fold = egjax.limit_points(egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.5, Jm=None, beta=0.5), along="V")[0]
    assert fold["status"] == "ok"
    assert abs(V - fold["V"]) < 1e-8 and abs(lam - fold["lambda_i"]) < 1e-8
    assert 0.3 < V < 0.6 and lam > 1.3  # a pull-in, not the vertical line of a mechanical scene
    # picture 3, the critical ratios per mode: the printed extreme CGR per voltage
    printed = _num(r"Vbar=([\d.]+): extreme CGR ([\d.]+) at m=(\d+)", out)
    sol = egjax.critical_ratios(scene, modes=jnp.arange(2, 7), voltages=jnp.array([v for v, _, _ in printed]))
    for (v, r, m), rf, mf in zip(printed, np.asarray(sol.extreme.ratio), np.asarray(sol.extreme.m), strict=True):
        assert int(m) == int(mf) and abs(r - rf) <= 5e-9, (v, r, rf)
    # picture 4, the mode shape of m = 4 at Vbar = 0.8
    (K,), = _num(r"K_uv = ([-\d.e]+)", out)
    ms = egjax.mode_shape(scene, float(sol.critical.eta[1, 2]), 4)
    _close(K, float(ms.K_uv), rtol=1e-8)


def _check_phase_diagram(out: str):
    import egjax

    # picture 1, the (Vbar, m) map: the extreme CGR per voltage of the sweep
    printed = _num(r"Vbar = ([\d.]+): extreme CGR ([\d.]+) at m_cr = (\d+)", out)
    scene = egjax.make_scene(**SECTION_52)
    sol = egjax.critical_ratios(scene, modes=[3, 4, 5], voltages=[v for v, _, _ in printed])
    for (v, r, m), rf, mf in zip(printed, np.asarray(sol.extreme.ratio), np.asarray(sol.extreme.m), strict=True):
        assert int(m) == int(mf) and abs(r - rf) <= 5e-7, (v, r, rf)
    # picture 2, the consistent model where it bifurcates
    (r, m), = _num(r"Gv = 0.2: ([\d.]+) at m = (\d+)", out)
    sol = egjax.critical_ratios(egjax.make_scene(Ro=2.0, P=0.0, V=0.0, Gv=0.2, Jm=20.0), modes=[6, 7, 8, 9])
    assert int(m) == int(sol.extreme.m[0])
    _close(r, float(sol.extreme.ratio[0]), rtol=1e-10)


def _check_sensitivity_inverse_design(out: str):
    import egjax

    base = dict(Ro=1.1, P=-0.001, V=0.8, Gv=0.5, Jm=2.0, beta=0.1, convention="paper")
    # the map is not drawn at the small size; the last picture: the design beta and its ratio
    (r0, m), = _num(r"extreme CGR ([\d.]+) at m = (\d+)", out)
    (beta, r, target), = _num(r"beta = ([\d.]+) gives eta/gamma = ([\d.]+) \(target ([\d.]+)\)", out)
    assert abs(target - (r0 + 0.01)) < 1e-9
    fresh, code = egjax.critical_ratio(egjax.make_scene(**dict(base, beta=beta)), int(m))
    assert int(code) == 0 and abs(float(fresh) - target) < 2e-9


def _check_your_own_energy(out: str):
    import egjax

    common = dict(Ro=2.0, P=0.0, V=0.0, Gv=0.2)
    nh, mr = egjax.Scene(**common, material=egjax.NeoHookean()), egjax.Scene(**common, material=egjax.MooneyRivlin(0.2))
    # picture 1, the pressure-stretch curves: the neo-Hookean point is the base state at that pressure
    (P,), = _num(r"neo-Hookean: Pbar = ([-\d.]+) at lambda_i = 1.5", out)
    st = egjax.base_state(egjax.Scene(**dict(common, P=P), material=egjax.NeoHookean()), 1.2, 1.1)
    assert int(st.result) == 0 and abs(float(st.lam_i) - 1.5) < 1e-8
    # picture 2, the critical ratios per mode: the printed extreme CGR
    for name, sc in (("neo-Hookean", nh), ("Mooney-Rivlin c2 = 0.2", mr)):
        (r, m), = _num(re.escape(name) + r": extreme CGR ([\d.]+) at m = (\d+)", out)
        sol = egjax.critical_ratios(sc, [6, 8])
        assert int(m) == int(sol.extreme.m[0]) and abs(r - float(sol.extreme.ratio[0])) <= 5e-9


def _check_load_paths(out: str):
    import egjax

    # picture 1, external-pressure buckling against the thickness: the printed first mode and
    # pressure of each shell, the pressure as 4 (h/R)^2 times the printed factor
    line = r"Ro = ([\d.]+): h/R = [\d.]+, first wrinkling m = (\d+) at Pbar = ([-\d.]+) = ([\d.]+) x"
    for Ro, m, P, f in _num(line, out):
        h, R = Ro - 1.0, (1.0 + Ro) / 2.0
        path = egjax.critical_loads(egjax.make_scene(Ro=Ro, V=0.0, Jm=None), "P", [int(m) - 1, int(m), int(m) + 1],
                                    load_max=-4.0 * 4.0 * (h / R) ** 2)
        assert path.first["m"] == int(m) and abs(P - path.first["load"]) <= 5e-9, (Ro, path.first)
        assert abs(f - path.first["load"] / (-4.0 * (h / R) ** 2)) <= 5e-7
    # picture 2, the balloon: the printed pull-in is limit_points' fold, the first event m = 2
    # before it is the reference method's root
    sc = egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=0.0)
    (V_fold,), = _num(r"fold +Vbar = ([\d.]+) lambda_i = 1\.7", out)
    assert abs(V_fold - egjax.limit_points(sc, "V")[0]["V"]) <= 5e-9
    (m, V), = _num(r"first event: wrinkling m = (\d+) at Vbar = ([\d.]+)", out)
    r = egjax.critical_loads(sc, "V", [int(m)], method=egjax.OuterRiccati()).results[0]
    assert abs(V - r["load"]) <= 5e-9 and V < V_fold
    # picture 3, the critical voltage of the grown shell: the growth search at the last printed
    # voltage meets the same mode at that growth (the check the notebook prints)
    *_, (eta, V, m) = _num(r"eta = ([\d.]+): first critical Vbar = ([\d.]+) \(m = (\d+)\)", out)
    (e_check,), = _num(r"check: the growth search at Vbar = [\d.]+ finds m = \d+ at eta = ([\d.]+)", out)
    c = egjax.critical_ratios(egjax.make_scene(Ro=2.0, Gv=0.2, Jm=20.0, beta=0.5, V=V), [int(m)]).critical
    assert abs(float(c.eta[0, 0]) - eta) <= 1e-6 and abs(e_check - eta) <= 5e-8


CHECKS = {"quickstart": _check_quickstart, "load_paths": _check_load_paths, "phase_diagram": _check_phase_diagram,
          "sensitivity_inverse_design": _check_sensitivity_inverse_design,
          "your_own_energy": _check_your_own_energy}


@pytest.mark.parametrize("name", NAMES)
def test_committed_outputs_are_clean(name):
    """What a reader sees on the site: no warnings, machine paths or progress bars."""
    nb = nbformat.read(DIR / f"{name}.ipynb", as_version=4)
    for c in nb.cells:
        for o in c.get("outputs", []) if c.cell_type == "code" else ():
            text = o.get("text", "") + str(o.get("data", {}).get("text/plain", ""))
            assert o.get("name") != "stderr", f"{name}: stderr output {text[:200]!r}"
            assert "Warning" not in text and "%|" not in text, f"{name}: {text[:200]!r}"
            assert not re.search(r"(/home/|/tmp/|/work/|/Users/|site-packages)", text), f"{name}: {text[:200]!r}"
    figures = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if "image/png" in
               o.get("data", {})]
    assert figures, f"{name}: the committed notebook has no picture"


# Two executions are slow by nature (their own programs and a kernel: 89 s and 35 s); what they
# show is in the default suite elsewhere: the inverse design is
# test_sensitivity.py::test_inverse_design_of_beta, the load paths' three pictures are
# test_load_path.py (the classical limit of external-pressure buckling and the page's table, the
# balloon's roots past pull-in, the grown shell's critical voltage as the inverse of the growth search)
SLOW_TO_RUN = ("sensitivity_inverse_design", "load_paths")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TO_RUN else n
                                  for n in NAMES])
def test_notebook_executes_and_draws(name, tmp_path, monkeypatch):
    monkeypatch.setenv("EGJAX_NB_SMALL", "1")
    monkeypatch.delenv("MPLBACKEND", raising=False)
    nb = nbformat.read(DIR / f"{name}.ipynb", as_version=4)
    NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    figures = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
               if "image/png" in o.get("data", {})]
    assert figures, f"{name} drew no inline figure"
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert errors == []
    CHECKS[name](_stdout(nb))
