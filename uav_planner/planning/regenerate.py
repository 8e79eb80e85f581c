"""A ``.plan`` survey or corridor scan replanned around the zones of its mission's workspace.

:func:`survey_blocked` says whether a QGC ``survey`` or ``CorridorScan`` ComplexItem of a
:class:`~uav_planner.mission.Mission` meets a zone; :func:`regenerate_survey` replans it with its
own parameters (:func:`~.survey.plan_survey`, :func:`~.corridor.plan_corridor`) and gives the
entries that replace its items.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from ..errors import MissionError
from ..geometry.frames import LocalFrame
from ..geometry.workspace import Workspace
from ..mission import Entry, Mission
from ..vocabulary import Command
from .camera import CameraCalc
from .corridor import CorridorOptions, corridor_area, plan_corridor
from .survey import DEFAULT_SPEED_M_S, Altitude, SurveyOptions, SurveyResult, plan_survey

REPLANNED = {"survey": "survey", "CorridorScan": "corridor scan"}
"""The complex items planned anew around zones, and what they are called in labels."""


def _local(frame: LocalFrame, points: Any) -> NDArray[np.float64]:
    """``(n, 2)`` local metres of a QGC list of ``[lat, lon, ...]``."""
    latlon = [(float(a), float(b)) for a, b, *_ in points]
    return frame.to_local(np.asarray(latlon, dtype=np.float64).reshape(-1, 2))


def _corridor(
    doc: dict[str, Any], frame: LocalFrame
) -> tuple[NDArray[np.float64], CorridorOptions]:
    """A ``CorridorScan``'s polyline (local metres) and options; KeyError/TypeError/ValueError.

    Planned anew, it takes a photo at each bend too (:class:`~.corridor.CorridorOptions`), so
    that the photos still cover the corridor whatever the camera's overlap.
    """
    ts = doc.get("TransectStyleComplexItem", {})
    options = CorridorOptions(
        width_m=float(doc["CorridorWidth"]),
        entry_point=int(doc.get("EntryPoint", 0)),
        turnaround_m=float(ts.get("TurnAroundDistance", 0.0)),
        trigger_in_turnaround=bool(ts.get("CameraTriggerInTurnAround", True)),
        hover_and_capture=bool(ts.get("HoverAndCapture", False)),
        photo_at_bends=True,
    )
    return _local(frame, doc["polyline"]), options


def _area(kind: str, doc: dict[str, Any], frame: LocalFrame) -> BaseGeometry:
    """The area a survey or corridor scan covers, local metres."""
    if kind == "survey":
        return Polygon(_local(frame, doc["polygon"]))
    polyline, options = _corridor(doc, frame)
    return corridor_area(polyline, options.width_m, frame.lat0)


def survey_blocked(mission: Mission, group: int, workspace: Workspace) -> bool:
    """Whether the survey or corridor scan ``mission.complex_items[group]`` needs replanning.

    True when the free space does not hold its whole area (a zone, grown by the clearance, lies
    inside it or across its edge, or the fence's edge crosses it) or a leg of its own items
    leaves the free space (a turnaround into a zone). False for any other complex item.
    """
    ci = mission.complex_items[group]
    if ci.kind not in REPLANNED:
        return False
    try:
        area = _area(ci.kind, json.loads(ci.raw), workspace.frame)
    except (KeyError, TypeError, ValueError, MissionError):
        return False
    pts = [
        (e.item.lat, e.item.lon)
        for e in mission.entries
        if e.group == group and e.item.has_position
    ]
    track = workspace.frame.to_local(np.asarray(pts, dtype=np.float64)) if pts else np.zeros((0, 2))
    return not workspace.free.covers(area) or bool(workspace.path_violations(track))


def regenerate_survey(
    mission: Mission, group: int, workspace: Workspace, *, measure_angle: bool = False
) -> tuple[list[Entry], SurveyResult]:
    """Replan the survey or corridor scan ``mission.complex_items[group]`` around the zones.

    The survey's own parameters are kept (polygon, angle, camera, turnaround, alternate
    transects, trigger in turnarounds, hover and capture, refly at 90°), or the corridor scan's
    (polyline, width, camera, turnaround, trigger in turnarounds, hover and capture; a photo at
    each bend is added); its items' frame and altitude are those of its first waypoint. The sweep starts from the last
    positioned entry before it (home if none).

    Parameters
    ----------
    mission
        The mission (from :func:`~uav_planner.io.read_mission`).
    group
        Index of the survey or corridor scan in :attr:`~uav_planner.mission.Mission.complex_items`.
    workspace
        The mission's workspace (fence, zones, clearance).
    measure_angle
        Choose a survey's angle by measurement instead of keeping its own.

    Returns
    -------
    entries, result
        The entries that replace the survey's (``group`` kept, so writers know which complex
        item they came from) and the planned survey.

    Raises
    ------
    MissionError
        The complex item is neither a survey nor a corridor scan, or its values are not
        usable.
    """
    ci = mission.complex_items[group]
    if ci.kind not in REPLANNED:
        raise MissionError(
            ci.label, f"a {ci.kind} is not regenerated around zones (surveys and corridors are)"
        )
    doc = json.loads(ci.raw)
    ts = doc.get("TransectStyleComplexItem", {})
    camera = CameraCalc.from_qgc(ts.get("CameraCalc", {}))
    frame = workspace.frame
    try:
        if ci.kind == "survey":
            area = Polygon(_local(frame, doc["polygon"]))
            options = SurveyOptions(
                angle_deg=None if measure_angle else float(doc.get("angle", 0.0)),
                turnaround_m=float(ts.get("TurnAroundDistance", 0.0)),
                fly_alternate=bool(doc.get("flyAlternateTransects", False)),
                trigger_in_turnaround=bool(ts.get("CameraTriggerInTurnAround", True)),
                hover_and_capture=bool(ts.get("HoverAndCapture", False)),
                refly_90=bool(ts.get("Refly90Degrees", False)),
            )
        else:
            polyline, corridor = _corridor(doc, frame)
    except (KeyError, TypeError, ValueError) as exc:
        shape = "polygon" if ci.kind == "survey" else "polyline"
        raise MissionError(
            ci.label, f"the {REPLANNED[ci.kind]}'s {shape} or options are not usable ({exc})"
        ) from None
    members = [i for i, e in enumerate(mission.entries) if e.group == group]
    template = next(
        (
            mission.entries[i]
            for i in members
            if mission.entries[i].item.command == Command.NAV_WAYPOINT
        ),
        None,
    )
    before = [e for e in mission.entries[: members[0] if members else 0] if e.item.has_position]
    here = before[-1].item if before else None
    start = np.asarray(
        frame.point_to_local((here.lat, here.lon) if here is not None else mission.home)
    )
    alt = (
        Altitude(template.item.frame, template.item.z)
        if template is not None and math.isfinite(template.item.z)
        else None
    )
    speed = mission.info.hover_speed_m_s or mission.info.cruise_speed_m_s or DEFAULT_SPEED_M_S
    if ci.kind == "survey":
        result = plan_survey(
            workspace, area, camera, options, start=start, altitude=alt, speed_m_s=speed
        )
    else:
        result = plan_corridor(
            workspace, polyline, camera, corridor, start=start, altitude=alt, speed_m_s=speed
        )
    mode = template.altitude_mode if template is not None else None
    height = template.altitude if template is not None else None
    label = f"{ci.label} ({REPLANNED[ci.kind]} around zones)"
    entries = [
        Entry(item, f"{label} item {k}", None, mode, height, group)
        for k, item in enumerate(result.items)
    ]
    return entries, result
