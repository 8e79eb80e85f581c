"""The edits :func:`~.missions.route_mission` makes to a mission's item list as a whole.

A survey planned anew round the zones, a DO_JUMP's leg rerouted through a block of forever
jumps, and the check that a mission's items fit the local frame before any zone is projected.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import MissionError
from ..geometry.frames import MAX_DISTANCE_M, LocalFrame
from ..geometry.workspace import Workspace
from ..mission import Mission
from ..track import replace_run


def replan_surveys(
    mission: Mission, ws: Workspace, warnings: list[str]
) -> tuple[Mission, tuple[int, ...]]:
    """``mission`` with every survey whose area meets a zone planned anew around the zones.

    Its items are replaced by the zone-aware pattern of
    :func:`~.regenerate.regenerate_survey` (the survey's own camera, angle and options), whose
    legs keep the clearance; jumps are renumbered. Returns the mission and the groups replanned.
    """
    from .regenerate import regenerate_survey, survey_blocked

    done: list[int] = []
    for group, complex_item in enumerate(mission.complex_items):
        if not survey_blocked(mission, group, ws):
            continue
        where = [k for k, e in enumerate(mission.entries) if e.group == group]
        entries, result = regenerate_survey(mission, group, ws)
        mission = replace(
            mission, entries=replace_run(mission.entries, where[0], where[-1] + 1, entries)
        )
        done.append(group)
        warnings.append(
            f"{complex_item.label} ({complex_item.kind}) meets a zone: planned anew around the "
            f"zones, {len(where)} → {len(entries)} items, {result.photo_count} photos, "
            f"{100 * result.coverage:.1f} % of its free area covered"
        )
    return mission, tuple(done)


def check_reach(mission: Mission) -> None:
    """Refuse a positioned item further from home than the local frame holds exactly.

    Without zones nothing is projected (the mission is written back as it is); with them every
    leg is, in one frame at home.

    Raises
    ------
    MissionError
        Naming the item and its distance.
    """
    frame = LocalFrame(*mission.frame_origin)
    placed = [(k, e) for k, e in enumerate(mission.entries) if e.item.has_position]
    if not placed:
        return
    far = frame.range_m(np.asarray([(e.item.lat, e.item.lon) for _, e in placed]))
    worst = int(np.argmax(far))
    if far[worst] > MAX_DISTANCE_M:
        k, e = placed[worst]
        raise MissionError(
            (e.label or f"item {k}"),
            f"({e.item.lat:.7f}, {e.item.lon:.7f}) lies {far[worst] / 1000:.0f} km from home, "
            f"more than the {MAX_DISTANCE_M / 1000:g} km a mission may span with zones to avoid",
            "check its coordinates (a latitude or longitude of 0?)",
        )
