"""Bad mission files: each gives one line naming the file, the field and what is wrong, exit 2."""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from uav_planner.cli import main
from uav_planner.errors import MissionFileError
from uav_planner.io import load_mission

LAT, LON = 47.3977, 8.5456
D = 1e-3  # about 111 m north, 75 m east


def _plan() -> dict[str, Any]:
    """A small valid plan as QGroundControl writes it: fence, one no-fly zone, a goal waypoint."""
    square = [[LAT, LON], [LAT, LON + 4 * D], [LAT + 4 * D, LON + 4 * D], [LAT + 4 * D, LON]]
    zone = [
        [LAT + D, LON + D],
        [LAT + D, LON + 3 * D],
        [LAT + 3 * D, LON + 3 * D],
        [LAT + 3 * D, LON + D],
    ]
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
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "plannedHomePosition": [LAT + 0.5 * D, LON + 0.5 * D, 400],
            "items": [goal],
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [
                {"version": 1, "inclusion": True, "polygon": square},
                {"version": 1, "inclusion": False, "polygon": zone},
            ],
        },
        "rallyPoints": {"version": 2, "points": []},
    }


def _geojson() -> dict[str, Any]:
    def point(role: str, lon: float, lat: float) -> dict[str, Any]:
        return {
            "type": "Feature",
            "properties": {"role": role},
            "geometry": {"type": "Point", "coordinates": [lon, lat]},
        }

    ring = [
        [LON, LAT],
        [LON + 4 * D, LAT],
        [LON + 4 * D, LAT + 4 * D],
        [LON, LAT + 4 * D],
        [LON, LAT],
    ]
    zone = [
        [LON + D, LAT + D],
        [LON + 3 * D, LAT + D],
        [LON + 3 * D, LAT + 3 * D],
        [LON + D, LAT + 3 * D],
        [LON + D, LAT + D],
    ]
    return {
        "type": "FeatureCollection",
        "properties": {"clearance_m": 5.0},
        "features": [
            {
                "type": "Feature",
                "properties": {"role": "fence"},
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            },
            {
                "type": "Feature",
                "properties": {"role": "no-fly"},
                "geometry": {"type": "Polygon", "coordinates": [zone]},
            },
            point("start", LON + 0.5 * D, LAT + 0.5 * D),
            point("goal", LON + 3.5 * D, LAT + 3.5 * D),
        ],
    }


def _edit(base: Callable[[], dict[str, Any]], change: Callable[[dict[str, Any]], Any]) -> str:
    doc = copy.deepcopy(base())
    change(doc)
    return json.dumps(doc)


def _set(obj: Any, keys: tuple[Any, ...], value: Any) -> None:
    for k in keys[:-1]:
        obj = obj[k]
    obj[keys[-1]] = value


def _del(obj: Any, keys: tuple[Any, ...]) -> None:
    for k in keys[:-1]:
        obj = obj[k]
    del obj[keys[-1]]


FENCE = ("geoFence", "polygons", 0, "polygon")
ZONE = ("geoFence", "polygons", 1, "polygon")
HOME = ("mission", "plannedHomePosition")
GOAL = ("mission", "items", 0, "params")

