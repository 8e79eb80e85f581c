"""The sim's ArduPilot and PX4 personalities, and uploads that follow the vehicle's flavour.

Every bundled mission is planned, uploaded (mission, fence, rally), verified, started and flown
to the end against both personalities, and the flown track never enters a zone's clearance.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from sitl_helpers import ROOT, MakeSim, straight_route

from uav_planner.autopilots import storage
from uav_planner.cli import main
from uav_planner.errors import ActionError, MavlinkError, MavlinkResult
from uav_planner.io import load_mission
from uav_planner.io.export import write_mission
from uav_planner.items import RouteStyle, fence_items, home_item
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_checked, upload_plan
from uav_planner.mavlink.wire import open_link
from uav_planner.mission import Flavour, Mission
from uav_planner.planning.planners import Planner
from uav_planner.sim.flight import check_flight
from uav_planner.sim.personalities import PX4Params
from uav_planner.vocabulary import Command, MissionType

MISSIONS = sorted((ROOT / "missions").glob("*.plan"))
FLAVOURS = [Flavour.ARDUPILOT, Flavour.PX4]


def _home(mission: Mission) -> tuple[float, float, float]:
    return (mission.home[0], mission.home[1], mission.home_amsl_m)


@pytest.mark.parametrize("flavour", FLAVOURS, ids=lambda f: f.value)
@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_bundled_mission_uploads_verifies_and_flies(
    make_sim: MakeSim, path: Path, flavour: Flavour
) -> None:
    mission = load_mission(path)
    result = Planner("informed-rrt-star", iterations=1500, seed=0).plan(mission)
    assert result.success
    # The whole fence where it fits the flavour's storage, else the zones near the route.
    fits = storage(flavour).fence_room(fence_items(mission)) is None
    sim = make_sim(flavour=flavour, home=_home(mission), time_scale=100.0, position_rate_hz=50.0)
    notes: list[str] = []
    with connect(sim.client_url, timeout_s=5) as vehicle:
        sent = upload_plan(
            vehicle, result, fence_near_route_m=None if fits else 150.0, notify=notes.append
        )
        assert set(sent.counts) == {"mission", "fence", "rally"} and sent.verified
        assert sent.counts["rally"] == len(mission.rally) and sent.counts["fence"] > 0
        assert not [n for n in notes if "vehicle said" in n or "may not" in n], notes
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=30)
    check = check_flight(flight, result.workspace)
    assert check.ok, check.violations
    assert sim.position[2] == pytest.approx(0.0, abs=0.01)  # landed at the goal


def test_ardupilot_gets_home_and_takeoff_from_a_px4_plan_file(
    make_sim: MakeSim, sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The issue's case: a .plan written for PX4, uploaded to an ArduPilot vehicle."""
    result = Planner("rrt-star", iterations=2000, seed=0).plan(sparse_mission)
    src = write_mission(tmp_path / "route.plan", result, style=RouteStyle(flavour=Flavour.PX4))
    sim = make_sim(flavour=Flavour.ARDUPILOT, home=_home(sparse_mission))
    assert main(["upload", str(src), "--fence", "--connection", sim.client_url, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["flavour"] == "ardupilot"
    held = sim.items(MissionType.MISSION)
    assert held[0].command == Command.NAV_WAYPOINT and held[1].command == Command.NAV_TAKEOFF
    assert len(held) == len(result.mission_items(style=RouteStyle(flavour=Flavour.ARDUPILOT)))
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.arm()
        vehicle.start_mission()  # AUTO accepted: the take-off is there


def test_ardupilot_refuses_auto_without_takeoff_and_asks_with_mission_request(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim(flavour=Flavour.ARDUPILOT)
    raw = open_link(sim.client_url, source_system=250, source_component=190)
    try:
        raw.mav.mission_count_send(1, 1, 1, 0)
        request = raw.recv_match(
            type=["MISSION_REQUEST", "MISSION_REQUEST_INT"], blocking=True, timeout=2
        )
        assert request is not None and request.get_type() == "MISSION_REQUEST"  # msg 40
        assert request.get_msgId() == 40
        # Finish the upload: until then (or its 8 s timeout) ArduPilot refuses other transfers.
        home = home_item(sparse_mission)
        raw.mav.mission_item_int_send(
            1, 1, 0, home.frame, home.command, 0, 1, 0, 0, 0, 0, home.x, home.y, home.z, 0
        )
        ack = raw.recv_match(type="MISSION_ACK", blocking=True, timeout=2)
        assert ack is not None and ack.type == 0
    finally:
        raw.close()
    route = straight_route(sparse_mission, 3, Flavour.ARDUPILOT)
    no_takeoff = [home_item(sparse_mission), *route[2:]]
    with connect(sim.client_url, timeout_s=3) as vehicle:
        # A PX4 layout loses its take-off to item 0 (home): that does not verify.
        with pytest.raises(MavlinkError, match="item 0 differs: command 22 != 16"):
            vehicle.upload(straight_route(sparse_mission, 3, Flavour.PX4))
        vehicle.upload(no_takeoff)
        vehicle.arm()
        with pytest.raises(ActionError) as e:
            vehicle.start_mission()
    assert e.value.result.name == "MAV_RESULT_FAILED"
    assert "Auto: Missing Takeoff Cmd" in str(e.value)


def test_fence_that_does_not_fit_is_named_before_and_by_the_vehicle(
    make_sim: MakeSim, capsys: pytest.CaptureFixture[str]
) -> None:
    path = ROOT / "missions" / "default.plan"
    mission = load_mission(path)
    sim = make_sim(flavour=Flavour.ARDUPILOT, home=_home(mission))
    argv = ["plan", str(path), "--planner", "rrt-star", "--iterations", "1500"]
    assert main([*argv, "--upload", sim.client_url]) == 1
    err = capsys.readouterr().err
    assert "note: the fence may not fit an ArduPilot vehicle: 68 fence items need 582 bytes" in err
    assert "refused with MAV_MISSION_ERROR (the vehicle said: Fence exceeds storage size)" in err
    assert main([*argv, "--upload", sim.client_url, "--fence-near-route", "100"]) == 0
    assert "note: fence: the " in capsys.readouterr().err
    px4 = make_sim(flavour=Flavour.PX4, home=_home(mission))
    with connect(px4.client_url, timeout_s=3) as vehicle, pytest.raises(MavlinkError) as e:
        vehicle.upload(fence_items(mission))
    assert e.value.result is MavlinkResult.MAV_MISSION_NO_SPACE
    assert "refused the count of 68 items" in str(e.value)


def test_ardupilot_fence_too_many_items_and_bad_vertices(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim(flavour=Flavour.ARDUPILOT)
    fence = fence_items(sparse_mission)
    with connect(sim.client_url, timeout_s=3) as vehicle:
        with pytest.raises(MavlinkError, match=r"NO_SPACE.*Only 70 items are supported"):
            vehicle.upload((fence * 3)[:71])
        two = [replace(it, param1=2.0) for it in fence[:2]]
        with pytest.raises(
            MavlinkError, match=r"Invalid vertex count \(2\); Fence validation failed"
        ):
            vehicle.upload(two)
    assert sim.items(MissionType.FENCE) == []


def test_px4_refuses_an_infeasible_mission_with_its_messages(
    make_sim: MakeSim, sparse_mission: Mission
) -> None:
    sim = make_sim(
        flavour=Flavour.PX4, home=_home(sparse_mission), px4=PX4Params(mis_dist_1wp_m=5.0)
    )
    route = straight_route(sparse_mission, 3, Flavour.PX4)
    far = [replace(route[0], x=route[0].x + 1000), *route[1:]]  # a take-off 11 m from home
    with connect(sim.client_url, timeout_s=3) as vehicle:
        vehicle.upload(straight_route(sparse_mission, 3, Flavour.ARDUPILOT))  # PX4 keeps it as sent
        vehicle.arm()
        with pytest.raises(ActionError, match="currently not available"):
            vehicle.start_mission()
        notes: list[str] = []
        upload_checked(vehicle, [(MissionType.MISSION, far)], notify=notes.append)
        with pytest.raises(ActionError) as e:
            vehicle.start_mission()
    assert e.value.result.name == "MAV_RESULT_DENIED"
    assert notes == ["the vehicle said: First waypoint too far away: 11m, 5 max"]
