"""The layers of docs/architecture.md, read from the source: forage's modules import one another
without a cycle, and nothing in engine/ imports a module of forage outside engine/.

The graph is built from every ``import`` and ``from ... import`` statement of every module
(those inside functions included: a late import is still a dependency), except those under
``if TYPE_CHECKING:``, which exist only for annotations. Importing a module also runs its
packages' ``__init__``, so an import of ``forage.a.b`` depends on ``forage.a`` too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import forage

ROOT = Path(forage.__file__).parent


def _module_names() -> dict[str, Path]:
    """Every module of forage by dotted name (a package by its own name), to its file."""
    names = {}
    for path in ROOT.rglob("*.py"):
        parts = ["forage", *path.relative_to(ROOT).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """The import statements of ``tree``, but those under ``if TYPE_CHECKING:``."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def _targets(name: str, path: Path, node: ast.Import | ast.ImportFrom, known: set[str]) -> set[str]:
    """The modules of forage that ``node``, a statement of module ``name``, imports."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names if alias.name in known}
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    if node.level:
        base = package[: len(package) - node.level + 1]
        module = ".".join([*base, *([node.module] if node.module else [])])
    else:
        module = node.module or ""
    out = set()
    for alias in node.names:
        submodule = f"{module}.{alias.name}"
        out.add(submodule if submodule in known else module)
    return out & known


def import_graph() -> dict[str, set[str]]:
    """Module -> the modules of forage it imports (with their packages), itself and its own
    packages left out."""
    names = _module_names()
    known = set(names)
    graph: dict[str, set[str]] = {}
    for name, path in names.items():
        own = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)}
        edges: set[str] = set()
        for node in _imports(ast.parse(path.read_text(), str(path))):
            for target in _targets(name, path, node, known):
                parts = target.split(".")
                edges |= {".".join(parts[:k]) for k in range(1, len(parts) + 1)}
        graph[name] = (edges & known) - own - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def test_the_graph_sees_imports_of_every_kind():
    graph = import_graph()
    assert "forage.scenario" not in graph["forage.validation"]  # under TYPE_CHECKING only
    assert "forage.algorithms.registry" in graph["forage.scenario"]  # a late import
    assert "forage.engine" in graph["forage.world"]  # the package of forage.engine.state


def test_a_cycle_is_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_forage_has_no_import_cycle():
    assert cycles(import_graph()) == []


def test_the_engine_imports_nothing_above_it():
    above = {
        name: sorted(t for t in targets if not t.startswith("forage.engine") and t != "forage")
        for name, targets in import_graph().items()
        if name.startswith("forage.engine")
    }
    assert {name: targets for name, targets in above.items() if targets} == {}


def test_the_section_machinery_imports_nothing_but_the_errors():
    graph = import_graph()
    assert graph["forage.errors"] == set()
    assert graph["forage.params"] <= {"forage.errors"}
    assert graph["forage.sections"] <= {"forage.errors", "forage.params"}


#: The layers of docs/architecture.md, lowest first: the top-level modules and packages of each.
LAYERS = (
    ("engine", "params", "errors"),
    ("arena", "layouts", "territory", "limits", "sections", "io", "progress"),
    ("algorithms",),
    ("scenario", "validation"),
    ("simulation", "results", "conformance", "assembly", "world"),
    ("campaign", "env"),
    ("studies", "plots", "video", "viewer"),
    ("cli", "__main__"),
)


def _layer(module: str) -> int:
    """The layer of a module of forage (the package ``forage`` itself: above every layer)."""
    parts = module.split(".")
    if len(parts) == 1:
        return len(LAYERS)
    return next(k for k, names in enumerate(LAYERS) if parts[1] in names)


def test_every_module_imports_only_its_own_layer_and_those_below():
    graph = import_graph()
    unplaced = [m for m in graph if m != "forage" and not any(m.split(".")[1] in n for n in LAYERS)]
    assert unplaced == []
    upward = sorted(
        f"{module} -> {target}"
        for module, targets in graph.items()
        for target in targets
        if _layer(target) > _layer(module)
    )
    assert upward == []


#: Where an algorithm's name may stand in the code (docs/architecture.md, "What presentation does
#: not know"): the algorithms themselves, the studies that compare them (as data), the scenario's
#: default algorithm and a campaign's default list.
NAMES_ALLOWED_IN = (
    "forage.algorithms",
    "forage.studies",
    "forage.sections",
    "forage.campaign.spec",
)


def _string_constants(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, text) of every string constant of ``tree`` but the docstrings."""
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant)
        and isinstance(node.value, str)
        and id(node) not in docstrings
    ]


def test_no_algorithm_name_outside_the_algorithms_and_the_studies():
    from forage.algorithms.registry import algorithm_names

    names = set(algorithm_names())
    found = sorted(
        f"{module}:{line} {text!r}"
        for module, path in _module_names().items()
        if not module.startswith(NAMES_ALLOWED_IN)
        for line, text in _string_constants(ast.parse(path.read_text()))
        if text in names
    )
    assert found == []


def test_no_function_is_longer_than_a_screenful():
    """No function or method of forage is over 100 lines."""
    long = sorted(
        f"{module}.{node.name}: {node.end_lineno - node.lineno + 1} lines"
        for module, path in _module_names().items()
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno - node.lineno + 1 > 100
    )
    assert long == []