CASES: list[tuple[str, str, str, tuple[str, ...]]] = [
    ("not_json", "x.plan", "{ this is not JSON", ("line 1 column 3", "not valid JSON")),
    ("empty", "x.plan", "  \n", ("the file is empty",)),
    (
        "not_a_plan",
        "x.plan",
        json.dumps({"fileType": "GeoFence", "version": 1}),
        ("fileType", '"GeoFence"', "not a QGroundControl .plan"),
    ),
    (
        "plan_without_file_type",
        "x.plan",
        json.dumps({"mission": {}}),
        ("fileType", "has no fileType"),
    ),
    ("unknown_json", "x.json", json.dumps({"hello": 1}), ("not a mission file",)),
    ("json_array", "x.json", "[1, 2, 3]", ("not a mission file",)),
    (
        "geojson_feature",
        "x.geojson",
        json.dumps(_geojson()["features"][0]),
        ("type", '"Feature"', "a GeoJSON mission is a FeatureCollection"),
    ),
    (
        "missing_start",
        "x.plan",
        _edit(_plan, lambda d: _del(d, HOME)),
        ("mission.plannedHomePosition", "missing"),
    ),
    (
        "geojson_missing_start",
        "x.geojson",
        _edit(_geojson, lambda d: d["features"].pop(2)),
        ("features", "no start"),
    ),
    (
        "geojson_missing_goal",
        "x.geojson",
        _edit(_geojson, lambda d: d["features"].pop(3)),
        ("features", "no goal"),
    ),
    (
        "start_in_no_fly",
        "x.plan",
        _edit(_plan, lambda d: _set(d, HOME, [LAT + 2 * D, LON + 2 * D, 400])),
        ("home", "inside no-fly zone 0"),  # a plan's items are a whole mission: home, items
    ),
    (
        "goal_in_buffered_no_fly",
        "x.geojson",
        _edit(
            _geojson,
            lambda d: _set(
                d, ("features", 3, "geometry", "coordinates"), [LON + 3 * D + 0.00004, LAT + 2 * D]
            ),
        ),
        ("goal", "within the 5 m clearance of no-fly zone 0"),
    ),
    (
        "start_outside_fence",
        "x.plan",
        _edit(_plan, lambda d: _set(d, HOME, [LAT - D, LON + 2 * D, 400])),
        ("home", "outside the fence"),
    ),
    (
        "goal_outside_fence",
        "x.plan",
        _edit(_plan, lambda d: _set(d, (*GOAL, 4), LAT + 5 * D)),
        ("mission.items[0]", "outside the fence"),
    ),
    (
        "two_vertices",
        "x.plan",
        _edit(_plan, lambda d: _set(d, ZONE, [[LAT + D, LON + D], [LAT + 2 * D, LON + D]])),
        ("geoFence.polygons[1]", "2 distinct vertices, needs at least 3"),
    ),
    (
        "self_intersecting",
        "x.plan",
        _edit(
            _plan,
            lambda d: _set(
                d,
                ZONE,
                [
                    [LAT + D, LON + D],
                    [LAT + 3 * D, LON + 3 * D],
                    [LAT + D, LON + 3 * D],
                    [LAT + 3 * D, LON + D],
                ],
            ),
        ),
        ("geoFence.polygons[1]", "not simple", "Self-intersection"),
    ),
    (
        "zero_area",
        "x.geojson",
        _edit(
            _geojson,
            lambda d: _set(
                d,
                ("features", 1, "geometry", "coordinates"),
                [[[LON, LAT], [LON + D, LAT + D], [LON + 2 * D, LAT + 2 * D], [LON, LAT]]],
            ),
        ),
        ("features[1].geometry.coordinates[0]", "zero area"),
    ),
    (
        "nan_vertex",
        "x.plan",
        _edit(_plan, lambda d: _set(d, (*FENCE, 1, 0), float("nan"))),
        ("geoFence.polygons[0].polygon[1] latitude", "is nan, not a finite number"),
    ),
    (
        "infinite_radius",
        "x.plan",
        _edit(
            _plan,
            lambda d: _set(
                d,
                ("geoFence", "circles"),
                [
                    {
                        "version": 1,
                        "inclusion": False,
                        "circle": {
                            "center": [LAT + 3.5 * D, LON + 0.5 * D],
                            "radius": float("inf"),
                        },
                    }
                ],
            ),
        ),
        ("geoFence.circles[0].circle.radius", "is inf"),
    ),
    (
        "infinite_param",
        "x.plan",
        _edit(_plan, lambda d: _set(d, (*GOAL, 1), float("-inf"))),
        ("mission.items[0].params[1]", "is -inf"),
    ),
    (
        "latitude_out_of_range",
        "x.plan",
        _edit(_plan, lambda d: _set(d, (*FENCE, 2, 0), 91.0)),
        ("geoFence.polygons[0].polygon[2]", "latitude 91 is out of range"),
    ),
    (
        "longitude_out_of_range",
        "x.geojson",
        _edit(
            _geojson, lambda d: _set(d, ("features", 2, "geometry", "coordinates"), [190.0, LAT])
        ),
        ("features[2].geometry.coordinates", "longitude 190 is out of range"),
    ),
    (
        "swapped_lat_lon",
        "x.geojson",
        _edit(_geojson, lambda d: _set(d, ("features", 2, "geometry", "coordinates"), [LAT, LON])),
        ("start", "outside the fence"),
    ),
    (
        "negative_clearance",
        "x.plan",
        _edit(_plan, lambda d: _set(d, ("uavPlanner",), {"clearance_m": -1})),
        ("uavPlanner.clearance_m", "must be ≥ 0"),
    ),
    (
        "unlabelled_polygon",
        "x.geojson",
        _edit(_geojson, lambda d: _del(d, ("features", 1, "properties", "role"))),
        ("features[1].properties.role", 'role "fence" or "no-fly"'),
    ),
    (
        "second_start",
        "x.geojson",
        _edit(_geojson, lambda d: d["features"].append(copy.deepcopy(d["features"][2]))),
        ("features[4]", "a second start"),
    ),
    (
        "bad_params",
        "x.plan",
        _edit(_plan, lambda d: _set(d, GOAL, [0, 0, 0])),
        ("mission.items[0].params", "expected a list of 7 values"),
    ),
]


