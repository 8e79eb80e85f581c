"""``uav-planner survey AREA``: a flyable survey around the zones, through the CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon

from uav_planner.cli import main
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_mission
from uav_planner.io import read_mission
from uav_planner.mission import Mission
from uav_planner.planning.camera import CameraCalc
from uav_planner.vocabulary import Command

REAL = Path(__file__).parent / "data" / "real" / "plan"

# A 600 m × 550 m field with a 40 m mast zone inside and a no-fly strip from its west
# edge to 110 m short of its east edge.
FIELD = [(47.4000, 8.5400), (47.4000, 8.5480), (47.4050, 8.5480), (47.4050, 8.5400)]
MAST = (47.4020, 8.5430)
MAST_R = 40.0
STRIP = [(47.4038, 8.5390), (47.4038, 8.5465), (47.4040, 8.5465), (47.4040, 8.5390)]
CLEARANCE = 5.0

# A 1-inch 20 MP camera at 60 m: GSD 1.64 cm/px, footprint 90 m × 60 m.
CAMERA = [
    "--sensor-width", "13.2", "--sensor-height", "8.8", "--image-width", "5472",
    "--image-height", "3648", "--focal-length", "8.8", "--altitude", "60",
]  # fmt: skip
FOOTPRINT_SIDE_M = 5472 * (60 * 13.2 * 100 / (5472 * 8.8)) / 100


def _lonlat(ring: list[tuple[float, float]]) -> list[list[list[float]]]:
    return [[[lon, lat] for lat, lon in [*ring, ring[0]]]]


def _field(tmp_path: Path, **props: Any) -> Path:
    features = [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": _lonlat(FIELD)}},
        {
            "type": "Feature",
            "properties": {"role": "no-fly", "radius_m": MAST_R},
            "geometry": {"type": "Point", "coordinates": [MAST[1], MAST[0]]},
        },
        {"type": "Feature", "properties": {"role": "no-fly"}, "geometry": {"type": "Polygon", "coordinates": _lonlat(STRIP)}},
    ]  # fmt: skip
    path = tmp_path / "field.geojson"
    doc = {
        "type": "FeatureCollection",
        "properties": {"name": "field", **props},
        "features": features,
    }
    path.write_text(json.dumps(doc))
    return path


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["survey", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def _legs(mission: Mission, frame: LocalFrame) -> list[LineString]:
    pts = [(mission.home[0], mission.home[1])]
    pts += [(e.item.lat, e.item.lon) for e in mission.entries if e.item.has_position]
    local = frame.to_local(np.asarray(pts))
    return [
        LineString(local[k : k + 2])
        for k in range(len(local) - 1)
        if len(set(map(tuple, local[k : k + 2]))) == 2
    ]


def test_survey_of_a_field_around_a_mast_and_a_strip(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    area = _field(tmp_path, clearance_m=CLEARANCE)
    out, png = tmp_path / "field.plan", tmp_path / "field.png"
    code, stdout, err = _run(
        capsys, str(area), *CAMERA, "-o", str(out), "--png", str(png), "--json"
    )
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["coverage"] >= 0.99
    assert summary["no_fly_zones"] == 2 and summary["clearance_m"] == CLEARANCE
    assert summary["photos"] > 0 and summary["length_m"] > 0 and summary["flight_time_s"] > 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    mission = read_mission(out)
    # A complete mission: take-off at home, the survey with its camera, return to launch.
    commands = [e.item.command for e in mission.entries]
    assert commands[0] == Command.NAV_TAKEOFF and commands[-1] == Command.NAV_RETURN_TO_LAUNCH
    assert Command.DO_SET_CAM_TRIGG_DIST in commands
    assert (mission.entries[0].item.lat, mission.entries[0].item.lon) == pytest.approx(FIELD[0])
    # The package's route checker passes it, and no leg comes within the clearance of a zone.
    check_mission(mission, upload=True, consequence="")
    frame = LocalFrame(*FIELD[0])
    mast = Point(frame.point_to_local(MAST))
    strip = Polygon(frame.to_local(np.asarray(STRIP)))
    legs = _legs(mission, frame)
    assert min(leg.distance(mast) for leg in legs) >= MAST_R + CLEARANCE - 0.05
    assert min(leg.distance(strip) for leg in legs) >= CLEARANCE - 0.05
    # Coverage computed apart: the legs' strips of a footprint's width over the free area.
    free = Polygon(frame.to_local(np.asarray(FIELD))).difference(
        shapely.union_all([mast.buffer(MAST_R + CLEARANCE, 64), strip.buffer(CLEARANCE, 64)])
    )
    swept = shapely.union_all([leg.buffer(FOOTPRINT_SIDE_M / 2, cap_style="flat") for leg in legs])
    assert swept.intersection(free).area / free.area >= 0.99
    # The file keeps the zones it was planned around, so that `plan` knows them.
    assert len(mission.no_fly) == 1 and len(mission.no_fly_circles) == 1


def test_one_summary_line_and_a_waypoints_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "field.waypoints"
    args = [str(_field(tmp_path)), *CAMERA, "-o", str(out), "--home", "47.3995,8.5440"]
    code, stdout, _ = _run(capsys, *args, "--firmware", "ardupilot")
    assert code == 0
    (line,) = stdout.splitlines()
    assert "coverage" in line and "photos" in line and " km" in line and "min" in line
    mission = read_mission(out)
    assert mission.info.format == "wpl"
    assert mission.home == pytest.approx((47.3995, 8.5440))
    assert mission.entries[0].item.command == Command.NAV_TAKEOFF
    check_mission(mission, consequence="")


def test_a_plan_survey_reads_back_as_a_survey_and_plan_replans_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = REAL / "sky_mission__survey.plan"
    out = tmp_path / "sky.plan"
    manual = ["--spacing", "20", "--trigger-distance", "15", "--altitude", "45", "--angle", "30"]
    code, _, err = _run(capsys, str(source), *manual, "--alternate-transects", "-o", str(out))
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert all(i["type"] == "SimpleItem" for i in doc["mission"]["items"])
    back = read_mission(out)
    (survey,) = back.complex_items
    assert survey.kind == "survey" and survey.replanned
    raw = json.loads(survey.raw)
    original = json.loads(source.read_text())["mission"]["items"][1]
    assert raw["polygon"] == original["polygon"]  # the plan's survey polygon is the area
    assert raw["angle"] == 30 and raw["flyAlternateTransects"] is True
    camera = CameraCalc.from_qgc(raw["TransectStyleComplexItem"]["CameraCalc"])
    assert (camera.spacing_m, camera.trigger_distance_m, camera.distance_to_surface_m) == (
        20,
        15,
        45,
    )
    # `plan` with a zone across it replans it from those parameters.
    zone = tmp_path / "zone.geojson"
    centre = np.asarray(original["polygon"]).mean(axis=0)
    zone.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"role": "no-fly", "radius_m": 30},
                        "geometry": {"type": "Point", "coordinates": [centre[1], centre[0]]},
                    }
                ],
            }
        )
    )
    again = tmp_path / "again.plan"
    code = main(
        ["plan", str(out), "--no-fly", str(zone), "--planner", "shortest", "--out", str(again)]
    )
    assert code == 0
    assert "meets a zone: planned anew" in capsys.readouterr().out
    replanned = read_mission(again)
    trig = {
        e.item.param1 for e in replanned.entries if e.item.command == Command.DO_SET_CAM_TRIGG_DIST
    }
    assert trig == {0.0, 15.0}
    assert json.loads(replanned.complex_items[0].raw)["polygon"] == original["polygon"]


def test_a_plan_without_survey_surveys_its_geofence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fenced = json.loads((REAL / "sky_mission__survey.plan").read_text())
    corners = fenced["mission"]["items"][1]["polygon"]
    fenced["mission"]["items"] = []
    fenced["geoFence"]["polygons"] = [{"version": 1, "inclusion": True, "polygon": corners}]
    fenced["mission"]["plannedHomePosition"][:2] = np.mean(corners, axis=0).tolist()
    area = tmp_path / "fenced.plan"
    area.write_text(json.dumps(fenced))
    out = tmp_path / "out.plan"
    code, stdout, err = _run(capsys, str(area), *CAMERA, "-o", str(out), "--json")
    assert code == 0, err
    assert json.loads(stdout)["area"] == "the geofence inclusion polygon"
    mission = read_mission(out)
    assert mission.fence == read_mission(area).fence  # the fence bounds the flight
    check_mission(mission, consequence="")


def _error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    code, stdout, err = _run(capsys, *args)
    assert code == 2
    assert stdout == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    return err


def test_bad_options_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    area = str(_field(tmp_path))
    assert "no camera" in _error(capsys, area)
    assert "--focal-length" in _error(capsys, area, "--sensor-width", "13.2")
    assert "--spacing is a manual camera" in _error(capsys, area, *CAMERA, "--spacing", "10")
    assert "--gsd and --altitude" in _error(capsys, area, *CAMERA, "--gsd", "2")
    assert "--side-overlap" in _error(capsys, area, *CAMERA, "--side-overlap", "100")
    assert "-o" in _error(capsys, area, *CAMERA, "-o", str(tmp_path / "x.geojson"))


def test_bad_areas_are_one_line_exit_2_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.plan"
    line = tmp_path / "line.geojson"
    line.write_text(json.dumps({"type": "LineString", "coordinates": [[8.54, 47.4], [8.55, 47.4]]}))
    assert "a survey area is a GeoJSON Polygon" in _error(
        capsys, str(line), *CAMERA, "-o", str(out)
    )
    # The whole area inside a zone.
    inside = tmp_path / "inside.geojson"
    big = [(47.39, 8.53), (47.39, 8.56), (47.41, 8.56), (47.41, 8.53)]
    inside.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": _lonlat(FIELD)}},
                    {"type": "Feature", "properties": {"role": "no-fly"}, "geometry": {"type": "Polygon", "coordinates": _lonlat(big)}},
                ],
            }
        )
    )  # fmt: skip
    err = _error(capsys, str(inside), *CAMERA, "--home", "47.385,8.54", "-o", str(out))
    assert "inside.geojson" in err and "no-fly zones" in err
    # A plan with nothing to survey.
    corridor = REAL / "flypaw__aerpaw_corridor.plan"
    assert "no survey" in _error(capsys, str(corridor), *CAMERA, "-o", str(out))
    # Home inside a zone.
    err = _error(capsys, str(_field(tmp_path)), *CAMERA, "--home", "47.4020,8.5430", "-o", str(out))
    assert "home" in err
    assert not out.exists()
    assert "no such file" in _error(capsys, str(tmp_path / "missing.geojson"), *CAMERA)


@pytest.mark.parametrize("home", ["47.3995,8.5440", "47.4055,8.5440"], ids=["south", "north"])
def test_a_strip_across_the_whole_area_is_one_line_not_a_hang(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], home: str
) -> None:
    # The strip reaches past both edges of the flight's bound: one side cannot be reached from
    # the other. The cell order once looped for ever here (home north of the strip).
    across = [(47.4038, 8.5380), (47.4038, 8.5500), (47.4040, 8.5500), (47.4040, 8.5380)]
    area = tmp_path / "across.geojson"
    doc = json.loads(_field(tmp_path).read_text())
    doc["features"][2]["geometry"]["coordinates"] = _lonlat(across)
    area.write_text(json.dumps(doc))
    err = _error(capsys, str(area), *CAMERA, "--home", home, "-o", str(tmp_path / "o.plan"))
    assert "no route in the free space" in err
    assert not (tmp_path / "o.plan").exists()


def test_u_space_zones_over_the_area_become_no_fly_zones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A field with no zones or fence of its own around the industrial park's substation
    # (UPK0001, prohibited, permanent); home at its south-west corner, 300 m from it.
    from uav_planner.shipped import shipped_path

    zones = shipped_path("missions", "zones", "industrial_park.geojson")
    field = [(47.4015, 8.5480), (47.4015, 8.5545), (47.4062, 8.5545), (47.4062, 8.5480)]
    area = tmp_path / "substation.geojson"
    geometry = {"type": "Polygon", "coordinates": _lonlat(field)}
    area.write_text(json.dumps({"type": "Feature", "geometry": geometry}))
    out = tmp_path / "out.plan"
    args = [str(area), *CAMERA, "--zones", str(zones), "--at", "2026-12-19T10:00Z", "-o", str(out)]
    code, stdout, err = _run(capsys, *args, "--json")
    assert code == 0, err
    summary = json.loads(stdout)
    applied = {z["identifier"] for z in summary["zones"] if z["applied"]}
    assert "UPK0001" in applied
    assert summary["coverage"] >= 0.99
    mission = read_mission(out)
    assert mission.fence == ()  # the bound it was planned in is not written
    check_mission(mission, consequence="")
    substation = json.loads(zones.read_text())["features"][0]["geometry"]["coordinates"][0]
    frame = LocalFrame(*field[0])
    zone = Polygon(frame.to_local(np.asarray([(lat, lon) for lon, lat in substation])))
    assert min(leg.distance(zone) for leg in _legs(mission, frame)) >= CLEARANCE - 0.05
