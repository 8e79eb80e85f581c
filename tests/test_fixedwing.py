"""Fixed wings: the airframe's numbers, the flown-track model, loiter circles and leg planning."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from uav_planner.flown import NavTarget, fly
from uav_planner.geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from uav_planner.geometry.workspace import Workspace
from uav_planner.mission import MissionItem, deg_e7
from uav_planner.planning.fixed_wing import (
    FixedWingOptions,
    check_flown,
    corner_waypoints,
    loiter_breaches,
    plan_leg_fixed_wing,
    predict_track,
)
from uav_planner.vehicle import Airframe, Firmware, G, VehicleKind, eas2tas, kind_of_mav_type
from uav_planner.vocabulary import Command, Frame

WP = Command.NAV_WAYPOINT


def test_turn_radius_l1_and_radii_follow_the_firmware_formulas() -> None:
    af = Airframe(cruise_m_s=20.0, max_bank_deg=30.0)
    assert af.turn_radius_m == pytest.approx(400 / (G * math.tan(math.radians(30))))
    assert af.turn_radius_m == pytest.approx(70.6, abs=0.1)  # the 71 m
    windy = Airframe(cruise_m_s=20.0, max_bank_deg=30.0, wind_m_s=10.0)
    assert windy.turn_radius_m == pytest.approx(af.turn_radius_m * 900 / 400)
    assert af.l1_distance_m == pytest.approx(0.75 * 20 * 20 / math.pi)  # ≈ 95 m
    assert af.loiter_radius() == pytest.approx(70.6, abs=0.1)  # 60 m is tighter than it can fly
    slow = Airframe(cruise_m_s=14.0, max_bank_deg=45.0)
    assert slow.loiter_radius() == 60.0  # ArduPlane WP_LOITER_RAD
    assert slow.with_options(firmware=Firmware.PX4).loiter_radius() == 80.0  # NAV_LOITER_RAD
    high = slow.with_options(altitude_amsl_m=2000.0)
    assert high.scale2 == pytest.approx(1.22, abs=0.01)  # the issue's ×1.22 at 2000 m
    assert high.loiter_radius(-100.0) == pytest.approx(100 * eas2tas(2000.0) ** 2)
    assert high.with_options(firmware=Firmware.PX4).loiter_radius(100.0) == 100.0


def test_turn_lead_is_arduplanes_scaled_distance_and_px4s_switch() -> None:
    af = Airframe(cruise_m_s=20.0)  # min(90, 95.5) = 90
    assert af.turn_lead_m(90) == pytest.approx(90.0)
    assert af.turn_lead_m(45) == pytest.approx(45.0)
    assert af.turn_lead_m(135) == pytest.approx(90.0)
    assert af.turn_lead_m(45, acceptance_m=30) == 30.0  # param2 replaces it
    slow = Airframe(cruise_m_s=10.0)  # L1 = 47.7 m < WP_RADIUS
    assert slow.turn_lead_m(90) == pytest.approx(slow.l1_distance_m)
    px4 = Airframe(firmware=Firmware.PX4)
    assert px4.turn_lead_m(10) == 70.0
    assert px4.turn_lead_m(10, acceptance_m=100) == 100.0
    assert px4.turn_lead_m(10, acceptance_m=30) == 70.0  # the controller's distance wins


@pytest.mark.parametrize(
    ("mav_type", "kind"),
    [
        (1, VehicleKind.FIXED_WING),
        (20, VehicleKind.VTOL),
        (22, VehicleKind.VTOL),
        (2, VehicleKind.MULTICOPTER),
        (13, VehicleKind.MULTICOPTER),
        (10, VehicleKind.ROVER),
        (None, VehicleKind.MULTICOPTER),
        (99, VehicleKind.OTHER),
    ],
)
def test_kind_from_mav_type(mav_type: int | None, kind: VehicleKind) -> None:
    assert kind_of_mav_type(mav_type) is kind
    af = Airframe.for_mav_type(mav_type, 12)
    assert af.kind is kind and af.firmware is Firmware.PX4
    assert af.fixed_wing == (kind in (VehicleKind.FIXED_WING, VehicleKind.VTOL))


@pytest.mark.parametrize(
    "bad",
    [
        {"cruise_m_s": 0.0},
        {"max_bank_deg": 90.0},
        {"wind_m_s": 25.0},
        {"wind_m_s": -1.0},
        {"loiter_radius_m": 0.0},
        {"glide_slope_deg": 50.0},
        {"wp_radius_m": float("nan")},
    ],
)
def test_bad_airframe_options_are_refused(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        Airframe(**bad)  # type: ignore[arg-type]


def test_turns_are_bank_limited_and_start_early() -> None:
    af = Airframe(cruise_m_s=20.0, max_bank_deg=30.0)
    corner, end = np.array([1000.0, 0.0]), np.array([1000.0, 1000.0])
    track = fly([NavTarget(1, WP, corner), NavTarget(2, WP, end)], af, (0.0, 0.0, 0.0))
    assert track.finished
    assert [s for s, _ in track.reached] == [1, 2]
    # Never tighter than the turn radius: heading rate ≤ g·tan φ / V.
    rate = np.abs(np.diff(np.unwrap(track.heading))) / track.dt_s
    assert rate.max() <= G * math.tan(math.radians(30)) / 20.0 + 1e-9
    # A 90° turn starts min(WP_RADIUS, L1) = 90 m before the corner (one step's slack).
    turning = np.flatnonzero(np.abs(track.xy[:, 1]) > 1e-6)[0]
    assert 1000 - track.xy[turning, 0] == pytest.approx(90.0, abs=20 * track.dt_s + 1e-6)
    # It then captures the new line and ends on it.
    assert abs(track.xy[-1, 0] - 1000.0) < 2.0


def test_px4_switches_70_m_early_whatever_the_turn() -> None:
    af = Airframe(firmware=Firmware.PX4)
    corner = np.array([1000.0, 0.0])
    for heading_out in (0.3, 1.2):
        end = corner + 500 * np.array([math.cos(heading_out), math.sin(heading_out)])
        track = fly([NavTarget(1, WP, corner), NavTarget(2, WP, end)], af, (0.0, 0.0, 0.0))
        switch = dict(track.reached)[1]
        assert 1000 - track.xy[switch, 0] == pytest.approx(70.0, abs=2.1)


def test_loiter_is_flown_on_its_circle_the_right_way_round() -> None:
    af = Airframe(cruise_m_s=16.0, max_bank_deg=40.0)
    centre = np.array([600.0, 0.0])
    for radius, sign in ((150.0, -1.0), (-150.0, 1.0)):  # positive: clockwise
        t = NavTarget(1, 18, centre, radius_m=radius, turns=2.0)
        track = fly([t], af, (0.0, 0.0, 0.0))
        assert track.finished
        reached = dict(track.reached)[1]
        on = track.xy[reached // 2 : reached]  # the second turn: settled on the circle
        dist = np.hypot(*(on - centre).T)
        assert np.abs(dist - 150.0).max() < 3.0
        rel = on - centre
        turn = np.diff(np.unwrap(np.arctan2(rel[:, 1], rel[:, 0])))
        assert np.sign(turn.sum()) == sign


def test_wind_drifts_the_track_but_it_still_reaches_the_line() -> None:
    af = Airframe(cruise_m_s=20.0, wind_m_s=10.0)
    end = np.array([2000.0, 0.0])
    track = fly([NavTarget(1, WP, end)], af, (0.0, 0.0, 0.0), wind=(0.0, 10.0))
    assert track.finished
    assert np.abs(track.xy[len(track.xy) // 2 :, 1]).max() < 5.0  # crabs along the line


def _box_ws(zones: list[Any], clearance: float = 10.0) -> Workspace:
    return Workspace(
        LocalFrame(*LOCAL_MAP_ORIGIN), box(0, 0, 3000, 2000), zones, clearance, geographic=False
    )


def _item(ws: Workspace, cmd: int, xy: tuple[float, float], **params: float) -> MissionItem:
    lat, lon = ws.frame.to_geo(np.array([xy], dtype=float))[0]
    item = MissionItem(cmd, Frame.GLOBAL_RELATIVE_ALT_INT, deg_e7(lat), deg_e7(lon), 100.0)
    return replace(item, **params)  # type: ignore[arg-type]


def test_a_loiter_whose_centre_is_clear_but_whose_circle_is_not_is_a_breach() -> None:
    # PX4 #28527: a 200 m loiter centred 150 m from a zone went into it.
    ws = _box_ws([box(1650, 900, 1900, 1100)])
    af = Airframe(firmware=Firmware.PX4)
    near = _item(ws, 18, (1500, 1000), param1=1.0, param3=200.0)
    far = _item(ws, 18, (900, 1000), param1=1.0, param3=200.0)
    touching = _item(ws, 18, (1440, 1000), param1=1.0, param3=200.0)  # 10 m: on the clearance
    wp = _item(ws, WP, (300, 300))
    found = loiter_breaches([wp, near, far, touching], af, ws)
    assert [b.seq for b in found] == [1, 3]
    assert all(b.what == "loiter" and "200 m" in b.message for b in found)
    # The same circle at ArduPlane's default radius scaled for altitude.
    plane = Airframe(altitude_amsl_m=3000.0)
    r = plane.loiter_radius(0.0)
    assert r > 60.0 * 1.3
    hugging = _item(ws, 17, (1650 - 10 - r + 1.0, 1000))  # 1 m too close at that radius
    clear = _item(ws, 17, (1650 - 10 - r - 1.0, 1000))
    assert [b.seq for b in loiter_breaches([hugging, clear], plane, ws)] == [0]


def test_check_flown_sees_the_corner_cut_the_waypoint_lines_miss() -> None:
    # A zone inside a 90° corner: the lines between the waypoints keep the 10 m clearance, the
    # plane's turn (it starts 90 m early and cuts the corner to 41 m from it) does not.
    ws = _box_ws([box(950, 232, 988, 290)])
    items = [_item(ws, WP, (1000, 200)), _item(ws, WP, (1000, 1500))]
    home = (100.0, 200.0)
    assert ws.path_violations(np.array([home, (1000, 200), (1000, 1500)])) == []
    track, breaches = check_flown(items, Airframe(), ws, home=home)
    assert track.finished
    assert [(b.seq, b.what) for b in breaches] == [(1, "track")]  # on the leg to item 1
    assert "flown track leaves the free space" in breaches[0].message
    # Written as a planned fixed-wing leg instead, the same corner is flown clear.
    leg = plan_leg_fixed_wing(ws, home, 0.0, (1000, 1500), Airframe())
    assert leg.ok


def test_corner_waypoints_start_each_turn_where_the_arc_starts() -> None:
    ws = _box_ws([box(1400, 0, 1600, 1300)])
    af = Airframe()
    leg = plan_leg_fixed_wing(ws, (300, 300), 0.0, (2700, 300), af)
    assert leg.ok and leg.attempts >= 1
    wps, acc = corner_waypoints(leg.route)
    assert np.array_equal(wps, leg.waypoints)
    assert acc[0] == acc[-1] == 0.0
    assert np.all(acc[1:-1] >= 1) and np.all(acc == np.round(acc))  # whole metres
    # Each corner's acceptance is its distance to the planned curve's tangent point.
    curve = LineString(leg.path)
    for p, a in zip(wps[1:-1], acc[1:-1], strict=True):
        assert curve.distance(Point(p)) <= a
    # And the predicted track keeps the clearance: the lines between the corners may not need to.
    assert ws.path_violations(leg.track.xy) == []
    assert np.hypot(*(leg.track.xy[-1] - (2700, 300))) < 5.0


def test_plan_leg_keeps_the_margin_and_the_predicted_track_clear_for_both_firmwares() -> None:
    ws = _box_ws([box(800, 0, 1000, 1400), box(1800, 600, 2000, 2000)])
    for firmware in (Firmware.ARDUPLANE, Firmware.PX4):
        for wind in ((0.0, 0.0), (10.0, 0.0), (0.0, -10.0)):
            af = Airframe(firmware=firmware, wind_m_s=10.0)
            leg = plan_leg_fixed_wing(
                ws, (200, 200), math.pi / 2, (2800, 1800), af, FixedWingOptions(wind=wind)
            )
            assert leg.ok, (firmware, wind, leg.breaches)
            assert np.allclose(leg.waypoints[0], (200, 200))
            assert np.allclose(leg.waypoints[-1], (2800, 1800))
            assert leg.route.radius_m == pytest.approx(1.2 * af.turn_radius_m)
            again = predict_track(leg.waypoints, af, math.pi / 2, wind, leg.acceptance)
            assert np.allclose(again.xy, leg.track.xy)


def test_plan_leg_names_a_goal_inside_a_zone() -> None:
    from uav_planner.errors import MissionError

    ws = _box_ws([box(800, 0, 1000, 1400)])
    with pytest.raises(MissionError, match="goal"):
        plan_leg_fixed_wing(ws, (200, 200), 0.0, (900, 500), Airframe())


def test_the_heatmap_samplers_guide_the_dubins_search() -> None:
    from uav_planner.planning.recipes import ConstantHeatmap

    ws = _box_ws([box(800, 0, 1000, 1400)])
    opts = FixedWingOptions(sampler="neural-informed-rrt-star")
    leg = plan_leg_fixed_wing(
        ws, (200, 200), 0.0, (2800, 200), Airframe(), opts, model=ConstantHeatmap()
    )
    assert leg.ok


@pytest.mark.parametrize("name", ["shortest", "no-such-planner"])
def test_a_planner_that_cannot_sample_is_refused(name: str) -> None:
    from uav_planner.errors import PlanningError

    ws = _box_ws([box(800, 0, 1000, 1400)])
    with pytest.raises(PlanningError, match="no sampling planner"):
        plan_leg_fixed_wing(
            ws, (200, 200), 0.0, (2800, 200), Airframe(), FixedWingOptions(sampler=name)
        )
