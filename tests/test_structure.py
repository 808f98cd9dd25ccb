
"""The package's shape: no import cycle between its modules (lazy imports inside functions included), no module
over 400 lines, no function over 60."""

import ast
import pathlib

import pytest

import hicjax

pytestmark = pytest.mark.quick

PACKAGE = pathlib.Path(hicjax.__file__).parent


def _modules() -> dict[str, ast.Module]:
    return {p.stem: ast.parse(p.read_text()) for p in sorted(PACKAGE.glob("*.py")) if p.stem != "__init__"}


def _type_checking_blocks(tree: ast.Module) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:`` (annotations only: no import at run time)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            out |= {id(n) for n in ast.walk(node)}
    return out


def import_graph() -> dict[str, set[str]]:
    """{module: the hicjax modules it imports}, for every import statement at any depth."""
    mods = _modules()
    graph = {}
    for name, tree in mods.items():
        skip, deps = _type_checking_blocks(tree), set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("hicjax"):
                sub = node.module.split(".")[1:] if node.module != "hicjax" else []
                deps |= {sub[0]} if sub else {a.name for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name.split(".")[1] for a in node.names if a.name.startswith("hicjax.")}
        graph[name] = {d for d in deps if d in mods and d != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the graph as a list of modules, or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == "open":
                return stack[stack.index(m):] + [m]
            if m not in state and (c := visit(m)):
                return c
        state[n] = "done"
        stack.pop()
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_no_import_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"], "the check finds one"
    assert find_cycle(import_graph()) is None


def test_modules_and_functions_are_small():
    sizes = {p.stem: p.read_text().count("\n") for p in PACKAGE.glob("*.py")}
    assert len(sizes) > 30 and {m: n for m, n in sizes.items() if n > 400} == {}
    long_functions = [(m, f.name, f.end_lineno - f.lineno + 1) for m, t in _modules().items() for f in ast.walk(t)
                      if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)) and f.end_lineno - f.lineno + 1 > 60]
    assert long_functions == []
