"""``--no-fly FILE``: zones from a .plan, GeoJSON, WPL fence or MAVProxy fence, told by content."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from uav_planner.errors import MissionFileError
from uav_planner.io.nofly import Zones, read_no_fly
from uav_planner.io.qgc_plan import _geofence

REAL = Path(__file__).parent / "data" / "real"
HOME = "0\t1\t0\t16\t0\t0\t0\t0\t-35.3632621\t149.1652374\t584.0\t1\n"


def _counts(z: Zones) -> tuple[int, int, int, int]:
    return len(z.fence), len(z.no_fly), len(z.fence_circles), len(z.no_fly_circles)


def test_plan_geofence() -> None:
    path = REAL / "plan" / "PX4__multicopter_mission_geofence_avoid.plan"
    z = read_no_fly(path)
    assert z.format == "plan" and _counts(z) == (1, 1, 0, 1)
    assert (z.fence, z.no_fly, z.fence_circles, z.no_fly_circles) == _geofence(
        path, json.loads(path.read_text())
    )


def test_plan_without_zones_says_so() -> None:
    path = REAL / "plan" / "Autonomous-Drone__mission.plan"
    assert not any(_geofence(path, json.loads(path.read_text())))
    with pytest.raises(MissionFileError, match="holds no zones"):
        read_no_fly(path)


def test_geojson_zones_need_no_start(tmp_path: Path) -> None:
    ring = [[8.54, 47.39], [8.55, 47.39], [8.55, 47.40], [8.54, 47.40], [8.54, 47.39]]
    doc = {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "properties": {"role": "fence"},
             "geometry": {"type": "Polygon", "coordinates": [ring]}},
            {"type": "Feature", "properties": {"role": "no-fly", "radius_m": 40},
             "geometry": {"type": "Point", "coordinates": [8.545, 47.395]}},
        ],
    }  # fmt: skip
    path = tmp_path / "zones.txt"  # the suffix says nothing
    path.write_text(json.dumps(doc))
    z = read_no_fly(path)
    assert z.format == "geojson" and _counts(z) == (1, 0, 0, 1)
    assert z.no_fly_circles[0].center == (47.395, 8.545) and z.no_fly_circles[0].radius_m == 40
    assert len(z.fence[0]) == 4


@pytest.mark.parametrize(
    ("name", "counts"),
    [
        ("ardupilot__rover-path-planning-fence.txt", (1, 1, 0, 1)),
        ("ardupilot__rover-path-bendyruler-fence.txt", (1, 0, 0, 2)),
        ("Infra-Drone__fence.waypoints", (1, 0, 0, 0)),  # a home row first
        ("MAVProxy__springvalleybottom-foamy-fence.txt", (1, 0, 0, 0)),  # a return point first
        ("bvlos-full__fence.txt", (1, 0, 0, 0)),
    ],
)
def test_wpl_fence_files(name: str, counts: tuple[int, int, int, int]) -> None:
    z = read_no_fly(REAL / "wpl" / name)
    assert z.format == "wpl" and _counts(z) == counts


def test_mavproxy_point_fence_by_content(tmp_path: Path) -> None:
    path = tmp_path / "fence.plan"  # the content decides, not the suffix
    shutil.copy(REAL / "other" / "ardupilot__CMAC-fence.txt", path)
    z = read_no_fly(path)
    assert z.format == "mavproxy" and _counts(z) == (1, 0, 0, 0)
    lines = (REAL / "other" / "ardupilot__CMAC-fence.txt").read_text().split("\n")
    first_vertex = tuple(float(v) for v in lines[1].split())
    assert len(z.fence[0]) == 4 and z.fence[0][0] == first_vertex  # no return point, not closed


def test_home_circle_is_centred_on_home(tmp_path: Path) -> None:
    path = tmp_path / "f.waypoints"
    path.write_text("QGC WPL 110\n" + HOME + "1\t0\t0\t5005\t150\t0\t0\t0\t0\t0\t0\t1\n")
    z = read_no_fly(path)
    assert _counts(z) == (0, 0, 1, 0)
    circle = z.fence_circles[0]
    assert circle.radius_m == 150
    assert circle.center == pytest.approx((-35.3632621, 149.1652374), abs=1e-7)
    moved = read_no_fly(path, home=(-35.0, 149.0)).fence_circles[0]
    assert moved.center == (-35.0, 149.0)


def test_home_circle_without_home(tmp_path: Path) -> None:
    path = tmp_path / "f.waypoints"
    path.write_text("QGC WPL 110\n0\t0\t0\t5005\t150\t0\t0\t0\t0\t0\t0\t1\n")
    with pytest.raises(MissionFileError, match=r"line 2: a home-circle fence item \(5005\)"):
        read_no_fly(path)
    assert read_no_fly(path, home=(1.0, 2.0)).fence_circles[0].center == (1.0, 2.0)


@pytest.mark.parametrize(
    ("path", "match"),
    [
        (REAL / "other" / "mission-uploader__fence.txt", "its first line is comma-separated"),
        (REAL / "other" / "qgc__waypoints_A0_circlev13_redesign.txt", "its first line is '0"),
        (REAL / "other" / "MAVProxy__cmac-foamy-rally.txt", "is a MAVProxy rally file"),
        (REAL / "wpl" / "waypoints__rally.waypoints", "is a rally point file"),
        (REAL / "wpl" / "MAVProxy__cmac-foamy-mission-cw.txt", "is a mission file"),
        (REAL / "other" / "qgc__OldFileFormat.mission", "neither a QGC .plan"),
        (REAL / "wpl" / "fence_test__mission.waypoints", "line 3: a polygon of 5 vertices"),
    ],
    ids=lambda v: v.name if isinstance(v, Path) else "",
)
def test_what_is_no_fence_file_is_one_line(path: Path, match: str) -> None:
    with pytest.raises(MissionFileError, match=match) as e:
        read_no_fly(path)
    message = str(e.value)
    assert "\n" not in message
    if "first line" in message or "neither" in message:
        assert ".plan" in message and "GeoJSON" in message and "WPL" in message


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.txt"
    path.write_text("\n# nothing\n")
    with pytest.raises(MissionFileError, match="not a fence file: it is empty"):
        read_no_fly(path)
