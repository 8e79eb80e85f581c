"""The package's shape: no module-level import circle, and a registry that refuses a name twice."""

from __future__ import annotations

import ast
import subprocess
import sys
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


def _every_import(path: Path, name: str) -> set[str]:
    """The package's modules ``path`` (module ``name``) imports anywhere: in functions too."""
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("uav_planner")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                out.add(".".join(base + ([node.module] if node.module else [])))
            elif (node.module or "").startswith("uav_planner"):
                out.add(node.module or "")
    return out


FORBIDDEN = [
    ("uav_planner.io", "uav_planner.mavlink"),
    ("uav_planner.planning", "uav_planner.mavlink"),
    ("uav_planner.planning", "uav_planner.io"),
    ("uav_planner.planning", "uav_planner.learning"),
    ("uav_planner.mavlink", "uav_planner.io"),
    ("uav_planner.heatmap", "uav_planner.planning"),
    ("uav_planner.geometry", "uav_planner.planning"),
    ("uav_planner.geometry", "uav_planner.learning"),
    ("uav_planner.sim", "uav_planner.cli"),
    ("uav_planner.mavproxy", "uav_planner.cli"),
    ("uav_planner.terrain", "uav_planner.io"),
    ("uav_planner.terrain", "uav_planner.mavlink"),
    ("uav_planner.terrain", "uav_planner.planning"),
    ("uav_planner.terrain", "uav_planner.viz"),
    ("uav_planner.terrain", "uav_planner.cli"),
]
"""``(importer, imported)`` package pairs that must never meet: the data flows one way."""


@pytest.mark.parametrize("importer, imported", FORBIDDEN, ids=lambda v: v.split(".")[-1])
def test_no_import_against_the_flow(importer: str, imported: str) -> None:
    """Imports inside functions count: a deferred import is a dependency all the same."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    bad = sorted(
        f"{name} imports {target}"
        for name, path in modules.items()
        if name == importer or name.startswith(importer + ".")
        for target in _every_import(path, name)
        if target == imported or target.startswith(imported + ".")
    )
    assert bad == []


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


def test_the_planners_are_listed_in_one_order_whatever_imported_first() -> None:
    """``--planner``'s choices do not move when a module that registers some is imported early."""
    code = (
        "import uav_planner.planning.shortest, uav_planner.planning.neural;"
        "from uav_planner.planning.planners import list_planners; print(list_planners())"
    )
    first = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert first == str(up.list_planners()) + "\n"
    assert up.list_planners()[:5] == [
        "rrt-star",
        "informed-rrt-star",
        "neural-rrt-star",
        "neural-informed-rrt-star",
        "shortest",
    ]


def test_lazy_submodules() -> None:
    assert up.record.RerunRecorder.__name__ == "RerunRecorder"
    assert callable(up.plot.plot_plan)
    with pytest.raises(AttributeError):
        _ = up.nothing_here


def test_the_public_names() -> None:
    assert {"Query", "Status", "SearchResult", "Observer", "list_planners", "get_recipe"} <= set(
        up.__all__
    )
    assert "RECIPES" not in up.__all__
    assert {"rrt-star", "informed-rrt-star", "neural-informed-rrt-star"} <= set(up.list_planners())
    assert "shortest" in up.list_planners() and up.get_recipe("shortest").solve is not None
    with pytest.raises(up.PlanningError, match=r"unknown planner 'nope'; choose one of .*rrt-star"):
        up.get_recipe("nope")
    import logging

    assert any(
        isinstance(h, logging.NullHandler) for h in logging.getLogger("uav_planner").handlers
    )
