"""The package's shape: its modules sit in layers (core; sim and control side by side on it; cycle, study, tuning,
and the command line at the package's root), no module imports from a layer above its own, sim and control not
from each other, and no imports form a cycle — lazy imports
inside functions and annotation-only (TYPE_CHECKING) imports included — no module is over 400 lines, no function
over 60."""

import ast
import pathlib

import pytest

import hicjax

pytestmark = pytest.mark.quick

PACKAGE = pathlib.Path(hicjax.__file__).parent
LAYERS = ("core", "sim", "control", "cycle", "study", "tuning", "")  # bottom to top; "": the command line


def _modules() -> dict[str, ast.Module]:
    """{dotted module name below hicjax ("" for hicjax/__init__.py, "sim" for a layer's own): its syntax tree}."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = ast.parse(p.read_text())
    return out


def layer(module: str) -> str:
    first = module.split(".")[0]
    return first if first in LAYERS[:-1] else ""


def import_graph(mods: dict[str, ast.Module] | None = None) -> dict[str, set[str]]:
    """{module: the hicjax modules it imports}, for every import statement at any depth (TYPE_CHECKING too)."""
    mods = _modules() if mods is None else mods
    graph = {}
    for name, tree in mods.items():
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "hicjax":
                base = node.module.split(".", 1)[1] if "." in node.module else ""
                for a in node.names:  # `from hicjax.sim import scene` names a module; `from hicjax.sim.scene import X` not
                    deps.add(f"{base}.{a.name}".strip(".") if f"{base}.{a.name}".strip(".") in mods else base)
            elif isinstance(node, ast.Import):
                deps |= {a.name.split(".", 1)[1] for a in node.names if a.name.startswith("hicjax.")}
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


def upward(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """The imports that run from a module up to a module of a higher layer."""
    rank = {name: i for i, name in enumerate(LAYERS)}
    return sorted((a, b) for a, deps in graph.items() for b in deps if rank[layer(b)] > rank[layer(a)])


def test_no_import_cycle_and_no_import_runs_upward():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"], "the check finds one"
    assert upward({"core.x": {"sim.y"}, "sim.y": set()}) == [("core.x", "sim.y")], "the check finds one"
    graph = import_graph()
    assert len(graph) > 40 and {layer(m) for m in graph} == set(LAYERS)
    assert find_cycle(graph) is None
    assert upward(graph) == []
    between = [(a, b) for a, deps in graph.items() for b in deps if {layer(a), layer(b)} == {"sim", "control"}]
    assert between == [], "the simulated world and the controller stand side by side on core"


def test_the_stages_exchange_types_defined_below_them():
    """Every stage module of the cycle (sim's and control's) reads Context and Signals from core, and the record
    the stages write needs nothing above core for its annotations."""
    graph = import_graph()
    assert {layer(m) for m in graph["core.signals"] | graph["core.world"]} <= {"core"}
    for stage in ("sim.humans", "sim.sensing", "sim.physics", "control.factors", "control.modes", "control.stiffness",
                  "control.controller", "control.tank", "control.robot"):
        assert "core.signals" in graph[stage], stage


def test_modules_and_functions_are_small():
    sizes = {p: p.read_text().count("\n") for p in PACKAGE.rglob("*.py")}
    assert len(sizes) > 40 and {str(p): n for p, n in sizes.items() if n > 400} == {}
    long_functions = [(m, f.name, f.end_lineno - f.lineno + 1) for m, t in _modules().items() for f in ast.walk(t)
                      if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)) and f.end_lineno - f.lineno + 1 > 60]
    assert long_functions == []
