"""Hostile mission files, built by a seeded generator: each is one clean line and exit 2.

Every class here once crashed a reader with a traceback (huge integers, deep nesting, a clearance
of 1e308, local coordinates of 1e300), was accepted although it could not be flown or packed into
MAVLink (altitudes of 1e308, parameters beyond float32, commands above 65 535, frames above 255,
a fence circle of 10⁹ m), made the reader hang or grow without bound (a FIFO, ``/dev/zero``), or
printed what a terminal acts on (escapes, newlines, lone surrogates). The limits are those of
:mod:`uav_planner.io.checks`.
"""

from __future__ import annotations

import copy
import json
import math
import os
import random
import resource
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from time_limit import time_limit

from uav_planner.cli import main
from uav_planner.errors import MissionFileError
from uav_planner.io import checks, load_mission
from uav_planner.io.qgc_plan import read_plan_items
from uav_planner.io.wpl import read_wpl

SEED = 15
LAT, LON = 47.3977, 8.5456
D = 1e-3  # about 111 m north, 75 m east
HOLE = "@@HOSTILE@@"
"""A placeholder whose quoted JSON text is replaced by raw text (huge integers, deep nesting)."""

UPLOAD = ["--connection", "udpout:127.0.0.1:9", "--timeout", "0.5"]
"""Nothing listens there: a file that is read at all makes upload wait for a heartbeat."""


def _plan() -> dict[str, Any]:
    """A valid plan: fence square, a fence circle, a no-fly square, a goal, a rally point."""
    square = [[LAT, LON], [LAT, LON + 4 * D], [LAT + 4 * D, LON + 4 * D], [LAT + 4 * D, LON]]
    zone = [[LAT + D, LON + D], [LAT + D, LON + 3 * D], [LAT + 3 * D, LON + 3 * D]]
    goal = {
        "type": "SimpleItem",
        "command": 16,
        "frame": 3,
        "autoContinue": True,
        "doJumpId": 1,
        "params": [0, 0, 0, None, LAT + 3.5 * D, LON + 3.5 * D, 30],
    }
    return {
        "fileType": "Plan",
        "version": 1,
        "mission": {
            "version": 2,
            "plannedHomePosition": [LAT + 0.5 * D, LON + 0.5 * D, 400],
            "items": [goal],
        },
        "geoFence": {
            "version": 2,
            "circles": [
                {"inclusion": True, "circle": {"center": [LAT + 2 * D, LON + 2 * D], "radius": 50}}
            ],
            "polygons": [
                {"inclusion": True, "polygon": square},
                {"inclusion": False, "polygon": zone},
            ],
        },
        "rallyPoints": {"version": 2, "points": [[LAT + 0.5 * D, LON + 3.5 * D, 20]]},
        "uavPlanner": {"version": 1, "name": "site", "altitude_m": 30, "clearance_m": 1},
    }


def _geojson() -> dict[str, Any]:
    """The same mission as GeoJSON (``[lon, lat]``)."""

    def feature(role: str, geometry: dict[str, Any], **props: Any) -> dict[str, Any]:
        return {"type": "Feature", "properties": {"role": role, **props}, "geometry": geometry}

    def point(lat: float, lon: float) -> dict[str, Any]:
        return {"type": "Point", "coordinates": [lon, lat]}

    square = [[LON, LAT], [LON + 4 * D, LAT], [LON + 4 * D, LAT + 4 * D], [LON, LAT + 4 * D]]
    zone = [[LON + D, LAT + D], [LON + 3 * D, LAT + D], [LON + 3 * D, LAT + 3 * D]]
    return {
        "type": "FeatureCollection",
        "properties": {"name": "site", "altitude_m": 30, "clearance_m": 1},
        "features": [
            feature("fence", {"type": "Polygon", "coordinates": [[*square, square[0]]]}),
            feature("no-fly", {"type": "Polygon", "coordinates": [[*zone, zone[0]]]}),
            feature("start", point(LAT + 0.5 * D, LON + 0.5 * D)),
            feature("goal", point(LAT + 3.5 * D, LON + 3.5 * D)),
            feature("fence", point(LAT + 2 * D, LON + 2 * D), radius_m=50),
            feature("rally", point(LAT + 0.5 * D, LON + 3.5 * D), alt_m=20),
        ],
    }


