"""The package's shape: no module-level import circle, and a registry that refuses a name twice."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import uav_planner as up
from uav_planner.planning.recipes import RECIPES, Recipe, register
from uav_planner.planning.samplers import UniformSampler

PACKAGE = Path(up.__file__).resolve().parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _top_level_imports(tree: ast.Module) -> list[ast.Import | ast.ImportFrom]:
    """Imports that run when the module is imported: not in functions, not under TYPE_CHECKING."""
    out: list[ast.Import | ast.ImportFrom] = []
    todo: list[ast.stmt] = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            out.append(node)
        elif isinstance(node, ast.If):
            if "TYPE_CHECKING" not in ast.unparse(node.test):
                todo += node.body + node.orelse
        elif isinstance(node, ast.Try):
            todo += node.body + node.orelse + node.finalbody
            for h in node.handlers:
                todo += h.body
    return out


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        edges: set[str] = set()
        for node in _top_level_imports(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names if a.name in modules}
                continue
            if node.level:
                base = name.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target not in modules:
                continue
            subs = {f"{target}.{a.name}" for a in node.names} & modules.keys()
            edges |= subs or {target}
            if len(subs) < len(node.names):
                edges.add(target)
        graph[name] = edges - {name}
    return graph


def test_no_module_level_import_circle() -> None:
    graph = _graph()
    assert "uav_planner.planning.planners" in graph and len(graph) > 40
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycle = [*stack[stack.index(n) :], n]
                raise AssertionError("import circle: " + " → ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_one_direction_between_the_layers() -> None:
    graph = _graph()
    assert not any(
        e.startswith("uav_planner.learning.weights") for e in graph["uav_planner.learning.unet"]
    )
    for name in ("uav_planner.planning.planners", "uav_planner.planning.neural"):
        assert "uav_planner.planning.recipes" in graph[name]
    assert "uav_planner.planning.planners" not in graph["uav_planner.planning.neural"]


def test_registry_refuses_a_name_twice() -> None:
    before = dict(RECIPES)
    with pytest.raises(ValueError, match="already registered"):
        register(Recipe("rrt-star", "again", lambda c: UniformSampler(c.ws)))
    assert before == RECIPES


def test_lazy_submodules() -> None:
    assert up.record.RerunRecorder.__name__ == "RerunRecorder"
    assert callable(up.plot.plot_plan)
    with pytest.raises(AttributeError):
        _ = up.nothing_here
