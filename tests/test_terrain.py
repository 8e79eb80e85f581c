"""Terrain: bounds along legs, safe heights, frames per autopilot, zones in 3D, the ground check.

The DEMs are synthetic with known answers (:mod:`terrain_dems`): a knife-edge ridge, a cliff and
a V valley, their margins 0 so that the answers are exact.
"""

from __future__ import annotations

import math
from datetime import UTC

import numpy as np
import pytest
import rerun as rr
from terrain_dems import cliff, flat, mission, post, ridge, terrain, valley, waypoint

from uav_planner.airspace.model import Layer, Reference, Restriction, UasZone, Volume
from uav_planner.errors import MissionError, OptionsError
from uav_planner.mavlink.client import FlightLog
from uav_planner.mission import Entry, Mission, MissionItem
from uav_planner.sim.flight import check_ground
from uav_planner.terrain import Profile, Terrain, TerrainOptions, apply_terrain, check_mission
from uav_planner.terrain.check import leg_ends
from uav_planner.terrain.geoid import GRID_ERROR_M, undulation_m
from uav_planner.terrain.zones import over_or_around, zone_bands
from uav_planner.track import legs
from uav_planner.viz.profile import log_profile, plot_profile, profile_along
from uav_planner.vocabulary import Autopilot, Command, Frame

HOME = post(40, 100)


def _ridge_mission(z: float = 350.0) -> Mission:
    return mission(
        HOME, [waypoint(post(60, 100), z, label="a"), waypoint(post(180, 100), z, label="b")]
    )


def _altitude_at(m: Mission, t: Terrain, lon: float, home_m: float) -> float:
    """The route's altitude AMSL where it passes longitude ``lon`` (legs along one row)."""
    for leg in legs(m):
        lo, hi = sorted((leg.a[1], leg.b[1]))
        if lo <= lon <= hi and leg.a[1] != leg.b[1]:
            z0, z1, _ = leg_ends(m, leg, t, home_m)
            return z0 + (lon - leg.a[1]) / (leg.b[1] - leg.a[1]) * (z1 - z0)
    raise AssertionError("no leg passes there")


# -- bounds ------------------------------------------------------------------------------------


def test_the_bound_along_a_leg_is_the_ridge_between_the_samples() -> None:
    t = terrain(ridge(120, 500.0))
    g = t.bounds(post(60, 100), post(180, 100))
    assert float(np.max(g.upper)) == 500.0 and float(np.min(g.lower)) == 300.0
    assert g.covered.all()
    # Off the ridge's column, the cells it crosses hold no ridge post.
    assert float(np.max(t.bounds(post(60, 100), post(110, 100)).upper)) == 300.0


def test_the_bound_takes_the_lateral_margin_and_the_accuracy() -> None:
    h = flat(300.0)
    h[104, 100] = 450.0  # one post 4 rows (about 370 m) south of the leg
    assert (
        float(np.max(terrain(h, lateral_m=0.0).bounds(post(60, 100), post(140, 100)).upper))
        == 300.0
    )
    wide = terrain(h, lateral_m=400.0)
    assert float(np.max(wide.bounds(post(60, 100), post(140, 100)).upper)) == 450.0
    acc = terrain(h, accuracy_m=16.0)
    g = acc.bounds(post(60, 100), post(140, 100))
    assert float(np.max(g.upper)) == 316.0 and float(np.min(g.lower)) == 284.0


def test_the_check_finds_the_worst_point_between_waypoints_exactly() -> None:
    t = terrain(ridge(120, 500.0))
    checks = check_mission(_ridge_mission(350.0), t, 30.0, 250.0, 300.0)
    ab = checks[1]
    assert ab.margin_m == pytest.approx(350.0 - 500.0 - 30.0, abs=1e-9)
    assert ab.worst == pytest.approx(post(120, 100), abs=1e-7)  # items hold degrees·1e7
    assert ab.lowest_agl_m == pytest.approx(-150.0, abs=1e-9)


