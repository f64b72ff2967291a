"""The shape of the package, checked statically (nothing imported): no import cycles, no
oversized modules or functions, and no submodule shadowing a public function.

Import edges are read with :mod:`ast` from every ``import`` statement of every module in
``tpadsl/``, module-level and function-level alike (a lazy import that closes a loop is still a
loop: the two modules cannot be understood, tested or moved apart). Imports under
``if TYPE_CHECKING:`` are left out (they never run). Importing ``a.b.c`` counts as an edge to
``a.b.c`` only, not to the packages above it that Python also initialises.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tpadsl"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return skip


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if _is_package(module) else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_edges(module: str, path: Path) -> set[str]:
    """The modules of ``tpadsl`` that ``module`` imports, anywhere in its body."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    skip = _type_checking_nodes(tree)
    edges = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, node)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        edges |= {t for t in targets if t in MODULES and t != module}
    return edges


def import_graph() -> dict[str, set[str]]:
    return {m: import_edges(m, p) for m, p in MODULES.items()}


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert find_cycles(graph) == [["a", "b", "c"]]


def test_edges_are_read_from_function_level_and_relative_imports():
    graph = import_graph()
    assert "tpadsl.parser" in graph["tpadsl"]               # lazily, in __getattr__
    assert "tpadsl.compiler.context" in graph["tpadsl.compiler.nodes"]
    assert "tpadsl.errors" in graph["tpadsl.compiler.nodes"]


def test_every_relative_import_names_a_module():
    bad = []
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level and _resolve(module, node) not in MODULES:
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {'.' * node.level}{node.module or ''}")
    assert not bad, "relative imports of missing modules (moved code?):\n" + "\n".join(bad)


def test_no_module_takes_part_in_an_import_cycle():
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles in tpadsl/: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_no_module_is_too_long():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text(encoding="utf-8").splitlines()))
            > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def _functions(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node.name, node.lineno, node.end_lineno - node.lineno + 1


def test_no_function_is_too_long():
    long = [f"{p.relative_to(ROOT)}:{line} {name} ({n} lines)" for p in MODULES.values()
            for name, line, n in _functions(p) if n > MAX_FUNCTION_LINES]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


@pytest.mark.parametrize("name", ["parse", "compile_file", "compile_source", "sample"])
def test_no_submodule_shadows_a_public_function(name):
    import tpadsl
    assert f"tpadsl.{name}" not in MODULES
    assert callable(getattr(tpadsl, name))
