"""Zones in 3D, a jump's back edge over a ridge, and the vertical profile in the recording.

Over or around is wired into the routes, and the airspace is judged over the DEM.

The mission flies east from home at 50 m relative over flat ground (or a synthetic DEM) at
300 m AMSL; a zone 100–300 m east of home blocks its leg (a 200 m wide box, 600 m deep: the
detour is about twice the leg).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uav_planner.cli import main
from uav_planner.geometry.frames import LocalFrame
from uav_planner.io import read_mission
from uav_planner.terrain import Terrain
from uav_planner.terrain.check import leg_ends
from uav_planner.terrain.zones import flat_terrain
from uav_planner.track import legs

HOME = (47.3, 8.3)
FRAME = LocalFrame(HOME[0], HOME[1], 0.0)
FENCE = ((-600, -900), (1000, -900), (1000, 900), (-600, 900))
"""An inclusion fence around it all (the airspace report weighs the zones in the fence)."""


def _ll(x: float, y: float) -> tuple[float, float]:
    lat, lon = FRAME.to_geo(np.array([[x, y]]))[0]
    return float(lat), float(lon)


def _plan(tmp: Path, z: float = 50.0, vehicle: int = 2, *, fence: bool = True) -> Path:
    def item(command: int, frame: int, lat: float, lon: float, alt: float) -> dict[str, Any]:
        return {"type": "SimpleItem", "command": command, "frame": frame, "autoContinue": True,
                "params": [0, 2.0, 0, None, lat, lon, alt], "doJumpId": 1}  # fmt: skip

    east = _ll(400, 0)
    items = [item(22, 3, 0, 0, z), item(16, 3, *HOME, z), item(16, 3, *east, z)]
    items.append(item(20, 2, 0, 0, 0))
    doc = {"fileType": "Plan", "version": 1, "groundStation": "test",
           "mission": {"version": 2, "firmwareType": 12, "vehicleType": vehicle,
                       "cruiseSpeed": 15, "hoverSpeed": 5,
                       "plannedHomePosition": [*HOME, 300.0], "items": items},
           "geoFence": {"version": 2, "circles": [], "polygons": [{"version": 1, "inclusion": True,
                        "polygon": [list(_ll(x, y)) for x, y in FENCE]}]},
           "rallyPoints": {"version": 2, "points": []}}  # fmt: skip
    if not fence:
        doc["geoFence"] = {"version": 2, "circles": [], "polygons": []}
    path = tmp / "east.plan"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _zones(tmp: Path, lower: float | None, upper: float, half_m: float = 300.0) -> Path:
    ring = [_ll(100, -half_m), _ll(300, -half_m), _ll(300, half_m), _ll(100, half_m)]
    coords = [[lon, lat] for lat, lon in [*ring, ring[0]]]
    layer: dict[str, Any] = {"upper": upper, "upperReference": "AGL", "uom": "m"}
    if lower is not None:
        layer |= {"lower": lower, "lowerReference": "AGL"}
    feature = {"type": "Feature",
               "geometry": {"type": "Polygon", "coordinates": [coords], "layer": layer},
               "properties": {"identifier": "LOW1", "country": "CHE", "variant": "COMMON",
                              "type": "PROHIBITED", "name": [{"text": "Low", "lang": "en-GB"}],
                              "zoneAuthority": [{"name": [{"text": "Test", "lang": "en-GB"}]}]}}  # fmt: skip
    path = tmp / "zones.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}), "utf-8")
    return path


def _rows(path: Path) -> Counter[str]:
    """Rows per entity of a recording."""
    from rerun.chunk import RrdReader

    rows: Counter[str] = Counter()
    for chunk in RrdReader(str(path)).stream().to_chunks():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _crossing(report: dict[str, Any]) -> dict[str, Any]:
    (leg,) = [g for g in report["legs"] if g["to"] == "mission.items[2]"]
    return leg


def _over_zone(
    path: Path, ground: Terrain | None = None, home_m: float = 300.0, half_m: float = 300.0
) -> tuple[float, float]:
    """The lowest and highest altitude AMSL the written route flies over the zone ± 5 m."""
    m = read_mission(path)
    flat = ground or flat_terrain(home_m, [HOME, _ll(400, 0)])
    low, high = math.inf, -math.inf
    for leg in legs(m):
        z0, z1, _ = leg_ends(m, leg, flat, home_m)
        for f in np.linspace(0.0, 1.0, 401):
            lat = leg.a[0] + f * (leg.b[0] - leg.a[0])
            lon = leg.a[1] + f * (leg.b[1] - leg.a[1])
            x, y = FRAME.point_to_local((lat, lon))
            if 95.0 <= x <= 305.0 and abs(y) <= half_m + 5.0:
                low = min(low, z0 + f * (z1 - z0))
                high = max(high, z0 + f * (z1 - z0))
    return low, high


def test_u_space_zones_are_weighed_for_a_mission_without_a_fence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Most real files have no geofence: the zones that meet the mission's area still apply."""
    plan = str(_plan(tmp_path, fence=False))
    report = _run(["plan", plan, "--zones", str(_zones(tmp_path, 0.0, 115.0))], capsys)
    assert _crossing(report)["status"] == "rerouted"  # its ceiling is too high to pass over
    assert [(z["identifier"], z["applied"]) for z in report["zones"]] == [("LOW1", True)]


