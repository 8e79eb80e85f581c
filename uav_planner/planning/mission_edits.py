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
from ..mission import Entry, Mission, MissionItem
from ..track import insert_entries, repeats_forever, replace_run
from ..vocabulary import Command, Frame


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


def jump_block(
    entries: tuple[Entry, ...], at: int, waypoints: list[Entry], forever: float
) -> tuple[Entry, ...]:
    """Reroute the DO_JUMP at ``at`` through ``waypoints``, leaving its last pass as it was.

    Just after the jump come: a DO_JUMP that repeats forever to the item after this block (what
    the vehicle reaches once the user's jump has run its repeats, as before), the detour's
    waypoints, and a DO_JUMP that repeats forever to the user's jump's own target. The user's
    jump then lands on the first waypoint of the detour: every pass it makes flies the detour,
    and the pass after it flies on as it did. A jump that repeats forever has no pass after it:
    its block is the detour and the jump back only.
    """
    jump = entries[at]
    target = int(jump.item.param1)
    back = Entry(MissionItem(Command.DO_JUMP, Frame.MISSION, param1=float(target), param2=forever))
    block = [*waypoints, back]
    if not repeats_forever(jump.item):  # a last pass, which flies on past the jump
        skip = Entry(
            MissionItem(Command.DO_JUMP, Frame.MISSION, param1=float(at + 1), param2=forever)
        )
        block.insert(0, skip)
    out = list(insert_entries(entries, {at + 1: block}))
    user = out[at]
    first = at + 1 + (len(block) - len(waypoints) - 1)
    out[at] = replace(user, item=replace(user.item, param1=float(first)))
    return tuple(out)
