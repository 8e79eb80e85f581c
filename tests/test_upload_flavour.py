"""Items take the vehicle's layout; uploads warn, and say what a vehicle holds after a failure."""

from __future__ import annotations

from dataclasses import replace
from typing import cast

import pytest

from uav_planner.errors import MavlinkError, MavlinkResult
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.items import (
    RouteStyle,
    fence_items,
    for_flavour,
    home_item,
    is_home_item,
    route_items,
)
from uav_planner.mavlink.client import Vehicle
from uav_planner.mavlink.upload import flavour_notes, upload_plan, upload_sets
from uav_planner.mission import FinalAction, Flavour, Mission
from uav_planner.planning.planners import Planner
from uav_planner.shipped import shipped_path
from uav_planner.vocabulary import Command, MissionType

MISSION = load_mission(shipped_path("missions", "default.plan"))
ENDS = [MISSION.home, MISSION.goal]


def test_either_layout_becomes_the_vehicles() -> None:
    ardupilot = route_items(ENDS, MISSION, style=RouteStyle(flavour=Flavour.ARDUPILOT))
    px4 = route_items(ENDS, MISSION, style=RouteStyle(flavour=Flavour.PX4))
    assert is_home_item(ardupilot[0]) and not is_home_item(px4[0])
    assert for_flavour(ardupilot, Flavour.PX4, has_home=True) == px4
    assert for_flavour(px4, Flavour.PX4, has_home=False) == px4
    assert for_flavour(ardupilot, Flavour.ARDUPILOT, has_home=True) == ardupilot
    got = for_flavour(px4, Flavour.ARDUPILOT, has_home=False)
    assert got[1:] == px4 and is_home_item(got[0])
    assert (got[0].x, got[0].y) == (home_item(MISSION).x, home_item(MISSION).y)


def test_loiter_yaw_is_a_number_for_ardupilot() -> None:
    loiter = route_items(
        ENDS, MISSION, style=RouteStyle(final_action=FinalAction.LOITER, flavour=Flavour.ARDUPILOT)
    )
    assert loiter[-1].command == Command.NAV_LOITER_UNLIM and loiter[-1].param4 == 0.0


def test_notes_name_what_will_not_fit_or_fly() -> None:
    no_takeoff = [
        home_item(MISSION),
        *route_items(ENDS, MISSION, style=RouteStyle(flavour=Flavour.ARDUPILOT))[2:],
    ]
    fence = fence_items(MISSION)
    notes = flavour_notes(
        [(MissionType.MISSION, no_takeoff), (MissionType.FENCE, fence)], Flavour.ARDUPILOT
    )
    assert notes == [
        "the mission has no TAKEOFF before its first NAV item: ArduCopter refuses AUTO from the "
        'ground ("Auto: Missing Takeoff Cmd")',
        "the fence may not fit an ArduPilot vehicle: 68 fence items need 582 bytes of fence "
        "storage, more than its 560; send less with --fence-near-route M",
    ]
    assert flavour_notes([(MissionType.FENCE, fence[:60])], Flavour.PX4) == []
    assert flavour_notes([(MissionType.RALLY, [fence[0]] * 33)], Flavour.PX4) == [
        "the rally may not fit a PX4 vehicle: 33 rally items, more than the 32 it stores"
    ]


class _Failing:
    """A vehicle whose every upload fails with one error (only what ``upload_sets`` uses)."""

    def __init__(self, flavour: Flavour, error: MavlinkError) -> None:
        self.flavour = flavour
        self.error = error

    def upload(self, *args: object, **kwargs: object) -> None:
        raise self.error


_NINE = route_items(ENDS, MISSION, style=RouteStyle(flavour=Flavour.ARDUPILOT))[:1] * 9


@pytest.mark.parametrize(
    ("flavour", "mt", "error", "said"),
    [
        (
            Flavour.ARDUPILOT,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.MAV_MISSION_NO_SPACE, "upload(mission)"),
            "its previous mission is unchanged",
        ),
        (
            Flavour.ARDUPILOT,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.TIMEOUT, "upload(mission)"),
            "the vehicle may have cut its mission to at most 9 items (ArduPilot does so as the "
            "count arrives): do not fly it: upload again, or clear it with MISSION_CLEAR_ALL (uav-planner clear) once "
            "the vehicle gives up the upload (8 s)",
        ),
        (
            Flavour.ARDUPILOT,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.MAV_MISSION_INVALID_PARAM1, "upload(mission)", stored=0),
            "the vehicle's mission is now incomplete (ArduPilot stores items as they arrive): its "
            "previous mission was cut to at most 9 items; do not fly it: upload again, or clear "
            "it with MISSION_CLEAR_ALL",
        ),
        (
            Flavour.ARDUPILOT,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.TIMEOUT, "upload(mission)", stored=8),
            "the vehicle's mission may be incomplete (ArduPilot stores items as they arrive): at "
            "least items 0-7 are from this upload",
        ),
        (
            Flavour.ARDUPILOT,
            MissionType.RALLY,
            MavlinkError(MavlinkResult.MAV_MISSION_ERROR, "upload(rally)", stored=1),
            "the vehicle's rally is now incomplete (ArduPilot stores items as they arrive): item 0 "
            "is from this upload and any after them are left from its previous rally",
        ),
        (
            Flavour.ARDUPILOT,
            MissionType.FENCE,
            MavlinkError(MavlinkResult.MAV_MISSION_ERROR, "upload(fence)", stored=8),
            "the fence was refused: the vehicle's previous fence is unchanged",
        ),
        (
            Flavour.PX4,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.TIMEOUT, "upload(mission)", stored=3),
            "the mission upload was cancelled: the vehicle's previous mission is unchanged",
        ),
        (
            Flavour.PX4,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.TIMEOUT, "upload(mission)", stored=8),
            "the mission upload ended waiting for the vehicle's answer to its last item: the "
            "vehicle holds its previous mission or the new one whole (download to see)",
        ),
        (
            Flavour.ARDUPILOT,
            MissionType.MISSION,
            MavlinkError(MavlinkResult.VERIFY_MISMATCH, "upload(mission)", "item 3 differs"),
            "the mission was accepted but did not verify",
        ),
    ],
)
def test_a_failed_upload_says_what_the_vehicle_holds(
    flavour: Flavour, mt: MissionType, error: MavlinkError, said: str
) -> None:
    vehicle = cast(Vehicle, _Failing(flavour, error))
    items = [replace(it, mission_type=mt) for it in _NINE]
    with pytest.raises(MavlinkError) as e:
        upload_sets(vehicle, [(mt, items)])
    assert said in str(e.value) and e.value.stored == error.stored
    assert str(e.value).startswith(str(error))


def test_the_upload_check_uses_the_results_workspace(monkeypatch: pytest.MonkeyPatch) -> None:
    result = Planner("shortest").plan(MISSION)
    refused = MavlinkError(MavlinkResult.MAV_MISSION_NO_SPACE, "upload(mission)")

    build = Workspace.from_mission

    def build_again(cls: type[Workspace], mission: Mission) -> Workspace:
        # Only the independent item check (geometry.safety.check_items) builds its own.
        assert mission.name == "check", "the planning workspace was built again"
        return build(mission)

    monkeypatch.setattr(Workspace, "from_mission", classmethod(build_again))
    # The check passes without a new workspace; then the (failing) transfer begins.
    with pytest.raises(MavlinkError) as e:
        upload_plan(cast(Vehicle, _Failing(Flavour.PX4, refused)), result)
    assert str(e.value).startswith(str(refused))