def _local() -> dict[str, Any]:
    """A local map in metres."""
    return {
        "name": "site",
        "frame": "local",
        "fence": [[0, 0], [400, 0], [400, 400], [0, 400]],
        "no_fly": [[[100, 100], [300, 100], [300, 300]]],
        "start": [50, 50],
        "goal": [350, 350],
        "altitude_m": 30,
        "clearance_m": 1,
    }


WPL_ROWS = [
    [0, 1, 0, 16, 0, 0, 0, 0, LAT, LON, 488, 1],
    [1, 0, 3, 22, 0, 0, 0, 0, LAT, LON, 30, 1],
    [2, 0, 3, 16, 0, 0, 0, 0, LAT + D, LON + D, 30, 1],
]


def _wpl(rows: list[list[Any]]) -> bytes:
    return ("QGC WPL 110\n" + "".join("\t".join(map(str, r)) + "\n" for r in rows)).encode()


Key = tuple[str | int, ...]
BASES = {"plan": _plan, "geojson": _geojson, "json": _local}
NUMBERS: dict[str, list[Key]] = {
    "plan": [
        ("mission", "plannedHomePosition", 0),
        ("mission", "plannedHomePosition", 2),
        ("mission", "items", 0, "params", 1),
        ("mission", "items", 0, "params", 6),
        ("mission", "items", 0, "command"),
        ("geoFence", "polygons", 0, "polygon", 1, 0),
        ("geoFence", "circles", 0, "circle", "radius"),
        ("rallyPoints", "points", 0, 2),
        ("uavPlanner", "clearance_m"),
        ("uavPlanner", "altitude_m"),
    ],
    "geojson": [
        ("properties", "altitude_m"),
        ("properties", "clearance_m"),
        ("features", 0, "geometry", "coordinates", 0, 1, 0),
        ("features", 2, "geometry", "coordinates", 1),
        ("features", 4, "properties", "radius_m"),
        ("features", 5, "properties", "alt_m"),
    ],
    "json": [("fence", 1, 0), ("no_fly", 0, 2, 1), ("start", 0), ("goal", 1), ("altitude_m",)],
}
"""Numeric fields of each base, by format (the file's extension)."""

ALTITUDES: dict[str, list[Key]] = {
    "plan": [
        ("mission", "plannedHomePosition", 2),
        ("mission", "items", 0, "params", 6),
        ("rallyPoints", "points", 0, 2),
        ("uavPlanner", "altitude_m"),
    ],
    "geojson": [("properties", "altitude_m"), ("features", 5, "properties", "alt_m")],
    "json": [("altitude_m",)],
}
CLEARANCE: dict[str, Key] = {
    "plan": ("uavPlanner", "clearance_m"),
    "geojson": ("properties", "clearance_m"),
    "json": ("clearance_m",),
}
NAME: dict[str, Key] = {"plan": ("uavPlanner", "name"), "geojson": ("properties", "name")}
RADIUS: dict[str, Key] = {
    "plan": ("geoFence", "circles", 0, "circle", "radius"),
    "geojson": ("features", 4, "properties", "radius_m"),
}
SPAN: dict[str, Key] = {
    "plan": ("geoFence", "polygons", 1, "polygon", 1, 0),
    "geojson": ("features", 1, "geometry", "coordinates", 0, 1, 1),
}
TERMINAL = ["\x1b[2J", "\x1b]0;owned\x07", "\n", "\r", "\x00", "\x9b", "\u202e", "\ud800", "\udfff"]
"""What a terminal acts on, or what cannot be encoded: escapes, newlines, NUL, a bidi override,
lone surrogates."""