# -- safe heights ------------------------------------------------------------------------------


def test_a_ridge_is_crossed_with_added_waypoints_only_where_needed() -> None:
    t = terrain(ridge(120, 500.0))
    out, report = apply_terrain(
        _ridge_mission(), t, TerrainOptions(min_agl_m=30.0, max_agl_m=250.0)
    )
    assert report.added >= 1 and report.worst_margin_m >= 0.0
    assert all(e.label == "" for e in out.entries if e.label not in ("a", "b"))
    assert out.entries[0].label == "a" and out.entries[-1].label == "b"
    assert _altitude_at(out, t, post(120, 100)[1], report.home_ground_m) >= 530.0 - 1e-6
    assert all(c.margin_m >= 0 for c in report.legs)
    assert report.to_dict()["added_waypoints"] == report.added
    assert "worst margin" in report.lines()[0]


def test_a_cliff_steeper_than_the_band_is_refused_naming_the_leg() -> None:
    t = terrain(cliff(120, 100.0, 300.0))
    m = _ridge_mission(200.0)
    with pytest.raises(MissionError, match=r"leg 2 a → b: no altitude keeps the band .*varies"):
        apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=120.0))
    out, report = apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=250.0))
    z = _altitude_at(out, t, post(119.5, 100)[1], report.home_ground_m)
    assert 330.0 - 1e-6 <= z <= 350.0 + 1e-6
    assert report.worst_margin_m >= 0


def test_a_valley_is_followed_down_to_keep_below_the_maximum() -> None:
    t = terrain(valley(120, 30, 200.0, 500.0))
    m = _ridge_mission(600.0)
    _, report = apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=120.0))
    assert report.added >= 1
    assert max(c.highest_agl_m for c in report.legs) <= 120.0 + 1e-6
    assert min(c.lowest_agl_m for c in report.legs) >= 30.0 - 1e-6
    with pytest.raises(MissionError, match="climb and descent limits"):
        apply_terrain(m, t, TerrainOptions(descent_m_s=0.3, climb_m_s=0.3, speed_m_s=15.0))


def test_the_constant_profile_holds_one_altitude_where_the_band_allows() -> None:
    t = terrain(flat(300.0))
    m = mission(
        HOME,
        [
            waypoint(post(60, 100), 340.0),
            waypoint(post(100, 100), 380.0),
            waypoint(post(140, 100), 360.0),
        ],
    )
    out, report = apply_terrain(m, t, TerrainOptions(profile=Profile.CONSTANT))
    assert {e.item.z for e in out.entries} == {340.0} and report.added == 0
    kept, _ = apply_terrain(m, t, TerrainOptions(profile=Profile.FOLLOW))
    assert [e.item.z for e in kept.entries] == [340.0, 380.0, 360.0]


def test_an_item_outside_the_band_is_moved_into_it_and_said() -> None:
    t = terrain(flat(300.0))
    m = mission(
        HOME,
        [waypoint(post(60, 100), 310.0, label="low"), waypoint(post(80, 100), 500.0, label="high")],
    )
    out, report = apply_terrain(m, t)
    assert [e.item.z for e in out.entries] == [330.0, 420.0]
    assert any(n.startswith("low: raised by 20.0 m") for n in report.notes)
    assert any(n.startswith("high: lowered by 80.0 m") for n in report.notes)


def _frames_mission(firmware: int) -> Mission:
    takeoff = Entry(
        MissionItem(Command.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT_INT, z=50.0), label="takeoff"
    )
    rel = waypoint(post(60, 100), 50.0, Frame.GLOBAL_RELATIVE_ALT_INT, "rel")
    ter = waypoint(post(80, 100), 60.0, Frame.GLOBAL_TERRAIN_ALT_INT, "terrain")
    w = waypoint(post(100, 100), 0.0).item
    calc = Entry(
        MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_INT, w.x, w.y, math.nan),
        label="calc",
        altitude_mode=3,
        altitude=45.0,
    )
    return mission(HOME, [takeoff, rel, ter, calc], firmware)


