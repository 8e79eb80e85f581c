"""One conventions object per autopilot, and the callers that follow it instead of branching."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

import uav_planner as up
from uav_planner.autopilots import (
    ARDUPILOT,
    PX4,
    PX4_MOST_REPEATS,
    conventions,
    firmware_conventions,
    stored_as_received,
)
from uav_planner.items import route_items, wire_items
from uav_planner.mavlink.readback import readback_differences
from uav_planner.mission import Entry, FinalAction, Flavour, Mission, MissionItem
from uav_planner.vocabulary import Autopilot, Command, Frame, MissionType

MISSION = Mission("m", (47.0, 8.0), (47.001, 8.001), home_amsl_m=400.0)
WAYPOINTS = [(47.0, 8.0), (47.0005, 8.0005), (47.001, 8.001)]


@pytest.mark.parametrize("flavour", list(Flavour))
def test_each_flavour_has_its_own_conventions(flavour: Flavour) -> None:
    c = flavour.conventions
    assert c is conventions(flavour) and c.flavour is flavour
    assert Flavour.of_autopilot(c.autopilot) is flavour
    assert c.first_seq == (1 if c.home_item else 0)
    assert c.storage.mission > 0 and c.storage.fence > 0


def test_the_two_autopilots_differ_where_their_firmware_does() -> None:
    assert (ARDUPILOT.home_item, PX4.home_item) == (True, False)
    assert (ARDUPILOT.takeoff_in_place, PX4.takeoff_in_place) == (True, False)
    assert (ARDUPILOT.forever, PX4.forever) == (-1.0, float(PX4_MOST_REPEATS))
    assert ARDUPILOT.loiter_yaw == 0.0 and math.isnan(PX4.loiter_yaw)
    assert ARDUPILOT.stored_as_received(MissionType.MISSION)
    assert not ARDUPILOT.stored_as_received(MissionType.FENCE)
    assert not any(PX4.stored_as_received(mt) for mt in MissionType)
    # The simulator's storage rule is the same fact.
    assert stored_as_received(Flavour.ARDUPILOT, MissionType.RALLY)


def test_a_mission_of_no_firmware_flies_by_ardupilots_take_off() -> None:
    assert firmware_conventions(None) is ARDUPILOT
    assert firmware_conventions(Autopilot.ARDUPILOTMEGA) is ARDUPILOT
    assert firmware_conventions(Autopilot.PX4) is PX4


@pytest.mark.parametrize("flavour", list(Flavour))
def test_route_items_follow_the_layout(flavour: Flavour) -> None:
    c = flavour.conventions
    items = route_items(
        WAYPOINTS, MISSION, style=up.RouteStyle(final_action=FinalAction.LOITER, flavour=flavour)
    )
    assert items[c.first_seq].command == Command.NAV_TAKEOFF
    assert (items[0].frame == Frame.GLOBAL_INT) is c.home_item
    loiter = items[-1]
    assert loiter.command == Command.NAV_LOITER_UNLIM
    assert loiter.param4 == c.loiter_yaw or (math.isnan(loiter.param4) and math.isnan(c.loiter_yaw))


@pytest.mark.parametrize("flavour", list(Flavour))
def test_jump_targets_shift_by_the_home_row(flavour: Flavour) -> None:
    jump = MissionItem(Command.DO_JUMP, Frame.MISSION, param1=0.0, param2=2.0)
    wp = MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT_INT, 470005000, 80005000, 30)
    mission = Mission("m", (47.0, 8.0), (47.0, 8.0), entries=(Entry(wp), Entry(jump)))
    items = wire_items(mission, flavour)
    assert items[-1].param1 == flavour.conventions.first_seq


def test_readback_tolerances_are_the_autopilots() -> None:
    sent = MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT_INT, 1, 1, 30.0, param1=1.7)
    whole = MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT_INT, 1, 1, 30.0, param1=1.0)
    assert readback_differences(sent, whole, Flavour.ARDUPILOT, 1) == []
    assert readback_differences(sent, whole, Flavour.PX4, 1) == ["param1 1.7 != 1"]


def test_the_simulator_keeps_its_own_read_back_rules() -> None:
    """The personalities store items by their own rules, so that they test the read-back."""
    source = Path(up.__file__).parent / "sim" / "personalities.py"
    names = {
        alias.name
        for node in ast.walk(ast.parse(source.read_text()))
        if isinstance(node, ast.ImportFrom) and (node.module or "").endswith("autopilots")
        for alias in node.names
    }
    assert names and not names & {"Conventions", "Readback", "conventions", "ARDUPILOT", "PX4"}