@dataclass(frozen=True)
class Case:
    """One hostile file: its id, file name, bytes and fragments its one-line error contains."""

    id: str
    name: str
    data: bytes
    fragments: tuple[str, ...] = ()


def _set(doc: Any, key: Key, value: Any) -> Any:
    doc = copy.deepcopy(doc)
    node = doc
    for k in key[:-1]:
        node = node[k]
    node[key[-1]] = value
    return doc


def _text(doc: Any, raw: str = "") -> bytes:
    return json.dumps(doc).replace(f'"{HOLE}"', raw).encode()


def _digits(rng: random.Random, low: int, high: int) -> str:
    n = rng.randint(low, high)
    return str(rng.randint(1, 9)) + "".join(rng.choices("0123456789", k=n - 1))


def _big(rng: random.Random, low_exponent: float, *, signed: bool = False) -> float:
    """A float of magnitude 10^low_exponent to 1e308 (positive unless ``signed``)."""
    sign = rng.choice((1, -1)) if signed else 1
    return float(sign * 10 ** rng.uniform(low_exponent, 308))


def _many_vertices(ext: str, n: int) -> Any:
    ring = [
        (LAT + 2 * D + 2 * D * math.sin(t), LON + 2 * D + 2 * D * math.cos(t))
        for t in (2 * math.pi * k / n for k in range(n))
    ]
    if ext == "plan":
        return _set(_plan(), ("geoFence", "polygons", 0, "polygon"), [list(p) for p in ring])
    if ext == "geojson":
        lonlat = [[lon, lat] for lat, lon in ring]
        key: Key = ("features", 0, "geometry", "coordinates")
        return _set(_geojson(), key, [[*lonlat, lonlat[0]]])
    xy = [[200 + 150 * math.cos(2 * math.pi * k / n), 200 + 150 * math.sin(2 * math.pi * k / n)]
          for k in range(n)]  # fmt: skip
    return _set(_local(), ("fence",), xy)


