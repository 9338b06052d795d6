"""The documentation cannot drift from the code: the site builds strictly, the API reference
names every public symbol, nothing points outside the repository, and the reproduction report's
numbers are what `egjax._report` computes now."""

import pathlib
import re
import shutil
import subprocess
import sys

import pytest

import egjax

ROOT = pathlib.Path(__file__).resolve().parent.parent
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def test_api_reference_names_every_public_symbol():
    text = (ROOT / "docs" / "api.md").read_text()
    documented = set(re.findall(r"^::: egjax\.(\w+)\s*$", text, re.M))
    assert set(egjax.__all__) - documented == set(), "public names missing from docs/api.md"
    assert documented - set(egjax.__all__) == set(), "docs/api.md documents names that are not public"


def test_nothing_points_outside_the_repository():
    needle = "sha" + "red/"  # the folder beside the repository that users never see
    hits = []
    for top in ("README.md", "docs", "src", "tests", "notebooks", "benchmarks", "mkdocs.yml", "pyproject.toml"):
        p = ROOT / top
        files = [p] if p.is_file() else [f for f in p.rglob("*") if f.is_file() and f.suffix in
                                         (".md", ".py", ".ipynb", ".toml", ".yml", ".txt", ".json", ".js")]
        for f in files:
            if needle in f.read_text(errors="ignore"):
                hits.append(str(f.relative_to(ROOT)))
    assert hits == []


@pytest.mark.skipif(shutil.which("mkdocs") is None and not (pathlib.Path(sys.executable).parent / "mkdocs").exists(),
                    reason="mkdocs is not installed (pip install -e '.[test]' installs it)")