def test_over_a_low_zone_when_shorter_and_its_fence_left_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.plan"
    argv = ["plan", str(_plan(tmp_path)), "--zones", str(_zones(tmp_path, 0.0, 60.0))]
    report = _run([*argv, "--out", str(out)], capsys)
    leg = _crossing(report)
    rtl = report["legs"][-1]
    assert leg["status"] == "over" and rtl["kind"] == "rtl" and rtl["status"] == "over"
    assert report["over"] == 2
    assert leg["vertical"].startswith("over zone LOW1 at 370 m AMSL")
    assert "around" in leg["vertical"] and leg["new_length_m"] == leg["length_m"]
    times = leg["vertical_times_s"]
    # 400 m at 15 m/s and the climb of 20 m at 2.5 m/s at least, against a detour of some
    # 850 m at 15 m/s.
    assert 400 / 15 + 20 / 2.5 < times["over"] < times["around"] == pytest.approx(56.5, abs=1)
    # The ceiling (60 m AGL over 300 m) + the 10 m margin holds along the whole crossing.
    assert _over_zone(out)[0] >= 370.0 - 1e-3
    assert read_mission(out).no_fly == ()  # a 2D fence would breach over it
    assert any("left out of the written fence" in w for w in report["warnings"])
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "over zone LOW1 at 370 m AMSL" in text


