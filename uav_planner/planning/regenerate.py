"""A ``.plan`` survey replanned around the zones of its mission's workspace.

:func:`survey_blocked` says whether a QGC ``survey`` ComplexItem of a
:class:`~uav_planner.mission.Mission` meets a zone; :func:`regenerate_survey` replans it with its
own parameters (:func:`~.survey.plan_survey`) and gives the entries that replace its items.
"""

from __future__ import annotations

import json
import math

import numpy as np
from shapely.geometry import Polygon

from ..errors import MissionError
from ..geometry.workspace import Workspace
from ..mission import Entry, Mission
from ..vocabulary import Command
from .camera import CameraCalc
from .survey import DEFAULT_SPEED_M_S, Altitude, SurveyOptions, SurveyResult, plan_survey


def survey_blocked(mission: Mission, group: int, workspace: Workspace) -> bool:
    """Whether the survey ``mission.complex_items[group]`` needs :func:`regenerate_survey`.

    True when the free space does not hold its whole area (a zone, grown by the clearance, lies
    inside it or across its edge, or the fence's edge crosses it) or a leg of its own items
    leaves the free space (a turnaround into a zone). False for any other complex item.
    """
    ci = mission.complex_items[group]
    if ci.kind != "survey":
        return False
    try:
        ring = [(float(a), float(b)) for a, b, *_ in json.loads(ci.raw)["polygon"]]
    except (KeyError, TypeError, ValueError):
        return False
    area = Polygon(workspace.frame.to_local(np.asarray(ring, dtype=np.float64)))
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
    """Replan the survey ``mission.complex_items[group]`` around the workspace's zones.

    The survey's own parameters are kept (polygon, angle, camera, turnaround, alternate
    transects, trigger in turnarounds, hover and capture, refly at 90°); its items' frame and
    altitude are those of its first waypoint. The sweep starts from the last positioned entry
    before the survey (home if none).

    Parameters
    ----------
    mission
        The mission (from :func:`~uav_planner.io.read_mission`).
    group
        Index of the survey in :attr:`~uav_planner.mission.Mission.complex_items`.
    workspace
        The mission's workspace (fence, zones, clearance).
    measure_angle
        Choose the angle by measurement instead of keeping the survey's.

    Returns
    -------
    entries, result
        The entries that replace the survey's (``group`` kept, so writers know which complex
        item they came from) and the planned survey.

    Raises
    ------
    MissionError
        The complex item is not a survey, or its values are not usable.
    """
    ci = mission.complex_items[group]
    if ci.kind != "survey":
        raise MissionError(ci.label, f"a {ci.kind} is not regenerated around zones (surveys are)")
    doc = json.loads(ci.raw)
    ts = doc.get("TransectStyleComplexItem", {})
    camera = CameraCalc.from_qgc(ts.get("CameraCalc", {}))
    try:
        ring = [(float(a), float(b)) for a, b, *_ in doc["polygon"]]
        options = SurveyOptions(
            angle_deg=None if measure_angle else float(doc.get("angle", 0.0)),
            turnaround_m=float(ts.get("TurnAroundDistance", 0.0)),
            fly_alternate=bool(doc.get("flyAlternateTransects", False)),
            trigger_in_turnaround=bool(ts.get("CameraTriggerInTurnAround", True)),
            hover_and_capture=bool(ts.get("HoverAndCapture", False)),
            refly_90=bool(ts.get("Refly90Degrees", False)),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise MissionError(
            ci.label, f"the survey's polygon or options are not usable ({exc})"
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
    frame = workspace.frame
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
    area = Polygon(frame.to_local(np.asarray(ring, dtype=np.float64)))
    result = plan_survey(
        workspace, area, camera, options, start=start, altitude=alt, speed_m_s=speed
    )
    mode = template.altitude_mode if template is not None else None
    height = template.altitude if template is not None else None
    entries = [
        Entry(item, f"{ci.label} (survey around zones) item {k}", None, mode, height, group)
        for k, item in enumerate(result.items)
    ]
    return entries, result