def test_ardupilot_keeps_each_frame_and_resolves_calculated_above_terrain() -> None:
    t = terrain(flat(300.0))
    out, _ = apply_terrain(_frames_mission(Autopilot.ARDUPILOTMEGA), t)
    got = {e.label: (e.item.frame, e.item.z, e.altitude_mode) for e in out.entries}
    assert got["takeoff"] == (Frame.GLOBAL_RELATIVE_ALT_INT, 50.0, None)
    assert got["rel"] == (Frame.GLOBAL_RELATIVE_ALT_INT, 50.0, None)
    assert got["terrain"] == (Frame.GLOBAL_TERRAIN_ALT_INT, 60.0, None)
    assert got["calc"] == (Frame.GLOBAL, 345.0, 3)  # QGC: AMSL at the ground + Altitude
    follow, _ = apply_terrain(
        _frames_mission(Autopilot.ARDUPILOTMEGA), t, TerrainOptions(terrain_frame=True)
    )
    rel = next(e for e in follow.entries if e.label == "rel")
    assert (rel.item.frame, rel.item.z) == (Frame.GLOBAL_TERRAIN_ALT_INT, 50.0)


def test_px4_gets_amsl_heights_from_the_dem() -> None:
    t = terrain(flat(300.0))
    out, report = apply_terrain(_frames_mission(Autopilot.PX4), t)
    got = {e.label: (e.item.frame, e.item.z) for e in out.entries}
    assert got == {
        "takeoff": (Frame.GLOBAL_INT, 350.0),
        "rel": (Frame.GLOBAL_INT, 350.0),
        "terrain": (Frame.GLOBAL_INT, 360.0),
        "calc": (Frame.GLOBAL, 345.0),
    }
    assert any("PX4 takes no terrain frames" in n for n in report.notes)


def test_a_mission_off_the_dem_names_the_uncovered_legs() -> None:
    t = terrain(flat(300.0))
    m = mission(
        HOME,
        [waypoint(post(60, 100), 350.0, label="in"), waypoint(post(400, 100), 350.0, label="out")],
    )
    with pytest.raises(MissionError, match=r"1 legs leave the DEM: leg 2 in → out"):
        apply_terrain(m, t)


@pytest.mark.parametrize(
    "kwargs",
    [{"min_agl_m": 130.0}, {"max_agl_m": math.nan}, {"climb_m_s": -1.0}, {"speed_m_s": 0.0}],
)
def test_bad_options_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(OptionsError):
        TerrainOptions(**kwargs)  # type: ignore[arg-type]


# -- zones -------------------------------------------------------------------------------------

_RING = (post(110, 95), post(130, 95), post(130, 105), post(110, 105))


def _zone(layer: Layer) -> UasZone:
    return UasZone("Z", Restriction.PROHIBITED, (Volume((_RING,), layer),), (), UTC, post(120, 100))


def test_zone_bands_stand_on_the_ground_under_them() -> None:
    h = flat(300.0)
    h[100, 120] = 380.0  # a hill inside the zone
    t = terrain(h)
    agl = zone_bands(_zone(Layer(20.0, Reference.AGL, 40.0, Reference.AGL)), t)[0]
    assert agl.ground_m == (300.0, 380.0)
    assert (agl.floor_m, agl.ceiling_m) == (320.0, 420.0)
    amsl = zone_bands(_zone(Layer(None, Reference.AMSL, 330.0, Reference.AMSL)), t)[0]
    assert (amsl.floor_m, amsl.ceiling_m) == (-math.inf, 330.0)
    wgs = zone_bands(_zone(Layer(None, Reference.AMSL, 400.0, Reference.WGS84)), t)[0]
    n = float(undulation_m(*post(120, 100)))
    assert wgs.ceiling_m == pytest.approx(400.0 - n + GRID_ERROR_M)


