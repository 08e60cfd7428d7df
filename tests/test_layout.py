"""The package's layers (docs/architecture.md): every module-level import points down, and nothing sits loose."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = [
    ["quadsim.cli", "quadsim.__main__"],
    ["quadsim.api", "quadsim.testing", "quadsim.gym", "quadsim"],
    ["quadsim.batch"],
    ["quadsim.export"],
    ["quadsim.outputs"],
    ["quadsim.sim"],
    ["quadsim.estimators"],
    ["quadsim.controllers"],
    ["quadsim.scenario", "quadsim.validation"],
    ["quadsim.vehicle"],
    ["quadsim.errors", "quadsim.resources", "quadsim.interrupts", "quadsim.import_path"],
]


def layer(module: str) -> int:
    best = None
    for i, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and (best is None or len(name) > len(best[1])):
                best = (i, name)
    assert best is not None, f"{module} belongs to no layer of docs/architecture.md"
    return best[0]


def modules():
    for path in sorted((ROOT / "quadsim").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        yield ".".join(parts[:-1] if parts[-1] == "__init__" else parts), path
    for path in sorted((ROOT / "controllers").glob("*.py")):
        name = path.stem
        yield "quadsim.controllers" + ("" if name == "__init__" else f".{name}"), path


def test_every_module_level_import_points_down():
    upward = []
    for module, path in modules():
        for node in ast.parse(path.read_text()).body:  # module level only
            targets = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for target in targets:
                if target.split(".")[0] != "quadsim" or target == "quadsim":
                    continue
                if layer(target) < layer(module):
                    upward.append(f"{module} imports {target}")
    assert not upward, upward


def _runtime_imports(tree: ast.Module) -> list[str]:
    """Every quadsim module an import statement names, wherever it is (a function's lazy import included), except
    under ``if TYPE_CHECKING:`` (a type is no dependency at run time)."""
    names: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.extend([node.module] + [f"{node.module}.{a.name}" for a in node.names])
        elif isinstance(node, ast.Import):
            names.extend(a.name for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return names


def _circles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[set[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(component)

    for v in graph:
        if v not in index:
            connect(v)
    return found


def test_the_package_imports_without_a_circle():
    """At run time, with lazy imports counted, no module reaches itself through the package's imports: the outputs
    are given a ``Run`` (a type, imported for the type checker only) and a ``Run`` writes itself through them
    (``Run.metrics``, ``Run.write``); the registry reads an export folder's manifest (``export.manifest``) and flies
    it (``export.flown``), and neither reaches back to the writing of one (``export.folder``), which builds a
    flight."""
    known = dict(modules())
    graph = {m: {t for t in _runtime_imports(ast.parse(p.read_text())) if t in known and t != m}
             for m, p in known.items()}
    assert not any(t == "quadsim.sim.run" for m in graph if m.startswith("quadsim.outputs") for t in graph[m])
    assert _circles(graph) == []


def _fallbacks(tree: ast.AST) -> set[int]:
    """ids of the import nodes inside ``except ImportError`` handlers (a benchmark's fallback to quadsim 0.1)."""
    inside = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Try):
            for handler in node.handlers:
                if isinstance(handler.type, ast.Name) and handler.type.id == "ImportError":
                    inside |= {id(n) for n in ast.walk(handler)}
    return inside


def test_no_top_level_controllers_import_anywhere():
    """The package is quadsim.controllers; importing 'controllers' would load a second copy of every class (only a
    benchmark's fallback for measuring quadsim 0.1, whose layout had it, may name it)."""
    offenders = []
    for folder in ("quadsim", "controllers", "tests", "benchmarks", "docs", "examples"):
        for path in (ROOT / folder).rglob("*.py"):
            tree = ast.parse(path.read_text())
            allowed = _fallbacks(tree)
            for node in ast.walk(tree):
                names = [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else \
                    [a.name for a in node.names] if isinstance(node, ast.Import) else []
                if id(node) not in allowed and any(n and (n == "controllers" or n.startswith("controllers."))
                                                   for n in names):
                    offenders.append(str(path.relative_to(ROOT)))
    assert offenders == [], offenders


def test_every_module_is_named_in_docs_architecture():
    """Each module of the package is named in docs/architecture.md's table, in the row of its folder (a module
    of the package's top by its path): a reader finds every file there."""
    rows = [line for line in (ROOT / "docs" / "architecture.md").read_text().splitlines() if line.startswith("| ")]
    missing = set()
    for _, path in modules():
        rel = path.resolve().relative_to(ROOT)  # quadsim/controllers is a link to controllers/
        if rel.name == "__init__.py" and rel != Path("quadsim/__init__.py"):
            continue
        if len(rel.parts) == 2 and rel.parts[0] == "quadsim":
            named = any(f"`{rel}`" in row for row in rows)
        else:
            folder = "controllers/" if rel.parts[0] == "controllers" else f"quadsim/{rel.parts[1]}/"
            named = any(f"`{folder}`" in row and f"`{rel.name}`" in row for row in rows)
        if not named:
            missing.add(str(rel))
    assert not missing, f"docs/architecture.md does not name {sorted(missing)}"