@pytest.mark.parametrize(("case", "name", "text", "expected"), CASES, ids=[c[0] for c in CASES])
def test_bad_file_gives_one_line_and_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    name: str,
    text: str,
    expected: tuple[str, ...],
) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MissionFileError) as info:
        load_mission(path)
    assert info.value.path == path and info.value.exit_code == 2
    rc = main(["validate", str(path)])
    out, err = capsys.readouterr()
    assert rc == 2, case
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert str(path) in lines[0]
    for fragment in expected:
        assert fragment in lines[0], (fragment, lines[0])


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(tmp_path / "nope.plan")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_the_valid_bases_are_valid(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The bad files above are these bases with one thing broken, so the bases must read as the
    # mission they describe, and validate cleanly.
    # A plan without the uavPlanner key gets the stated default clearance (5 m), never 0 m.
    for name, make, clearance_m in (("ok.plan", _plan, 5.0), ("ok.geojson", _geojson, 5.0)):
        path = tmp_path / name
        path.write_text(json.dumps(make()))
        m = load_mission(path)
        assert m.home == pytest.approx((LAT + 0.5 * D, LON + 0.5 * D), abs=1e-9), name
        assert m.goal == pytest.approx((LAT + 3.5 * D, LON + 3.5 * D), abs=1e-9), name
        assert (len(m.fence), len(m.no_fly), m.clearance_m) == (1, 1, clearance_m), name
        assert main(["validate", str(path)]) == 0
        assert capsys.readouterr().err == ""


def test_goal_override_makes_a_goal_less_plan_usable(tmp_path: Path) -> None:
    path = tmp_path / "nogoal.plan"
    path.write_text(_edit(_plan, lambda d: _set(d, ("mission", "items"), [])))
    m = load_mission(path, goal=(LAT + 3.5 * D, LON + 3.5 * D))
    assert m.goal == (LAT + 3.5 * D, LON + 3.5 * D)
    assert m.altitude_m == 30.0


def test_bad_overrides_name_the_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "ok.plan"
    path.write_text(json.dumps(_plan()))
    assert main(["validate", str(path), "--goal", "95,8.5"]) == 2
    assert "--goal: latitude 95 is out of range" in capsys.readouterr().err
    with pytest.raises(MissionFileError, match="--clearance: is -1, must be ≥ 0"):
        load_mission(path, clearance_m=-1.0)
    with pytest.raises(MissionFileError, match="--altitude: is nan"):
        load_mission(path, altitude_m=float("nan"))


def test_validate_names_each_of_several_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "ok.plan"
    good.write_text(json.dumps(_plan()))
    other = tmp_path / "ok.geojson"
    other.write_text(json.dumps(_geojson()))
    bad = tmp_path / "bad.plan"
    bad.write_text("{")
    assert main(["validate", str(good), str(other)]) == 0
    lines = capsys.readouterr().out.splitlines()
    # The plan's items are a whole mission: a line for its leg that crosses the zone, then its own.
    assert list(dict.fromkeys(line.split(": ")[0] for line in lines)) == [str(good), str(other)]
    # A bad file is one line on stderr; the others are still checked; the exit code says so.
    assert main(["validate", str(good), str(bad), str(other), "--json"]) == 2
    out, err = capsys.readouterr()
    assert len(err.splitlines()) == 1 and str(bad) in err
    report = json.loads(out)
    assert (report["valid"], report["invalid"]) == (2, 1)
    assert [m["file"] for m in report["missions"]] == [str(good), str(bad), str(other)]
    assert "error" in report["missions"][1] and "fence_area_m2" in report["missions"][2]


def test_a_goal_outside_the_fence_is_named_as_the_user_gave_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    local_map = Path(__file__).resolve().parents[1] / "missions" / "bench" / "dense_1.json"
    assert main(["validate", str(local_map), "--goal", "47.5,8.6"]) == 2
    err = capsys.readouterr().err
    assert "goal (47.5000000, 8.6000000) is outside the fence" in err  # not metres
