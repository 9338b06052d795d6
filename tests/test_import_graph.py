"""The package imports without cycles: the graph of who imports whom in `src/egjax`, module-level and
function-level imports alike (an import inside a function is still a dependency), has no strongly
connected component of more than one module.

Edges: `import egjax.a` / `from .a import x` is an edge to `egjax.a` and, as Python imports the
parents of a module first, to every package above it (but the importing module's own packages,
which are initialised before it runs); `from . import name` is an edge to the
submodule `name` if there is one, else to the module that defines the public `name` (the lazy
exports of `egjax/__init__.py`, `_EXPORTS`); `from .a import name` is also an edge to the
submodule `a.name` if there is one. Imports under `if TYPE_CHECKING:` never run and are left out.
"""

import ast
import pathlib

SRC = pathlib.Path(__file__).resolve().parent.parent / "src" / "egjax"


def modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in SRC.rglob("*.py"):
        parts = ["egjax", *path.relative_to(SRC).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def exports() -> dict[str, str]:
    """egjax's lazy public names -> the module that defines each (`_EXPORTS` in `__init__.py`)."""
    tree = ast.parse((SRC / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "_EXPORTS" for t in node.targets):
            return {k: f"egjax.{v}" for k, v in ast.literal_eval(node.value).items()}
    raise AssertionError("egjax/__init__.py has no _EXPORTS table")


def _runtime_nodes(tree):
    """Every node of the tree except those under `if TYPE_CHECKING:` (or `if _TYPE_CHECKING:`)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def imports(name: str, path: pathlib.Path, mods: dict, public: dict) -> set[str]:
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    targets = set()
    for node in _runtime_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets |= {a.name for a in node.names if a.name.split(".")[0] == "egjax"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            elif node.module and node.module.split(".")[0] == "egjax":
                module = node.module
            else:
                continue
            targets.add(module)
            for a in node.names:
                if f"{module}.{a.name}" in mods:
                    targets.add(f"{module}.{a.name}")
                elif module == "egjax" and a.name in public:
                    targets.add(public[a.name])
    # a module's own packages are initialised before it runs: importing them is no new dependency
    parts = name.split(".")
    own = {".".join(parts[:k]) for k in range(1, len(parts) + 1)}
    out = set()
    for t in targets:
        while t and t not in mods:  # `egjax.a.name` where `name` is an attribute of `egjax.a`
            t = t.rsplit(".", 1)[0] if "." in t else ""
        tp = t.split(".")
        out |= {".".join(tp[:k]) for k in range(1, len(tp) + 1)}  # the module and its packages
    return out - own


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm (iterative): the components of more than one module."""
    index, low, on, stack, comps = {}, {}, set(), [], []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        comps.append(sorted(comp))
    return comps


def graph() -> dict[str, set[str]]:
    mods, public = modules(), exports()
    return {m: imports(m, p, mods, public) for m, p in mods.items()}


def test_the_package_has_no_import_cycles():
    cycles = strongly_connected(graph())
    assert cycles == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_graph_sees_function_level_and_lazy_imports():
    """The walk counts what it must: an import inside a function, a public name imported through
    egjax's lazy exports, the parent packages of a submodule; and it finds a planted cycle."""
    g = graph()
    assert "egjax._continuation" in g["egjax._limits"]  # module level
    assert "egjax._constitutive" in g["egjax._scene"]  # function level (the consistent convention's field)
    assert "egjax._scene" in g["egjax.cli"]  # `from . import make_scene` goes through _EXPORTS
    assert {"egjax._sweep", "egjax._sweep.config"} <= g["egjax._distributed"]  # a submodule and its package
    assert "egjax._sweep.driver" not in g["egjax._sweep"]  # the package does not import the driver
    planted = dict(g, **{"egjax._kinematics": g["egjax._kinematics"] | {"egjax._limits"}})
    assert any("egjax._kinematics" in c for c in strongly_connected(planted))