def _many_zones(ext: str, n: int) -> Any:
    """``n`` small no-fly triangles in the fence's north-east corner."""
    corners = [
        (3.2 * D + (k % 100) * 0.008 * D, 3.2 * D + (k // 100) * 0.008 * D) for k in range(n)
    ]
    tri = [(0.0, 0.0), (0.004 * D, 0.0), (0.0, 0.004 * D)]
    if ext == "plan":
        polygons = [{"inclusion": False, "polygon": [[LAT + a + u, LON + b + v] for u, v in tri]}
                    for a, b in corners]  # fmt: skip
        return _set(_plan(), ("geoFence", "polygons"), _plan()["geoFence"]["polygons"] + polygons)
    if ext == "geojson":
        doc = _geojson()
        doc["features"] += [
            {
                "type": "Feature",
                "properties": {"role": "no-fly"},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [[[LON + b + v, LAT + a + u] for u, v in [*tri, tri[0]]]],
                },
            }
            for a, b in corners
        ]
        return doc
    return _set(_local(), ("no_fly",), [[[300 + x, 300 + y] for x, y in [(0, 0), (0.4, 0), (0, 0.4)]]
                                         for _ in range(n)])  # fmt: skip


def hostile_cases(seed: int) -> list[Case]:
    """Every hostile class, for every format, with seeded fields and magnitudes."""
    rng = random.Random(seed)
    out: list[Case] = []
    for ext, base in BASES.items():

        def add(kind: str, data: bytes, *fragments: str, ext: str = ext) -> None:
            out.append(Case(f"{ext}-{kind}", f"hostile.{ext}", data, fragments))

        doc = base()
        add("int309", _text(_set(doc, rng.choice(NUMBERS[ext]), HOLE), _digits(rng, 309, 4300)))
        add("int4301", _text(_set(doc, rng.choice(NUMBERS[ext]), HOLE), _digits(rng, 4301, 9000)))
        depth = rng.randint(1000, 5000)
        deep = "[" * depth + "]" * depth
        add("deep", _text(_set(doc, rng.choice(NUMBERS[ext]), HOLE), deep), "nested deeper")
        add("clearance", _text(_set(doc, CLEARANCE[ext], _big(rng, 300))), "at most 1e+06 m")
        altitude = _big(rng, 4.1)
        add("altitude", _text(_set(doc, rng.choice(ALTITUDES[ext]), altitude)), "10000")
        long_name = "n" * rng.randint(checks.MAX_NAME_CHARS + 1, 10_000)
        add("long_name", _text(_set(doc, NAME.get(ext, ("name",)), long_name)), "characters")
        n = checks.MAX_VERTICES + 1 + rng.randint(0, 1000)
        add("vertices", _text(_many_vertices(ext, n)), "vertices")
        add("zones", _text(_many_zones(ext, checks.MAX_ZONES + rng.randint(0, 100))), "zones")
        if ext in SPAN:  # a vertex at a far latitude (a 0 typed for a coordinate)
            add("span", _text(_set(doc, SPAN[ext], rng.uniform(-60, 30))), "1000 km limit")
        if ext in RADIUS:
            add("radius", _text(_set(doc, RADIUS[ext], _big(rng, 6.1))), "radius")
        if ext == "json":
            key = rng.choice([("start", 0), ("goal", 1), ("fence", 2, 0), ("no_fly", 0, 1, 1)])
            add(
                "local1e300", _text(_set(doc, key, _big(rng, 300, signed=True))), "out of the range"
            )
        if ext == "geojson":
            kind = rng.choice(TERMINAL[:4]) + "Point" + rng.choice(TERMINAL[2:])
            bad = _set(doc, ("features", 2, "geometry", "type"), kind)
            add("type", _text(bad), "cannot have role")
        if ext == "plan":
            key = ("mission", "items", 0, "params", rng.randint(0, 3))
            add("float32", _text(_set(doc, key, _big(rng, 38.6, signed=True))), "MAVLink float")
            command = rng.randint(2**16, 2**62)
            add("command", _text(_set(doc, ("mission", "items", 0, "command"), command)), "MAV_CMD")

    def wpl(kind: str, column: int, value: Any, *fragments: str) -> None:
        rows = copy.deepcopy(WPL_ROWS)
        rows[rng.randint(1, 2)][column] = value
        out.append(Case(f"waypoints-{kind}", "hostile.waypoints", _wpl(rows), fragments))

    wpl("command", 3, rng.randint(2**16, 2**62), "MAV_CMD")
    wpl("int309", 3, _digits(rng, 309, 4300), "MAV_CMD")
    wpl("frame", 2, rng.randint(256, 70_000), "MAV_FRAME")
    wpl("float32", rng.randint(4, 7), f"{_big(rng, 38.6, signed=True):g}", "MAVLink float")
    wpl("altitude", 10, f"{_big(rng, 4.1, signed=True):g}", "10000")
    rows = copy.deepcopy(WPL_ROWS[:1])
    n = checks.MAX_ITEMS + rng.randint(1, 100)
    rows += [[k, 0, 3, 16, 0, 0, 0, 0, LAT, LON, 30, 1] for k in range(1, n)]
    out.append(Case("waypoints-items", "hostile.waypoints", _wpl(rows), ("65535",)))
    return out


CASES = hostile_cases(SEED)


def _one_clean_line(err: str, path: Path) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert str(path) in lines[0] and lines[0].isprintable(), lines[0]
    return lines[0]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_file_is_one_clean_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: Case
) -> None:
    path = tmp_path / case.name
    path.write_bytes(case.data)
    if path.suffix == ".waypoints":
        with pytest.raises(MissionFileError):
            read_wpl(path)
        argv = ["upload", str(path), *UPLOAD]
    else:
        with pytest.raises(MissionFileError) as info:
            load_mission(path)
        assert info.value.path == path
        if path.suffix == ".plan" and "nested" not in str(info.value):
            with pytest.raises(MissionFileError):
                read_plan_items(path)  # what upload sends
        argv = ["validate", str(path)]
    assert main(argv) == 2, case.id
    out, err = capsys.readouterr()
    assert out == ""
    line = _one_clean_line(err, path)
    for fragment in case.fragments:
        assert fragment in line, (fragment, line)


