"""Static checks: the lint rules of `pyproject.toml` ([tool.ruff.lint]) hold over the whole
repository (sources, tests, benchmarks, notebooks), so a change that leaves an unused import, a
shadowed loop variable in a closure or a `zip` of unequal lengths fails here."""

from __future__ import annotations

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_ruff_check_passes():
    p = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "."], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert "No module named ruff" not in p.stderr, "ruff is missing: pip install -e '.[test]' installs it"
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]


def test_a_status_is_named_by_the_enumeration_not_by_a_string():
    """Outside `_results.py` no status is a string literal: records, text, JSON and exit codes
    compare and write statuses through `STATUS` (derived from `egjax.RESULTS`), so a misspelt
    one fails where it is written. Not counted: a subscript or dict key (`res["ok"]`, a field
    name, an attribute's name in `setattr`), and `gent_locking`, which is also a stop reason of a
    trace and an event (their own vocabularies, `TRACE_ENDS`, `EVENTS`)."""
    import ast

    from egjax._results import STATUS_NAMES

    names = set(STATUS_NAMES) - {"gent_locking"}
    src = pathlib.Path(__file__).resolve().parent.parent / "src" / "egjax"
    found = []
    for path in sorted(src.rglob("*.py")):
        if path.name == "_results.py":
            continue
        tree = ast.parse(path.read_text())
        keys = {id(n.slice) for n in ast.walk(tree) if isinstance(n, ast.Subscript)}
        keys |= {id(k) for n in ast.walk(tree) if isinstance(n, ast.Dict) for k in n.keys if k is not None}
        keys |= {id(n.args[1]) for n in ast.walk(tree) if isinstance(n, ast.Call) and len(n.args) > 1  # an attribute
                 and getattr(n.func, "attr", getattr(n.func, "id", "")).strip("_") in ("setattr", "getattr")}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and node.value in names and id(node) not in keys:
                found.append(f"{path.relative_to(src)}:{node.lineno}: {node.value!r}")
    assert found == []


def test_every_suppression_says_why_and_every_planted_bug_still_has_its_line():
    """Each suppression in the project names its rule and its reason (`noqa: E402 - why`; ruff's
    RUF100 refuses one that suppresses nothing), and each entry of the mutation catalogue
    (`tests/mutations.py`) still finds its exact text once in src (a refactor that moves a line
    must move its planted bug too)."""
    import re

    root = pathlib.Path(__file__).resolve().parent.parent
    bare = []
    for path in sorted([*root.glob("src/**/*.py"), *root.glob("tests/*.py"), *root.glob("benchmarks/*.py"),
                        *root.glob("notebooks/*.py")]):
        if path.name == "mutations.py":  # its noqa texts are the source lines it plants bugs in
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            m = re.search(r"#\s*noqa\b(.*)$", line)
            if m and not re.match(r":\s*[A-Z]+[0-9]+(,\s*[A-Z]+[0-9]+)*\s+-\s+\S", m.group(1)):
                bare.append(f"{path.relative_to(root)}:{i}: {line.strip()}")
    assert bare == []
    sys.path.insert(0, str(root / "tests"))
    import mutations

    src = root / "src" / "egjax"
    lost = [name for name, (f, old, _, _) in mutations.MUTATIONS.items() if (src / f).read_text().count(old) != 1]
    assert lost == []
