"""``plan`` and ``validate`` for Mission Planner and QGroundControl users' own files."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uav_planner.bench.corpus import closest_approach, lost_items
from uav_planner.cli import main
from uav_planner.geometry.frames import LocalFrame
from uav_planner.io import read_mission
from uav_planner.io.wpl import wpl_text
from uav_planner.mission import MissionItem, deg_e7
from uav_planner.vocabulary import Command, Frame, MissionType

REAL = Path(__file__).parent / "data" / "real"
CMAC = REAL / "wpl" / "MAVProxy__cmac-foamy-mission-ccw.txt"


def _exclusion_fence(path: Path, mission_file: Path, leg: tuple[int, int], half_m: float) -> Path:
    """A WPL fence file (home row, then one 5002 square) across the leg between two entries."""
    m = read_mission(mission_file)
    frame = LocalFrame(*m.frame_origin)
    a, b = (frame.point_to_local((m.entries[k].item.lat, m.entries[k].item.lon)) for k in leg)
    mid = (np.asarray(a) + np.asarray(b)) / 2
    signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], dtype=np.float64)
    corners = mid + half_m * signs
    geo = frame.to_geo(np.asarray(corners))
    home = MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL, deg_e7(m.home[0]), deg_e7(m.home[1]))
    vertex = Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    vertices = [
        MissionItem(vertex, Frame.GLOBAL, deg_e7(lat), deg_e7(lon), param1=4.0) for lat, lon in geo
    ]
    vertices = [replace(v, mission_type=MissionType.FENCE) for v in vertices]
    path.write_text(wpl_text([home, *vertices]))
    return path


def test_a_mission_planner_user_plans_with_a_fence_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fence = _exclusion_fence(tmp_path / "fence.waypoints", CMAC, (1, 2), 20.0)
    out = tmp_path / "out.waypoints"
    assert main(["plan", str(CMAC), "--no-fly", str(fence), "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rerouted"] >= 1 and report["clearance_source"] == "default"
    assert report["outputs"] == [str(out)]
    before, after = read_mission(CMAC), read_mission(out)
    assert lost_items(before, after) == []
    assert after.info.home_row == before.info.home_row  # the home row as Mission Planner wrote it
    # The zones do not travel in the mission file: check the legs against them again.
    zones = read_mission(out, clearance_m=5.0)
    from uav_planner.io import add_no_fly

    assert closest_approach(add_no_fly(zones, fence)) >= 5.0 - 0.02


def test_a_qgc_user_plans_a_plan_with_its_own_geofence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A real .plan with inclusion and exclusion zones of its own: routed, the rest kept."""
    src = REAL / "plan" / "HKU-UAS-obstacle-avoidance__mission.plan"
    out = tmp_path / "out.plan"
    assert main(["plan", str(src), "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["items_in"] == len(read_mission(src).entries)
    after = read_mission(out)
    assert lost_items(read_mission(src), after) == []
    assert after.info.firmware_type == 12  # PX4's, as the file said
    doc, before = json.loads(out.read_text()), json.loads(src.read_text())
    assert doc["geoFence"] == before["geoFence"] and doc["rallyPoints"] == before["rallyPoints"]


def test_nothing_to_avoid_writes_the_mission_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.waypoints"
    assert main(["plan", str(CMAC), "--out", str(out)]) == 0
    assert "nothing to avoid" in capsys.readouterr().out
    assert out.read_text() == CMAC.read_text().replace("\r\n", "\n")


def test_validate_names_the_legs_that_cross(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fence = _exclusion_fence(tmp_path / "fence.waypoints", CMAC, (1, 2), 20.0)
    assert main(["validate", str(CMAC), "--no-fly", str(fence)]) == 0
    text = capsys.readouterr().out
    assert "item 2 (line 4) → item 3 (line 5): crosses no-fly zone 0" in text
    # ArduPlane takes off where it is; nothing follows its forever loop in sequence.
    assert "11 items, 8 legs, 1 crossing a zone" in text


def test_a_waypoint_inside_a_zone_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fence = _exclusion_fence(tmp_path / "fence.waypoints", CMAC, (2, 2), 15.0)  # round item 3
    assert main(["plan", str(CMAC), "--no-fly", str(fence)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "item 3 (line 5)" in err[0] and "inside no-fly zone 0" in err[0]


def _hill_tile(folder: Path, mission_file: Path) -> Path:
    """A 3″ SRTM tile under ``mission_file``: its home's height and a 40 m hill mid-mission."""
    m = read_mission(mission_file)
    lat0, lon0 = (int(np.floor(v)) for v in m.home)
    n = 1201
    rows, cols = np.indices((n, n), dtype=np.float64)
    lat, lon = lat0 + 1 - rows / (n - 1), lon0 + cols / (n - 1)
    pts = np.array([(e.item.lat, e.item.lon) for e in m.entries if e.item.has_position])
    mid = (pts.min(0) + pts.max(0)) / 2
    d = np.hypot(
        (lat - mid[0]) * 111_320.0, (lon - mid[1]) * 111_320.0 * np.cos(np.radians(mid[0]))
    )
    h = m.home_amsl_m + 40.0 * np.exp(-((d / 250.0) ** 2))
    name = f"{'N' if lat0 >= 0 else 'S'}{abs(lat0):02d}{'E' if lon0 >= 0 else 'W'}{abs(lon0):03d}"
    path = folder / f"{name}.hgt"
    np.round(h).astype(">i2").tofile(path)
    return path


def test_terrain_keeps_every_leg_in_the_band(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uav_planner.terrain import Terrain
    from uav_planner.terrain.check import check_mission

    survey = Path(__file__).resolve().parents[1] / "missions" / "examples" / "mavsdk_survey.plan"
    tile = _hill_tile(tmp_path, survey)
    out, profile = tmp_path / "out.plan", tmp_path / "profile.png"
    argv = ["plan", str(survey), "--terrain", str(tile), "--min-agl", "30", "--max-agl", "120",
            "--out", str(out), "--profile", str(profile), "--json"]  # fmt: skip
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["terrain"]["legs_checked"] > 0 and report["outputs"][-1] == str(profile)
    assert profile.read_bytes()[:4] == b"\x89PNG"
    after = read_mission(out)
    before = read_mission(survey)
    assert len(after.entries) >= len(before.entries)  # heights set, waypoints only added
    kept = [e.item.command for e in after.entries if e.label]
    assert kept == [e.item.command for e in before.entries]
    home = report["terrain"]["home_ground_m"]
    checks = check_mission(after, Terrain.from_files([tile]), 30.0, 120.0, home)
    assert checks and min(c.margin_m for c in checks) >= 0


def test_terrain_with_a_start_and_goal_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tile = tmp_path / "N47E008.hgt"
    np.zeros((1201, 1201), dtype=">i2").tofile(tile)
    default = Path(__file__).resolve().parents[1] / "missions" / "default.plan"
    assert main(["plan", str(default), "--terrain", str(tile)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shape a whole mission" in err[0]


def test_a_plane_file_is_routed_for_a_plane(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--vehicle file`` with a fixed wing's file: its rerouted leg is a Dubins route."""
    fence = _exclusion_fence(tmp_path / "fence.waypoints", CMAC, (1, 2), 20.0)
    out = tmp_path / "out.waypoints"
    argv = ["plan", str(CMAC), "--no-fly", str(fence), "--vehicle", "plane", "--out", str(out),
            "--json"]  # fmt: skip
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    rerouted = [leg for leg in report["legs"] if leg["status"] == "rerouted"]
    assert rerouted and all("turn radius route" in leg["reason"] for leg in rerouted)
    assert lost_items(read_mission(CMAC), read_mission(out)) == []
    assert main(["plan", str(CMAC), "--vehicle", "plane", "--max-bank", "90"]) == 2


def test_a_waypoints_mission_written_as_a_plan_reads_back_whole(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Mission Planner's file out as a .plan (a WPL row is no plan item): the same items."""
    fence = _exclusion_fence(tmp_path / "fence.waypoints", CMAC, (1, 2), 20.0)
    out = tmp_path / "out.plan"
    assert main(["plan", str(CMAC), "--no-fly", str(fence), "--out", str(out)]) == 0
    back = read_mission(out)
    assert back.entries and back.info.firmware_type == 3  # ArduPilot's, as WPL 110 is
    assert lost_items(read_mission(CMAC), back) == []


def test_validate_flies_a_planes_file_as_its_firmware_would(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``validate`` on a plane's file: glide slopes, and the flown track through a zone."""
    fw = REAL / "plan" / "PX4__FW_mission_1.plan"
    assert main(["validate", str(fw)]) == 0
    out = capsys.readouterr().out
    assert "glide slope from item 3 is 5.5°, steeper than PX4's FW_LND_ANG of 5°" in out
    assert main(["validate", str(fw), "--vehicle", "multicopter"]) == 0
    assert "glide slope" not in capsys.readouterr().out
    # A small zone halfway down the landing approach (item 3 → the NAV_LAND, item 4).
    m = read_mission(fw)
    a, b = (np.array([m.entries[k].item.lat, m.entries[k].item.lon]) for k in (3, 4))
    mid = (a + b) / 2
    d = 0.0002
    ring = [[mid[1] - d, mid[0] - d], [mid[1] + d, mid[0] - d], [mid[1] + d, mid[0] + d],
            [mid[1] - d, mid[0] + d], [mid[1] - d, mid[0] - d]]  # fmt: skip
    zone = tmp_path / "zone.geojson"
    zone.write_text(json.dumps({"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"role": "no-fly"},
        "geometry": {"type": "Polygon", "coordinates": [ring]}}]}))  # fmt: skip
    assert main(["validate", str(fw), "--no-fly", str(zone)]) == 0
    out = capsys.readouterr().out
    assert "as the firmware flies it, item 4: the flown track leaves the free space" in out
    assert "impossible: it is the landing approach of mission.items[4] and crosses" in out