def test_the_bases_are_valid(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Each hostile file is a base with one thing broken, so the bases must validate cleanly.
    for ext, base in BASES.items():
        path = tmp_path / f"ok.{ext}"
        path.write_text(json.dumps(base()))
        assert main(["validate", str(path)]) == 0, capsys.readouterr().err
    path = tmp_path / "ok.waypoints"
    path.write_bytes(_wpl(WPL_ROWS))
    assert len(read_wpl(path)) == 3


@pytest.mark.parametrize("ext", sorted(BASES))
def test_names_are_printed_escaped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], ext: str
) -> None:
    rng = random.Random(f"{SEED}-{ext}")
    name = "".join(rng.choice([*TERMINAL, "site", " ", "é"]) for _ in range(12)) + "\ud800"
    path = tmp_path / f"named.{ext}"
    path.write_text(json.dumps(_set(BASES[ext](), NAME.get(ext, ("name",)), name)))
    assert main(["validate", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    lines = out.splitlines()  # a plan's leg that crosses its zone has a line of its own
    assert 1 <= len(lines) <= 2 and all(line.isprintable() for line in lines), out
    out.encode("utf-8")
    assert "\\x1b" in out or "\\n" in out or "\\u202e" in out


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
@pytest.mark.parametrize("name", ["pipe.plan", "pipe.waypoints"])
def test_a_fifo_is_refused_without_blocking(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    path = tmp_path / name
    os.mkfifo(path)  # nobody ever writes to it
    argv = (
        ["upload", str(path), *UPLOAD] if name.endswith(".waypoints") else ["validate", str(path)]
    )
    with time_limit(5.0):  # a blocking open() is interrupted
        assert main(argv) == 2
    assert "not a regular file" in _one_clean_line(capsys.readouterr().err, path)


@pytest.mark.parametrize("ext", ["plan", "waypoints"])
def test_a_file_over_the_size_limit_is_refused_unread(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], ext: str
) -> None:
    path = tmp_path / f"huge.{ext}"
    with path.open("wb") as f:
        f.truncate(checks.MAX_FILE_BYTES + random.Random(SEED).randint(1, 4096))  # sparse
    argv = ["upload", str(path), *UPLOAD] if ext == "waypoints" else ["validate", str(path)]
    assert main(argv) == 2
    assert "64 MiB" in _one_clean_line(capsys.readouterr().err, path)


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
def test_dev_zero_is_refused_without_reading(tmp_path: Path) -> None:
    # In a child with 2 GiB of address space: a reader that reads it would run out of memory.
    run = subprocess.run(
        [sys.executable, "-m", "uav_planner", "validate", "/dev/zero"],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=_limit_memory,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])},
        check=False,
    )
    assert run.returncode == 2, run.stderr[-500:]
    assert run.stdout == ""
    assert "not a regular file" in _one_clean_line(run.stderr, Path("/dev/zero"))


def test_an_unhashable_type_field_is_one_clean_line(tmp_path: Path) -> None:
    """``"type": [...]`` in a file of no known format crashed the format guess (fuzz, seed 17)."""
    path = tmp_path / "odd.json"
    path.write_text('{"type": ["Feature"], "features": []}')
    with pytest.raises(MissionFileError, match="not a mission file"):
        load_mission(path)