def test_site_builds_strictly(tmp_path):
    exe = pathlib.Path(sys.executable).parent / "mkdocs"
    cmd = [str(exe) if exe.exists() else "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-4000:]
    assert (tmp_path / "site" / "api" / "index.html").exists()
    cli = (tmp_path / "site" / "cli" / "index.html").read_text()
    assert "egjax report" in cli and "--plot" in cli  # generated from the parser


def _tokens(text: str):
    """(words, numbers): the text with every number replaced by a placeholder, and the number tokens."""
    return NUMBER.sub("#", text), NUMBER.findall(text)


def _half_ulp(token: str) -> float:
    """Half a unit of the last printed digit of a number token (2.2e-06 -> 5e-08, 0.5740 -> 5e-05)."""
    mant, _, exp = token.lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


def test_reproduction_report_matches_what_the_code_computes():
    """Recompute the report; the text and statuses must be identical and every number equal to
    within 2e-9 relative or its last printed digit (a value within round-off of a rounding edge
    may print differently on another machine)."""
    from egjax import _report

    committed = (ROOT / "docs" / "reproduction.md").read_text()
    fresh = _report.render(_report.compute())
    (w_old, n_old), (w_new, n_new) = _tokens(committed), _tokens(fresh)
    assert w_old == w_new, "the report's text or statuses changed: rerun `egjax report --out docs/reproduction.md`"
    assert len(n_old) == len(n_new)
    for a, b in zip(n_old, n_new, strict=True):
        x, y = float(a), float(b)
        assert abs(x - y) <= max(2e-9 * abs(y), 2.0 * _half_ulp(a)), (a, b)


def _readme_numbers(pattern: str) -> tuple[float, ...]:
    m = re.search(pattern, " ".join((ROOT / "README.md").read_text().split()))
    assert m, f"README.md no longer says {pattern!r}"
    return tuple(float(g) for g in m.groups())


def test_readme_pull_in_voltages_are_what_limit_points_computes():
    """The README's pull-in of the ungrown Ro = 2, beta = 0.5 shell: Gent J_m = 20 and
    neo-Hookean, each attributed to the material it belongs to, to the printed digits."""
    gent = _readme_numbers(r"Gent shell with J_m = 20 .{0,80}?pull-in is Vbar = ([\d.]+) at lambda_i = ([\d.]+)")
    nh = _readme_numbers(r"neo-Hookean shell \(`Jm=None`\) pulls in lower, at Vbar = ([\d.]+) \(lambda_i = ([\d.]+)\)")
    for (V, lam), Jm in ((gent, 20.0), (nh, None)):
        fold = egjax.limit_points(egjax.make_scene(Ro=2.0, V=0.0, Jm=Jm, beta=0.5), along="V")[0]
        assert fold["status"] == "ok"
        assert abs(V - fold["V"]) <= 5e-6 and abs(lam - fold["lambda_i"]) <= 5e-5, (Jm, fold)
    assert nh[0] < gent[0]


def test_readme_consistent_model_cgrs_are_what_cgr_computes():
    """`egjax cgr --V 0 --P -0.001 --modes 2-12` and a plain `egjax cgr` (the default scene), as
    the README quotes them."""
    import contextlib
    import io
    import json

    from egjax import cli

    (r0, m0), (r1, m1) = (_readme_numbers(r"--modes 2-12` \(the default scene without its field\) gives ([\d.]+) at "
                                          r"m = (\d+)"),
                          _readme_numbers(r"plain `egjax cgr` \(the default scene, Vbar = 0.1\) ([\d.]+) at m = (\d+)"))
    for argv, r, m in ((["cgr", "--V", "0", "--P", "-0.001", "--modes", "2-12"], r0, m0),
                       (["cgr", "--modes", "2-20"], r1, m1)):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert cli.main([*argv, "--json", "-q"]) == 0
        ext = json.loads(buf.getvalue())["results"][0]["extreme"]
        assert ext["m"] == int(m) and abs(ext["ratio"] - r) <= 5e-6, (argv, ext)


def test_sweeps_page_lists_every_config_key():
    """docs/sweeps.md's table has a row for every key the config reader accepts."""
    from egjax._sweep import config

    text = (ROOT / "docs" / "sweeps.md").read_text()
    for section in config.SECTIONS:
        assert f"| `[{section}]` |" in text, section
    for key in [*config.SOLVER_KEYS, *config.EXECUTOR_KEYS]:
        assert f"| `{key}` |" in text, key
    assert "`.zarr`" in text and "`auto`" in text


def test_sweeps_page_example_is_what_its_configuration_computes(tmp_path):
    """docs/sweeps.md's configuration (its first TOML block), run as written: the page's
    extreme_ratio values (8 decimals), m_cr, and the record's pair counts."""
    import tomllib

    text = (ROOT / "docs" / "sweeps.md").read_text()
    cfg = tomllib.loads(re.search(r"```toml\n(.*?)```", text, re.S).group(1))
    cfg["output"]["path"] = str(tmp_path / "sweep.nc")
    ds = egjax.sweep(cfg, progress=False)
    (ratios, mcr), = re.findall(r"`extreme_ratio = \[([\d., ]+)\]` and `m_cr = \[([\d, ]+)\]`", text)
    assert [float(x) for x in ratios.split(",")] == [round(float(r), 8) for r in ds.extreme_ratio.values]
    assert [int(x) for x in mcr.split(",")] == [int(m) for m in ds.m_cr.values]
    n_ok = int((ds.status.values == 0).sum())
    assert f"{n_ok}/{ds.status.size} (point, mode) pairs ok" in " ".join(text.split())


def test_the_first_api_example_prints_what_its_comments_say(capsys):
    """The critical-ratio example of README.md and docs/getting-started.md (the same code) run as
    written: each `print` line's output is what its comment says (numbers to the digits shown,
    the status by name)."""
    import re

    blocks = []
    for page in (ROOT / "README.md", ROOT / "docs" / "getting-started.md"):
        found = re.findall(r"```python\n(.*?)```", page.read_text(), re.S)
        code = next(b for b in found if "critical_ratios(scene" in b)
        blocks.append(code.replace("import jax.numpy as jnp, egjax\n\n", "import jax.numpy as jnp, egjax\n"))
    assert blocks[0] == blocks[1], "the README and getting-started examples differ"
    exec(compile(blocks[0], "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    said = [line.split("#", 1)[1].strip() for line in blocks[0].splitlines() if line.startswith("print(")]
    assert len(printed) == len(said) == 2
    num = re.compile(r"-?\d+\.?\d*(?:e-?\d+)?")
    for out, comment in zip(printed, said, strict=True):
        want = comment.split(" (")[0]
        assert num.sub("#", out) == num.sub("#", want), (out, want)  # the same words and layout
        for a, b in zip(num.findall(out), num.findall(want), strict=True):
            assert abs(float(a) - float(b)) <= 0.6 * 10 ** -len(b.split(".")[1]) if "." in b else a == b, (a, b)
