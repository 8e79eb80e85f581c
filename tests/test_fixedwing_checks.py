"""A plane's or VTOL's mission as the firmware runs it: jumps, transitions, climb-out, approach."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import box

from uav_planner.bench.corpus import lost_items
from uav_planner.errors import PlanningError
from uav_planner.execution import flown_order, visits
from uav_planner.geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.mission import Entry, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.planning.approaches import landing_approaches, tangent_exit
from uav_planner.planning.fixed_wing import check_flown
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner
from uav_planner.vehicle import Airframe, Firmware, VehicleKind
from uav_planner.vocabulary import Command, Frame

DATA = Path(__file__).parent / "data" / "real" / "plan"
FRAME = LocalFrame(*LOCAL_MAP_ORIGIN)
REL = Frame.GLOBAL_RELATIVE_ALT_INT
VTOL_TAKEOFF, VTOL_LAND, TRANSITION, LAND_START, LOITER_TO_ALT = 84, 85, 3000, 189, 31


def _at(cmd: int, x: float, y: float, z: float = 100.0, **params: float) -> MissionItem:
    lat, lon = FRAME.to_geo(np.array([[x, y]]))[0]
    return MissionItem(
        cmd, REL, deg_e7(float(lat)), deg_e7(float(lon)), z,
        params.get("p1", 0.0), params.get("p2", 0.0), params.get("p3", 0.0), 0.0,
    )  # fmt: skip


def _wp(x: float, y: float, z: float = 100.0) -> MissionItem:
    return _at(Command.NAV_WAYPOINT, x, y, z)


def _do(cmd: int, p1: float = 0.0, p2: float = 0.0) -> MissionItem:
    return MissionItem(cmd, Frame.MISSION, 0, 0, 0.0, p1, p2, 0.0, 0.0)


def _ws(zones: list, clearance: float = 5.0) -> Workspace:
    return Workspace(FRAME, box(-2000, -2000, 4000, 3000), zones, clearance, geographic=False)


def _geo(frame: LocalFrame, xy: np.ndarray) -> tuple[tuple[float, float], ...]:
    return tuple((float(a), float(b)) for a, b in frame.to_geo(xy))


def _mission(items: list[MissionItem], zones: list, firmware: int, vehicle: int) -> Mission:
    lat, lon = FRAME.to_geo(np.array([[0.0, 0.0]]))[0]
    home = (float(lat), float(lon))
    geo = [_geo(FRAME, np.asarray(z.exterior.coords)) for z in zones]
    entries = tuple(Entry(it, label=f"mission.items[{i}]") for i, it in enumerate(items))
    return Mission(
        "m", home, home, entries=entries, no_fly=tuple(geo), clearance_m=20.0,
        info=MissionInfo(format="plan", firmware_type=firmware, vehicle_type=vehicle),
    )  # fmt: skip


# --- DO_JUMP order ---------------------------------------------------------------------------


def test_flown_order_follows_jumps_their_repeats_and_forever() -> None:
    a, b, c, d = _wp(0, 0), _wp(1, 0), _wp(2, 0), _wp(3, 0)
    twice = [a, b, c, _do(Command.DO_JUMP, 1, 5), d]
    assert flown_order(twice) == [0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]  # 5 repeats walked as 2
    once = [a, b, c, _do(Command.DO_JUMP, 1, 1), d]
    assert flown_order(once) == [0, 1, 2, 3, 1, 2, 3, 4]
    forever = [a, b, c, _do(Command.DO_JUMP, 0, -1), d]
    assert flown_order(forever) == [0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3]  # d is never reached
    rtl = [a, _do(Command.NAV_RETURN_TO_LAUNCH), b]
    assert flown_order(rtl) == [0, 1]
    # An inner jump's count is not reset when an outer loop comes round again (AP_Mission).
    nested = [a, b, _do(Command.DO_JUMP, 1, 1), c, _do(Command.DO_JUMP, 0, 1), d]
    assert flown_order(nested) == [0, 1, 2, 1, 2, 3, 4, 0, 1, 2, 3, 4, 5]


def test_check_flown_flies_the_back_edge_of_a_jump_on_the_planes_turn() -> None:
    # A loop A → B → C, jumped back to A once. The back edge C → A arrives heading south-west
    # and turns 169° onto A → B: the plane swings out 120 m south of A. The lines between the
    # waypoints (back edge included) keep clear of the zone there, and so does the track
    # without the jump; the track with it does not.
    zone = box(60, -125, 110, -105)
    ws = _ws([zone])
    home = np.array([-500.0, 0.0])
    loop = [(0, 0), (1500, 0), (1500, 300)]
    lines = np.array([home, *loop, *loop, (2500, 300)], dtype=float)
    assert ws.path_violations(lines) == []
    for fw in (Firmware.ARDUPLANE, Firmware.PX4):
        af = Airframe(firmware=fw)
        for repeats, bad in ((0, []), (1, [(1, "track")])):
            items = [*(_wp(*p) for p in loop), _do(Command.DO_JUMP, 0, repeats), _wp(2500, 300)]
            track, breaches = check_flown(items, af, ws, home=home)
            assert track.finished
            assert [(b.seq, b.what) for b in breaches] == bad, (fw, repeats)
            # the track visits A twice with the jump
            assert [s for s, _ in track.reached].count(0) == 1 + repeats


# --- VTOL modes and transitions --------------------------------------------------------------


def test_vtol_modes_follow_the_firmware_transitions() -> None:
    vtol_px4 = Airframe(kind=VehicleKind.VTOL, firmware=Firmware.PX4)
    vtol_ap = Airframe(kind=VehicleKind.VTOL, firmware=Firmware.ARDUPLANE)
    items = [
        _at(VTOL_TAKEOFF, 0, 100, 40.0),
        _wp(0, 600),
        _do(TRANSITION, 3),
        _wp(500, 600),
        _do(TRANSITION, 4),
        _wp(1500, 600),
        _at(VTOL_LAND, 1500, 0, 0.0),
    ]
    px4 = [(v.seq, v.fixed_wing, v.transition) for v in visits(items, vtol_px4)]
    # PX4 climbs, transitions towards the take-off's position and flies there.
    assert px4 == [(0, True, True), (1, True, False), (3, False, False), (5, True, True),
                   (6, True, False)]  # fmt: skip
    ap = [(v.seq, v.fixed_wing, v.transition) for v in visits(items, vtol_ap)]
    # ArduPlane climbs in place and transitions towards the next waypoint.
    assert ap == [(1, True, True), (3, False, False), (5, True, True), (6, True, False)]
    # A plane is always in forward flight; a VTOL's NAV_TAKEOFF is a multicopter's on PX4.
    old = [_at(Command.NAV_TAKEOFF, 0, 0, 30.0), _do(TRANSITION, 4), _wp(800, 0),
           _do(TRANSITION, 3), _at(Command.NAV_LAND, 800, 500, 0.0)]  # fmt: skip
    assert [(v.seq, v.fixed_wing) for v in visits(old, vtol_px4)] == [
        (0, False),
        (2, True),
        (4, False),
    ]
    # ArduPlane takes a quadplane's NAV_TAKEOFF for a VTOL take-off (QuadPlane::is_vtol_takeoff).
    ap_old = [(v.seq, v.fixed_wing, v.transition) for v in visits(old, vtol_ap)]
    assert ap_old == [(2, True, True), (4, False, False)]
    assert all(v.fixed_wing for v in visits(old, Airframe()))


@pytest.mark.parametrize(
    ("name", "vehicle", "cruise", "frac", "half", "clearance"),
    [
        # take-off, forward transition, two waypoints, back transition, landing (177 m leg)
        ("PX4__vtol_old_1.plan", 19, 15.0, 0.63, 20.0, 5.0),
        # VTOL_TAKEOFF, seven waypoints, VTOL_LAND (237 m leg)
        ("PX4__vtol_mission_allmend.plan", 20, 20.0, 0.5, 30.0, 10.0),
    ],
)
def test_a_real_px4_vtol_mission_keeps_its_transitions_where_they_were(
    name: str, vehicle: int, cruise: float, frac: float, half: float, clearance: float
) -> None:
    # A zone across the fixed-wing leg between the first two waypoints: that leg gets a Dubins
    # route starting where the transition ends; the transition items stay between the same items
    # and the routed mission's flown track is clear.
    m = load_mission(DATA / name, check=False)
    assert m.info.vehicle_type == vehicle
    frame = LocalFrame(*m.frame_origin)
    waypoints = [e.item for e in m.entries if e.item.command == Command.NAV_WAYPOINT]
    a, b = frame.to_local(np.array([[it.lat, it.lon] for it in waypoints[:2]]))
    zone = a + frac * (b - a) + half * np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)])
    mission = replace(m, no_fly=(_geo(frame, zone),), clearance_m=clearance)
    af = Airframe(kind=VehicleKind.VTOL, firmware=Firmware.PX4, cruise_m_s=cruise)
    r = route_mission(mission, Planner("shortest"), airframe=af)
    assert lost_items(mission, r.mission) == []
    cmds = [int(e.item.command) for e in r.mission.entries if e.label]
    assert cmds == [int(e.item.command) for e in mission.entries]
    assert {VTOL_TAKEOFF, TRANSITION, VTOL_LAND} & set(cmds)
    rerouted = [leg for leg in r.legs if leg.status == "rerouted"]
    assert len(rerouted) == 1 and "turn radius route" in rerouted[0].reason
    ws = Workspace.from_mission(r.mission)
    home = np.asarray(ws.frame.point_to_local(r.mission.home), dtype=np.float64)
    assert check_flown(list(r.mission.items), af, ws, home=home)[1] == []


def test_a_vtol_shapes_multicopter_legs_as_a_multicopter_and_fixed_wing_legs_as_dubins() -> None:
    zones = [box(-100, 250, 100, 350), box(900, 350, 1100, 850)]
    items = [
        _at(VTOL_TAKEOFF, 0, 0, 40.0),
        _do(TRANSITION, 3),
        _wp(0, 600, 60.0),  # multicopter: straight to it, around zone 0
        _do(TRANSITION, 4),
        _wp(2000, 600),  # forward flight: around zone 1
        _at(VTOL_LAND, 2000, -600, 0.0),
    ]
    for firmware, fw in ((12, Firmware.PX4), (3, Firmware.ARDUPLANE)):
        m = _mission(items, zones, firmware, 22)
        af = Airframe(kind=VehicleKind.VTOL, firmware=fw)
        r = route_mission(m, Planner("shortest"), airframe=af)
        assert lost_items(m, r.mission) == []
        changed = [leg for leg in r.legs if leg.status == "rerouted"]
        assert len(changed) == 2
        assert "turn radius" not in changed[0].reason  # the multicopter leg
        assert "turn radius route" in changed[1].reason
        entries = r.mission.entries
        k = next(i for i, e in enumerate(entries) if e.label == "mission.items[3]")
        first = entries[k + 1].item  # the forward transition runs straight on, 50 m
        xy = FRAME.to_local(np.array([[first.lat, first.lon]]))[0]
        assert xy == pytest.approx([af.transition_distance_m, 600.0], abs=0.5)
        assert [int(e.item.command) for e in entries if e.label] == [int(i.command) for i in items]


def test_a_forward_transition_into_a_zone_is_a_breach() -> None:
    af = Airframe(kind=VehicleKind.VTOL)  # ArduPlane: climb at home, transition east
    items = [_at(VTOL_TAKEOFF, 0, 0, 30.0), _wp(1000, 0), _at(VTOL_LAND, 1000, 600, 0.0)]
    near = _ws([box(35, -10, 60, 10)])  # 35 m out: within the 50 m transition
    _, breaches = check_flown(items, af, near)
    assert [b.what for b in breaches][:1] == ["transition"]
    assert "forward transition" in breaches[0].message and "50 m" in breaches[0].message
    # The multicopter climb and a zone beside the transition are clear.
    _, clear = check_flown(items, af, _ws([box(35, 40, 60, 60)]))
    assert clear == []


# --- take-off climb-out and landing approach -------------------------------------------------


def test_the_climb_out_is_checked_on_the_course_the_plane_holds() -> None:
    af = Airframe()  # ArduPlane: 60 m at 5 m/s climb and 20 m/s take 232 m of ground
    assert af.climb_out_m(60.0) == pytest.approx(60 * math.sqrt(400 - 25) / 5)
    items = [_at(Command.NAV_TAKEOFF, 0, 0, 60.0), _wp(2000, 0)]
    _, breaches = check_flown(items, af, _ws([box(150, -10, 170, 10)]))
    assert [(b.seq, b.what) for b in breaches][:1] == [(0, "climb-out")]
    assert "232 m" in breaches[0].message and "course 90°" in breaches[0].message
    _, breaches = check_flown(items, af, _ws([box(260, -10, 280, 10)]))  # past the climb's top
    assert [b.what for b in breaches] == ["track"]


def _landing(entry_z: float) -> list[MissionItem]:
    items = [
        _at(Command.NAV_TAKEOFF, 0, 0, 60.0),
        _wp(1500, 0),
        _do(LAND_START),
        _at(LOITER_TO_ALT, 1500, 800, entry_z, p2=100.0),
        _at(Command.NAV_LAND, 500, 800, 0.0),
    ]
    return items


def test_the_glide_slope_is_measured_from_the_loiters_tangent_exit() -> None:
    af = Airframe(firmware=Firmware.PX4)
    centre, land = np.array([1500.0, 800.0]), np.array([500.0, 800.0])
    exit_point = tangent_exit(centre, 100.0, True, land)
    assert exit_point is not None
    assert float(np.hypot(*(land - exit_point))) == pytest.approx(math.sqrt(1000**2 - 100**2))
    for z, steep in ((80.0, False), (95.0, True)):  # 4.6° and 5.4° over 995 m
        items = _landing(z)
        pos = {
            i: FRAME.to_local(np.array([[it.lat, it.lon]]))[0]
            for i, it in enumerate(items)
            if it.has_position
        }
        aps, lines = landing_approaches(items, af, visits(items, af), pos)
        assert [ap.segment.seq for ap in aps] == [4]
        assert aps[0].slope_deg == pytest.approx(math.degrees(math.atan(z / 995.0)), abs=0.05)
        assert bool(lines) == steep
        if steep:
            assert "item 4 (NAV_LAND)" in lines[0] and "PX4 refuses" in lines[0]


def test_a_blocked_landing_approach_is_refused_not_rerouted() -> None:
    items = _landing(60.0)
    # A zone beside the line from the loiter's centre (50 m off: that leg is clear) but on the
    # final approach from the clockwise circle's tangent exit, 99.5 m south of the centre.
    on_final = box(1150, 720, 1250, 740)
    m = _mission(items, [on_final], 12, 1)
    af = Airframe(firmware=Firmware.PX4)
    with pytest.raises(
        PlanningError, match=r"^item 4 \(NAV_LAND\): its landing approach .* not rerouted"
    ):
        route_mission(m, Planner("shortest"), airframe=af)
    # A zone across the leg from the DO_LAND_START's waypoint into the loiter: that leg is the
    # landing sequence, so it is refused too; a multicopter route would go round.
    across = box(1400, 350, 1600, 450)
    m = _mission(items, [across], 12, 1)
    with pytest.raises(
        PlanningError, match=r"landing approach of mission\.items\[4\] .*never rerouted"
    ):
        route_mission(m, Planner("shortest"), airframe=af)
    assert route_mission(m, Planner("shortest")).legs[2].status == "rerouted"


def test_a_real_px4_fixed_wing_landing_reports_its_glide_slope() -> None:
    # PX4's FW_mission_1.plan: 25 m over the 50 m LOITER_TO_ALT's tangent exit, 265 m out.
    m = load_mission(DATA / "PX4__FW_mission_1.plan", check=False)
    af = Airframe.for_mav_type(m.info.vehicle_type, m.info.firmware_type)
    r = route_mission(m, Planner("shortest"), airframe=af)
    slope = [w for w in r.warnings if "glide slope" in w]
    assert len(slope) == 1 and "item 4 (NAV_LAND)" in slope[0] and "PX4 refuses" in slope[0]
    gentle = route_mission(m, Planner("shortest"), airframe=af.with_options(glide_slope_deg=8.0))
    assert not [w for w in gentle.warnings if "glide slope" in w]


def test_the_final_check_flies_the_mission_in_the_worst_case_wind_from_each_quarter() -> None:
    # The lines keep the 20 m clearance and so does the still-air track (the turn at (1000, 0)
    # overshoots 6 m east); a 10 m/s wind towards the east carries the turn 46 m out.
    m = _mission([_wp(1000, 0), _wp(1000, 1000)], [box(1030, 0, 1080, 300)], 3, 1)
    r = route_mission(m, Planner("shortest"), airframe=Airframe())
    assert [leg.status for leg in r.legs] == ["kept", "kept"]
    with pytest.raises(
        PlanningError, match=r"item 1: the flown track .*\(in a 10 m/s wind towards 90°\)"
    ):
        route_mission(m, Planner("shortest"), airframe=Airframe(wind_m_s=10.0))


def test_a_turn_back_onto_a_line_straight_behind_is_checked_both_ways() -> None:
    """Out and back: which way the plane turns round is a gust's choice, so both are checked."""
    from uav_planner.flown import NavTarget, fly

    af = Airframe(firmware=Firmware.ARDUPLANE)
    back = [NavTarget(1, Command.NAV_WAYPOINT, np.array([800.0, 0.0])),
            NavTarget(2, Command.NAV_WAYPOINT, np.array([0.0, 0.0]))]  # fmt: skip
    left = fly(back, af, (0.0, 0.0, 0.0), turn_bias=1.0).xy
    right = fly(back, af, (0.0, 0.0, 0.0), turn_bias=-1.0).xy
    assert left[:, 1].max() > 50.0 and left[:, 1].min() > -10.0  # a little overshoot
    assert right[:, 1].min() < -50.0 and right[:, 1].max() < 10.0
    np.testing.assert_allclose(right * [1.0, -1.0], left, atol=1e-6)  # mirror images
    # A zone on either side of the turn is a breach, whichever way the model turns by default.
    items = [_wp(800.0, 0.0), _wp(0.0, 0.0)]
    for y0, y1 in ((40.0, 400.0), (-400.0, -40.0)):
        ws = _ws([box(700.0, y0, 1100.0, y1)])
        _, breaches = check_flown(items, af, ws, home=(0.0, 0.0), heading=0.0)
        assert [b.seq for b in breaches] == [1], (y0, breaches)
    assert check_flown(items, af, _ws([]), home=(0.0, 0.0), heading=0.0)[1] == []
