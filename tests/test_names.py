"""One set of names: one name per type, one verb for reading files, one order for writers."""

from __future__ import annotations

import ast
import collections
import inspect
from pathlib import Path

import uav_planner as up
from uav_planner.mavlink.discovery import connect
from uav_planner.planning.metrics import PathMetrics

PACKAGE = Path(up.__file__).resolve().parent


def _public_types() -> dict[str, list[str]]:
    """Each public class or type alias defined at a module's top level: the modules defining it."""
    out: dict[str, list[str]] = collections.defaultdict(list)
    for path in PACKAGE.rglob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef):
                names = [node.name]
            elif isinstance(node, ast.Assign):
                names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names = [node.target.id]
            else:
                continue
            for name in names:
                if name[0].isupper() and not name.isupper():  # a type, not a constant
                    out[name].append(str(path.relative_to(PACKAGE)))
    return out


def test_one_name_per_type() -> None:
    types = _public_types()
    assert "FlightLog" in types and "GeoZone" in types
    assert {n: where for n, where in types.items() if len(where) > 1} == {}


def _signatures() -> dict[str, inspect.Signature]:
    out = {}
    for name in up.__all__:
        obj = getattr(up, name)
        if inspect.isclass(obj):
            if not issubclass(obj, BaseException):  # exceptions take a message
                out[name] = inspect.signature(obj)
            for meth, fn in inspect.getmembers(obj, inspect.isfunction):
                if not meth.startswith("_"):
                    out[f"{name}.{meth}"] = inspect.signature(fn)
        elif callable(obj):
            out[name] = inspect.signature(obj)
    return out


def test_files_are_loaded_and_written_path_first() -> None:
    readers = [n for n in up.__all__ if n.startswith(("load_", "read_"))]
    assert readers and all(n.startswith("load_") for n in readers)
    writers = [n for n in up.__all__ if n.startswith("write_")]
    assert writers
    for name in writers:
        assert next(iter(inspect.signature(getattr(up, name)).parameters)) == "path", name


def test_every_timeout_is_in_seconds_and_says_so() -> None:
    signatures = _signatures() | {"connect": inspect.signature(connect)}
    bad = [
        f"{name}({p})"
        for name, sig in signatures.items()
        for p in sig.parameters
        if "timeout" in p and not p.endswith("_s")
    ]
    assert "connect" in signatures and bad == []


def test_one_spelling_of_success() -> None:
    for result in (up.PlanResult, up.SearchResult, PathMetrics):
        names = {n for n, _ in inspect.getmembers(result)} | set(result.__dataclass_fields__)
        assert "success" in names and "solved" not in names, result
    assert up.Status.SUCCESS.value == "success"
