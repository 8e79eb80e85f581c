"""A plane's figure and recording show the track its firmware flies beside the waypoints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.lines import Line2D
from rerun.chunk import RrdReader

from uav_planner.flown import LOITER_TURNS
from uav_planner.geometry.frames import LocalFrame
from uav_planner.mission import Entry, Mission, MissionInfo, MissionItem, deg_e7
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner
from uav_planner.planning.route_report import MissionRoute
from uav_planner.vehicle import Airframe, Firmware
from uav_planner.viz.plot import route_figure
from uav_planner.viz.record import record_route
from uav_planner.vocabulary import Command, Frame

HOME = (47.0, 8.0)
FRAME = LocalFrame(HOME[0], HOME[1], 0.0)
REL = Frame.GLOBAL_RELATIVE_ALT_INT
LOITER_XY = (2000.0, -200.0)
LOITER_R = 150.0


def _at(x: float, y: float, command: int = Command.NAV_WAYPOINT, turns: float = 0.0) -> MissionItem:
    lat, lon = FRAME.to_geo(np.array([[x, y]]))[0]
    radius = LOITER_R if turns else 0.0
    return MissionItem(command, REL, deg_e7(lat), deg_e7(lon), 100.0, param1=turns, param3=radius)


def _mission(zones: bool = True) -> Mission:
    """Out north, across a zone to the east, two turns of a 150 m loiter, home."""
    items = [
        MissionItem(Command.NAV_TAKEOFF, REL, 0, 0, 60.0, param1=10.0),
        _at(0, 600),
        _at(2000, 600),
        _at(*LOITER_XY, LOITER_TURNS, turns=2.0),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH, Frame.MISSION),
    ]
    box = ((900, 350), (1100, 350), (1100, 850), (900, 850))
    zone = tuple((float(lat), float(lon)) for lat, lon in FRAME.to_geo(np.array(box)))
    entries = tuple(Entry(it, label=f"mission.items[{i}]") for i, it in enumerate(items))
    return Mission(
        "plane", HOME, HOME, entries=entries, no_fly=(zone,) if zones else (), clearance_m=20.0,
        info=MissionInfo(format="plan", firmware_type=3, vehicle_type=1),
    )  # fmt: skip


@pytest.fixture(scope="module")
def routed() -> MissionRoute:
    route = route_mission(_mission(), Planner("shortest"), airframe=Airframe())
    assert route.rerouted == 1
    return route


def _flown_line(fig: object, label: str) -> Line2D | None:
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == label]  # type: ignore[attr-defined]
    assert len(lines) <= 1
    return lines[0] if lines else None


@pytest.mark.parametrize(
    ("firmware", "label"),
    [(Firmware.ARDUPLANE, "flown track (ArduPlane L1)"), (Firmware.PX4, "flown track (PX4 NPFG)")],
)
def test_the_figure_draws_the_flown_track_of_the_firmware(
    routed: MissionRoute, firmware: Firmware, label: str
) -> None:
    airframe = Airframe(firmware=firmware)
    fig = route_figure(routed, airframe)
    line = _flown_line(fig, label)
    assert line is not None
    legend = fig.axes[0].get_legend()
    assert legend is not None and label in [t.get_text() for t in legend.get_texts()]
    drawn = np.asarray(line.get_xydata())
    expected = routed.predicted_track(airframe).xy
    np.testing.assert_allclose(drawn, expected)
    # It starts at home and flies the loiter as its circle: two turns near the 150 m radius ...
    np.testing.assert_allclose(drawn[0], (0.0, 0.0), atol=1e-6)
    ring = np.abs(np.hypot(*(drawn - LOITER_XY).T) - airframe.loiter_radius(LOITER_R)) < 3.0
    assert ring.sum() * 0.1 * airframe.cruise_m_s > 2 * np.pi * LOITER_R
    # ... and starts each turn early: it passes no corner of the detour (param2 ≥ 30 m).
    corners = [
        FRAME.to_local(np.array([[e.item.lat, e.item.lon]]))[0]
        for e in routed.mission.entries
        if not e.label and e.item.param2 >= 30.0
    ]
    assert corners
    for corner in corners:
        assert np.hypot(*(drawn - corner).T).min() > 10.0


def test_a_copters_figure_has_no_flown_track(routed: MissionRoute) -> None:
    fig = route_figure(routed)
    assert not [ln for ln in fig.axes[0].get_lines() if "flown" in str(ln.get_label())]
    assert _flown_line(route_figure(routed, Airframe.for_mav_type(2)), "flown track") is None


def test_a_mission_with_nothing_to_avoid_still_shows_its_flown_track() -> None:
    route = route_mission(_mission(zones=False), Planner("shortest"), airframe=Airframe())
    assert route.nothing_to_avoid and route.workspace is None
    line = _flown_line(route_figure(route, Airframe()), "flown track (ArduPlane L1)")
    assert line is not None and len(line.get_xydata()) > 100  # type: ignore[arg-type]


def _strips(path: Path, entity: str) -> tuple[list[np.ndarray], list[str]]:
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            strips = batch.column("LineStrips2D:strips").to_pylist()[0]
            labels = batch.column("LineStrips2D:labels").to_pylist()[0]
            return [np.asarray(s) for s in strips], labels
    return [], []


def test_the_recording_holds_the_flown_track(routed: MissionRoute, tmp_path: Path) -> None:
    airframe = Airframe(firmware=Firmware.PX4)
    record_route(routed, tmp_path / "plane.rrd", airframe)
    strips, labels = _strips(tmp_path / "plane.rrd", "/world/mission/flown")
    assert labels == ["flown track (PX4 NPFG)"]
    (strip,) = strips
    np.testing.assert_allclose(strip, routed.predicted_track(airframe).xy, atol=1e-3)
    record_route(routed, tmp_path / "copter.rrd")
    assert _strips(tmp_path / "copter.rrd", "/world/mission/flown") == ([], [])