def test_over_when_it_is_shorter_in_time_else_around() -> None:
    t = terrain(flat(300.0))
    band = zone_bands(_zone(Layer(None, Reference.AGL, 40.0, Reference.AGL)), t)[0]
    a, b = post(60, 100), post(180, 100)
    direct = t.bounds(a, b).length_m
    opts = TerrainOptions()
    over = over_or_around(a, b, 340.0, 340.0, band, t, 2 * direct, opts, speed_m_s=10.0)
    assert over.choice == "over" and over.waypoints
    # It climbs from 340 m just before the zone to its ceiling + 10 m, holds, and descends.
    zs = [z for _, _, z in over.waypoints]
    assert max(zs) == pytest.approx(350.0) and min(zs) >= 340.0 - 1e-6
    assert "over zone Z at 350 m AMSL" in over.reason
    # Climbing at 5 m/s while it flies on at 10 m/s, a fixed wing's climb costs no time.
    assert over.time_s["over"] == pytest.approx(direct / 10.0)
    # A multicopter 30 m before the zone climbs 10 m at 2.5 m/s and descends at 1.5 m/s as it
    # goes: it pays for the climb, and a detour 30 m longer is quicker.
    start = post(109.5, 100)
    near_m = t.bounds(start, b).length_m
    near = over_or_around(
        start, b, 340.0, 340.0, band, t, near_m + 30.0, opts, speed_m_s=10.0, vehicle_type=2
    )
    assert near.choice == "around" and "over" in near.reason
    assert near.time_s["over"] > (near_m + 30.0) / 10.0
    tall = zone_bands(_zone(Layer(None, Reference.AGL, 200.0, Reference.AGL)), t)[0]
    high = over_or_around(a, b, 340.0, 340.0, tall, t, 10 * direct, opts, speed_m_s=10.0)
    assert high.choice == "around" and "over impossible" in high.reason


def test_under_only_when_allowed() -> None:
    t = terrain(flat(300.0))
    band = zone_bands(_zone(Layer(100.0, Reference.AGL, 300.0, Reference.AGL)), t)[0]
    a, b = post(60, 100), post(180, 100)
    args = (a, b, 350.0, 350.0, band, t, 1e9, TerrainOptions())
    assert (
        over_or_around(*args, speed_m_s=10.0).choice == "around"
    )  # 1e9 m: not possible in practice
    under = over_or_around(*args, speed_m_s=10.0, allow_under=True)
    assert under.choice == "under" and under.waypoints == ()


# -- the simulator's ground check and the figure ------------------------------------------------


def _flown(m: Mission, t: Terrain, home_m: float) -> FlightLog:
    """A perfect vehicle: positions every few metres along the legs, altitudes above home."""
    rows = []
    for leg in legs(m):
        z0, z1, _ = leg_ends(m, leg, t, home_m)
        for f in np.linspace(0.0, 1.0, 200):
            rows.append(
                (
                    leg.a[0] + f * (leg.b[0] - leg.a[0]),
                    leg.a[1] + f * (leg.b[1] - leg.a[1]),
                    z0 + f * (z1 - z0) - home_m,
                )
            )
    return FlightLog(np.asarray(rows), ())


def test_the_ground_check_counts_strikes_and_breaches() -> None:
    t = terrain(ridge(120, 500.0))
    m = _ridge_mission(350.0)
    bad = check_ground(_flown(m, t, 300.0), t, 300.0, 30.0, 250.0)
    assert bad.strikes and not bad.ok
    out, report = apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=250.0))
    good = check_ground(_flown(out, t, report.home_ground_m), t, report.home_ground_m, 30.0, 250.0)
    assert good.ok and good.lowest_agl_m >= 30.0 - 1e-6
    high = check_ground(_flown(_ridge_mission(620.0), t, 300.0), t, 300.0, 30.0, 120.0)
    assert high.breaches and not high.strikes