def test_around_when_the_ceiling_is_too_high_or_max_agl_forbids(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = _plan(tmp_path)
    high = _run(["plan", str(plan), "--zones", str(_zones(tmp_path, 0.0, 115.0))], capsys)
    leg = _crossing(high)
    assert leg["status"] == "rerouted" and "over impossible" in leg["vertical"]
    low = str(_zones(tmp_path, 0.0, 60.0))
    capped = _run(["plan", str(plan), "--zones", low, "--max-agl", "65"], capsys)
    assert _crossing(capped)["status"] == "rerouted"
    assert "over impossible" in _crossing(capped)["vertical"]
    # A narrow zone: the detour is a few metres, cheaper than the climb of 20 m and back.
    narrow = _run(["plan", str(plan), "--zones", str(_zones(tmp_path, 0.0, 60.0, 8.0))], capsys)
    leg = _crossing(narrow)
    assert leg["status"] == "rerouted" and leg["vertical"].startswith("around zone LOW1")


def test_under_only_with_allow_under(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan, zones = str(_plan(tmp_path)), str(_zones(tmp_path, 55.0, 150.0))
    around = _run(["plan", plan, "--zones", zones], capsys)
    assert _crossing(around)["status"] == "rerouted"
    out = tmp_path / "under.plan"
    under = _run(["plan", plan, "--zones", zones, "--allow-under", "--out", str(out)], capsys)
    leg = _crossing(under)
    assert leg["status"] == "under" and leg["vertical"].startswith("under zone LOW1 at ")
    lowest = float(leg["vertical"].split(" at ")[1].split(" m AMSL")[0])
    assert 345.0 - 2.0 <= lowest <= 345.0  # the floor 355 m less the margin, within HUG_M
    assert _over_zone(out)[1] <= 345.0 + 1e-3  # the floor 355 m less the margin


def test_over_the_dem_with_terrain(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Over a DEM: the ceiling stands on the highest ground under the zone, the margin on top."""
    from test_cli_missions import _hill_tile

    plan = _plan(tmp_path)
    tile = _hill_tile(tmp_path, plan)  # a 40 m hill under the zone, SRTM's ±16 m margin
    out, rrd = tmp_path / "over.plan", tmp_path / "over.rrd"
    zones = str(_zones(tmp_path, 0.0, 60.0, 800.0))
    argv = ["plan", str(plan), "--zones", zones, "--terrain", str(tile), "--record", str(rrd),
            "--out", str(out), "--max-agl", "150"]  # fmt: skip
    report = _run(argv, capsys)
    leg = _crossing(report)
    ceiling = 340.0 + 16.0 + 60.0 + 10.0
    assert leg["status"] == "over" and leg["vertical"].startswith("over zone LOW1 at 426 m")
    checks = report["terrain"]["zones"]
    assert checks and min(c["margin_m"] for c in checks) >= 0
    assert min(c["margin_m"] for c in report["terrain"]["legs"]) >= 0
    t = Terrain.from_files([tile])
    home = report["terrain"]["home_ground_m"]
    assert _over_zone(out, t, home, 800.0)[0] >= ceiling - 1e-3
    # The recording holds the vertical profile beside the map: terrain, band, route, the zone.
    rows = _rows(rrd)
    for entity in ("terrain", "band/min", "band/max", "route", "items", "inserted", "zones/0"):
        assert rows[f"/profile/{entity}"] > 0, entity
    assert rows["/world/mission/routed"] > 0 and rows["/world/zones/passed"] > 0
    # Too low a --max-agl over the hill: around.
    capped = _run([*argv[:-2], "--max-agl", "120"], capsys)
    assert _crossing(capped)["status"] == "rerouted"


# -- a jump's back edge over a ridge -------------------------------------------------------------


def test_a_jump_over_the_ridge_gets_waypoints_on_its_back_edge_only() -> None:
    from terrain_dems import mission, post, ridge, terrain, waypoint

    from uav_planner.mission import Entry, MissionItem
    from uav_planner.terrain import TerrainOptions, apply_terrain, check_mission
    from uav_planner.track import jump_target
    from uav_planner.vocabulary import Command, Frame

    t = terrain(ridge(120, 500.0))
    jump = Entry(MissionItem(Command.DO_JUMP, Frame.MISSION, param1=1.0, param2=2.0), label="j")
    b, c = waypoint(post(100, 100), 350.0, label="b"), waypoint(post(180, 100), 350.0, label="c")
    d = waypoint(post(190, 110), 350.0, label="d")
    m = mission(post(60, 100), [waypoint(post(60, 100), 350.0, label="a"), b, c, jump, d])
    out, report = apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=250.0))
    labels = [e.label for e in out.entries]
    assert [x for x in labels if x] == ["a", "b", "c", "j", "d"]
    k = labels.index("j")
    user = out.entries[k].item
    # The user's jump (its repeats kept) lands on the back edge's first waypoint, after a
    # jump forever that its last pass takes on to d; the back edge ends with a jump to b.
    assert user.param2 == 2.0 and labels[int(user.param1)] == ""
    skip, back = out.entries[k + 1].item, out.entries[labels.index("d") - 1].item
    assert jump_target(out.entries[k + 1], len(out.entries)) == labels.index("d")
    assert skip.param2 == -1.0 and back.command == Command.DO_JUMP and back.param2 == -1.0
    assert labels[int(back.param1)] == "b"
    block = out.entries[int(user.param1) : labels.index("d") - 1]
    assert block and all(e.item.command == Command.NAV_WAYPOINT for e in block)
    assert max(e.item.z for e in block) >= 530.0 - 1e-6  # over the ridge at 30 m AGL
    checks = check_mission(out, t, 30.0, 250.0, report.home_ground_m)
    jumps = [c for c, leg in zip(checks, legs(out), strict=True) if leg.kind == "jump"]
    assert len(jumps) == 3 and min(c.margin_m for c in checks) >= 0.0
    added = [e for e in out.entries if not e.label and e.item.command == Command.NAV_WAYPOINT]
    assert report.added == len(added) and len(block) < len(added)  # b → c has its own


# -- the airspace judged over the DEM ------------------------------------------------------------


def test_assess_stands_agl_limits_on_the_dem_under_each_zone() -> None:
    from dataclasses import replace
    from datetime import UTC, datetime

    from terrain_dems import flat, mission, post, terrain, waypoint

    from uav_planner.airspace import Flight, Layer, Reference, Restriction, UasZone, Volume, assess
    from uav_planner.airspace.rules import AGL_DEM_NOTE, AGL_NOTE

    h = flat(300.0)
    h[90:111, 110:131] = 260.0  # a hollow 40 m below home under the zone
    t = terrain(h)
    ring = (post(105, 85), post(135, 85), post(135, 115), post(105, 115))
    layer = Layer(70.0, Reference.AGL, 150.0, Reference.AGL)
    zone = UasZone(
        "HOLLOW", Restriction.PROHIBITED, (Volume((ring,), layer),), (), UTC, post(120, 100)
    )
    fence = (post(20, 20), post(220, 20), post(220, 180), post(20, 180))
    m = replace(mission(post(40, 100), [waypoint(post(200, 100), 350.0)]), fence=(fence,))
    flight = Flight(datetime(2026, 6, 1, 10, tzinfo=UTC), 600.0, 50.0, home_amsl_m=300.0)
    flat_ground = assess([zone], m, flight)
    (d,) = flat_ground.decisions
    assert not d.applied and "misses the flight band 40–60" in d.reason
    assert AGL_NOTE in flat_ground.notes
    over_dem = assess([zone], m, flight, terrain=t)
    (d,) = over_dem.decisions
    # Its floor stands on the hollow's 260 m: 30 m above home, inside the flight band.
    assert d.applied and "= 30–150 m above home" in d.reason
    assert AGL_DEM_NOTE in over_dem.notes and AGL_NOTE not in over_dem.notes
    assert any(AGL_DEM_NOTE in line for line in over_dem.lines())


# -- a landing on higher ground ------------------------------------------------------------------


@pytest.mark.parametrize("vehicle", [1, 2], ids=["plane", "copter"])
def test_a_landing_on_ground_above_home_is_flown_in_the_band(vehicle: int) -> None:
    """The leg to a landing is flown at its start's altitude: the start holds the band there."""
    from dataclasses import replace

    from terrain_dems import cliff, mission, post, terrain, waypoint

    from uav_planner.mission import Entry, MissionItem, deg_e7
    from uav_planner.terrain import TerrainOptions, apply_terrain, check_mission
    from uav_planner.vocabulary import Command, Frame

    t = terrain(cliff(120, 300.0, 330.0))  # home at 300 m, the landing on the 330 m step
    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    at = post(160, 100)
    land = MissionItem(Command.NAV_LAND, rel, deg_e7(at[0]), deg_e7(at[1]), 0.0)
    entries = [
        Entry(MissionItem(Command.NAV_TAKEOFF, rel, 0, 0, 50.0), label="takeoff"),
        waypoint(post(100, 100), 50.0, rel, label="a"),
        Entry(land, label="land"),
    ]
    m = mission(post(40, 100), entries)
    m = replace(m, info=replace(m.info, vehicle_type=vehicle))
    out, report = apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=120.0))
    z = {e.label: e.item.z for e in out.entries}
    assert z["a"] == pytest.approx(60.0)  # raised so that it is 30 m above the landing's ground
    # A fixed wing flares for the ground at the landing's altitude: 30 m above home's there.
    assert z["land"] == pytest.approx(30.0 if vehicle == 1 else 0.0)
    assert min(c.margin_m for c in check_mission(out, t, 30.0, 120.0, 300.0)) >= 0.0
    assert report.worst_margin_m >= 0.0


def test_the_route_figure_draws_the_zones_passed_over(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The PNG shows a zone a leg passes over, though it is out of the workspace."""
    from matplotlib.figure import Figure

    drawn: list[list[str]] = []
    save = Figure.savefig

    def keep(fig: Figure, *args: Any, **kwargs: Any) -> None:
        drawn.append([str(line.get_label()) for ax in fig.axes for line in ax.get_lines()])
        save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    png = tmp_path / "route.png"
    argv = ["plan", str(_plan(tmp_path)), "--zones", str(_zones(tmp_path, 0.0, 60.0))]
    report = _run([*argv, "--plot", str(png)], capsys)
    assert _crossing(report)["status"] == "over" and png.stat().st_size > 0
    assert "zone passed over or under" in drawn[-1]