def test_the_profile_figure_and_recording_are_written(tmp_path: object) -> None:
    from pathlib import Path

    folder = Path(str(tmp_path))
    t = terrain(ridge(120, 500.0), accuracy_m=5.0)
    out, report = apply_terrain(
        _ridge_mission(), t, TerrainOptions(min_agl_m=30.0, max_agl_m=250.0)
    )
    band = zone_bands(_zone(Layer(None, Reference.AGL, 40.0, Reference.AGL)), t)
    p = profile_along(out, t, report.home_ground_m, 30.0, 250.0, band)
    assert p.zones and p.zones[0][4] == "Z" and len(p.inserted) == report.added
    assert np.all(p.route - p.ground >= 30.0 - 1e-6)
    plot_profile(p, folder / "profile.png", "ridge")
    assert (folder / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rec = rr.RecordingStream("terrain-test")
    rec.save(str(folder / "profile.rrd"))
    log_profile(rec, p)
    rec.flush()
    rec.disconnect()
    assert (folder / "profile.rrd").stat().st_size > 0


def test_a_return_home_over_the_ridge_gets_its_waypoints_before_the_rtl() -> None:
    t = terrain(ridge(120, 500.0))
    rtl = Entry(MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION), label="rtl")
    a, b = waypoint(post(150, 100), 350.0, label="a"), waypoint(post(100, 100), 350.0, label="b")
    m = mission(post(140, 100), [a, b, rtl])  # b is west of the ridge, home east of it
    out, report = apply_terrain(m, t, TerrainOptions(min_agl_m=30.0, max_agl_m=250.0))
    labels = [e.label for e in out.entries]
    k = labels.index("b")
    assert labels[-1] == "rtl" and k < len(labels) - 2  # waypoints between b and the RTL
    assert all(e.item.command == Command.NAV_WAYPOINT for e in out.entries[k + 1 : -1])
    assert all(c.margin_m >= 0 for c in report.legs)


def test_a_landing_is_flown_to_level_and_a_jump_that_needs_waypoints_is_refused() -> None:
    t = terrain(ridge(120, 500.0))
    land = Entry(
        MissionItem(Command.NAV_LAND, Frame.GLOBAL_RELATIVE_ALT_INT, *_xy(post(60, 100)), 0.0),
        label="land",
    )
    out, report = apply_terrain(mission(HOME, [waypoint(post(50, 100), 350.0), land]), t)
    assert [e.label for e in out.entries] == ["wp", "land"] and report.added == 0
    assert report.legs[-1].lowest_agl_m == pytest.approx(50.0)  # at 350 m to the landing
    jump = Entry(MissionItem(Command.DO_JUMP, Frame.MISSION, param1=0.0, param2=2.0), label="jump")
    m = mission(
        HOME,
        [
            waypoint(post(100, 100), 360.0, label="a"),
            waypoint(post(140, 100), 360.0, label="b"),
            jump,
        ],
    )
    with pytest.raises(MissionError, match="jump"):
        apply_terrain(m, terrain(ridge(120, 500.0)), TerrainOptions(max_agl_m=250.0))


def _xy(at: tuple[float, float]) -> tuple[int, int]:
    item = waypoint(at, 0.0).item
    return item.x, item.y


def test_the_public_api_names_the_terrain() -> None:
    import uav_planner as up

    assert up.apply_terrain is apply_terrain and up.Terrain is Terrain
    assert up.profile.plot_profile is plot_profile


def test_a_terrain_frame_leg_steeper_than_a_fixed_wing_climbs_is_said() -> None:
    t = terrain(cliff(120, 300.0, 400.0))
    m = mission(
        HOME,
        [
            waypoint(post(60, 100), 60.0, Frame.GLOBAL_TERRAIN_ALT_INT, "a"),
            waypoint(post(180, 100), 60.0, Frame.GLOBAL_TERRAIN_ALT_INT, "b"),
        ],
    )
    _, report = apply_terrain(m, t, TerrainOptions(gradient_limited=True))
    assert report.added == 0 and any("lags behind the ground" in n for n in report.notes)
    _, copter = apply_terrain(m, t, TerrainOptions(gradient_limited=False))
    assert not any("lags" in n for n in copter.notes)
