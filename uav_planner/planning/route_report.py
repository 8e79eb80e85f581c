"""What became of a whole mission's legs: the report of :func:`~.missions.route_mission`.

One :class:`LegReport` per leg (kept, rerouted, impossible, or, from ``validate``, crossing), and
the :class:`MissionRoute` that holds the routed mission with them: text lines for the CLI, the
JSON of ``plan --json`` (``docs/json.md``), and the tracks the PNG and the recording draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray

from ..geometry.frames import LocalFrame
from ..geometry.workspace import Workspace
from ..mission import Mission
from ..track import legs

if TYPE_CHECKING:
    from ..flown import FlownTrack
    from ..terrain.zones import ZoneBand
    from ..vehicle import Airframe

TRACK_AREA_MARGIN_M = 5000.0
"""Without a workspace, the track of :meth:`MissionRoute.predicted_track` is flown in the
mission's bounds grown by this much, metres (only its frame matters: nothing is checked)."""


@dataclass(frozen=True)
class LegReport:
    """What became of one leg.

    Attributes
    ----------
    kind
        ``"leg"``, ``"rtl"`` or ``"jump"`` (:class:`uav_planner.track.Leg`).
    start, end
        Where it starts and ends, in the file's terms (``"home"``, ``"mission.items[3]"``, …).
    status
        ``"kept"``, ``"rerouted"``, ``"over"`` or ``"under"`` (a zone passed over or under,
        :mod:`.over_zones`) or ``"impossible"``.
    length_m
        Its length as the file had it, metres.
    new_length_m
        Its length as it is now flown, metres (``length_m`` when kept; NaN when impossible).
    inserted
        How many waypoints were inserted into it.
    reason
        Why it could not be kept (the zone it crosses), or why it is impossible; ``""`` when kept.
    vertical
        For a leg that a zone with a ceiling (or floor) blocks: ``"over zone X at N m AMSL (…)"``,
        ``"under …"`` or ``"around zone X (…)"``, each option's flight time; ``""`` otherwise.
    times_s
        Then each option's flight time, seconds (``inf``: not possible):
        ``(("over", 44.0), ("around", 56.5))``.
    """

    kind: str
    start: str
    end: str
    status: str
    length_m: float
    new_length_m: float
    inserted: int = 0
    reason: str = ""
    vertical: str = ""
    times_s: tuple[tuple[str, float], ...] = ()

    @property
    def added_m(self) -> float:
        """Metres the reroute adds."""
        return self.new_length_m - self.length_m

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (``docs/json.md``)."""
        ok = math.isfinite(self.new_length_m)
        return {
            "kind": self.kind,
            "from": self.start,
            "to": self.end,
            "status": self.status,
            "length_m": round(self.length_m, 3),
            "new_length_m": round(self.new_length_m, 3) if ok else None,
            "added_m": round(self.added_m, 3) if ok else None,
            "added_percent": round(100 * self.added_m / self.length_m, 2)
            if ok and self.length_m > 0
            else None,
            "inserted": self.inserted,
            "reason": self.reason,
            "vertical": self.vertical or None,
            "vertical_times_s": {
                k: round(t, 2) if math.isfinite(t) else None for k, t in self.times_s
            }
            or None,
        }

    def line(self) -> str:
        """One line of the text report."""
        what = {"leg": "leg", "rtl": "return home", "jump": "jump"}[self.kind]
        head = f"{what} {self.start} → {self.end}: "
        if self.status == "kept":
            return head + f"kept ({self.length_m:.1f} m)"
        plural = "s" if self.inserted != 1 else ""
        if self.status == "rerouted":
            pct = f", +{100 * self.added_m / self.length_m:.1f} %" if self.length_m > 0 else ""
            return head + (
                f"rerouted, {self.inserted} waypoint{plural} "
                f"inserted ({self.length_m:.1f} → "
                f"{self.new_length_m:.1f} m, +{self.added_m:.1f} m{pct}); {self.reason}"
                + (f"; {self.vertical}" if self.vertical else "")
            )
        if self.status in ("over", "under"):
            return head + (
                f"{self.vertical}, {self.inserted} waypoint{plural} inserted "
                f"({self.length_m:.1f} m); {self.reason}"
            )
        if self.status == "crosses":
            return head + f"{self.reason} ({self.length_m:.1f} m): a plan reroutes it"
        return head + f"impossible: {self.reason}"


@dataclass(frozen=True)
class MissionRoute:
    """A whole mission, routed.

    Attributes
    ----------
    original, mission
        The mission as given and as routed (the same entries, with waypoints inserted).
    legs
        What became of each leg, in the order flown.
    warnings
        Waypoints kept within the clearance, the readers' notes, and anything else the user
        should know, one line each.
    clearance_m, clearance_source
        The clearance used, metres, and where it came from (``"file"``, ``"caller"``,
        ``"default"``).
    area_margin_m
        Without a fence: the margin around the mission and its zones that bounds the planning
        area, metres; ``None`` with a fence, or with nothing to avoid.
    nothing_to_avoid
        True when the mission has no zone and no fence: it is written back unchanged.
    planner
        The planner's name.
    planning_time_s
        Seconds spent planning the rerouted legs.
    workspace
        The workspace the legs were planned in (local metres); ``None`` with nothing to avoid.
    regenerated
        The complex items (indices into the mission's ``complex_items``) planned anew around
        the zones: surveys whose area meets a zone. Their items are replaced, not kept.
    passed
        The zone volumes a leg passes over or under (:mod:`.over_zones`): they are left out of
        :attr:`mission`'s no-fly zones (a geofence is 2D) and checked in 3D instead.
    """

    original: Mission
    mission: Mission
    legs: tuple[LegReport, ...]
    warnings: tuple[str, ...]
    clearance_m: float
    clearance_source: str
    area_margin_m: float | None
    nothing_to_avoid: bool
    planner: str
    planning_time_s: float = 0.0
    workspace: Workspace | None = None
    regenerated: tuple[int, ...] = ()
    passed: tuple[ZoneBand, ...] = ()

    def passed_rings(self, frame: LocalFrame) -> list[NDArray[np.float64]]:
        """The outline of each zone a leg passes over or under (:attr:`passed`), each once.

        ``(n, 2)`` rings in ``frame``'s metres; a circle as a polygon.
        """
        from ..geometry.sphere import circle_ring
        from ..mission import GeoCircle

        shapes = {s for b in self.passed for s in b.volume.shapes}
        return [
            frame.to_local(
                np.asarray(
                    circle_ring(s.center, s.radius_m) if isinstance(s, GeoCircle) else s,
                    dtype=np.float64,
                )
            )
            for s in shapes
        ]

    def tracks(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The original and the routed track, ``(N, 2)`` ``(lat, lon)`` degrees each."""
        return flown_track(self.original), flown_track(self.mission)

    def predicted_track(
        self, airframe: Airframe, wind: tuple[float, float] = (0.0, 0.0)
    ) -> FlownTrack:
        """The track a fixed wing's firmware flies through the routed items, from home.

        It is the track the routing checked (:func:`~.fixed_wing.check_flown`): turn
        anticipation, loiters on their circles, in the workspace's local frame (without one, the
        mission's frame), metres.

        Parameters
        ----------
        airframe
            Speed, bank limit and the firmware whose guidance flies it.
        wind
            ``(east, north)`` wind, m/s.
        """
        from .fixed_wing import check_flown

        ws = self.workspace
        if ws is None:
            frame = LocalFrame(*self.mission.frame_origin)
            seen = frame.to_local(flown_track(self.mission))
            area = shapely.box(*seen.min(axis=0), *seen.max(axis=0)).buffer(TRACK_AREA_MARGIN_M)
            ws = Workspace.from_local(area, frame=frame)
        home = np.asarray(ws.frame.point_to_local(self.mission.home), dtype=np.float64)
        track, _ = check_flown(list(self.mission.items), airframe, ws, home=home, wind=wind)
        return track

    @property
    def rerouted(self) -> int:
        """How many legs were rerouted."""
        return sum(leg.status == "rerouted" for leg in self.legs)

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready values (``plan --json``; shape in ``docs/json.md``)."""
        return {
            "planner": self.planner,
            "success": True,
            "nothing_to_avoid": self.nothing_to_avoid,
            "clearance_m": self.clearance_m,
            "clearance_source": self.clearance_source,
            "area_margin_m": None if self.area_margin_m is None else round(self.area_margin_m, 3),
            "surveys_replanned": [self.original.complex_items[g].label for g in self.regenerated],
            "items_in": len(self.original.entries),
            "items_out": len(self.mission.entries),
            "legs": [leg.to_dict() for leg in self.legs],
            "rerouted": self.rerouted,
            "over": sum(leg.status == "over" for leg in self.legs),
            "under": sum(leg.status == "under" for leg in self.legs),
            "length_m": round(sum(leg.length_m for leg in self.legs), 3),
            "new_length_m": round(sum(leg.new_length_m for leg in self.legs), 3),
            "planning_time_s": round(self.planning_time_s, 6),
            "warnings": list(self.warnings),
        }

    def lines(self) -> list[str]:
        """The text report: every leg in order, then a summary.

        A leg that changed has a line of its own; a run of kept legs shares one
        (``kept: 5 legs, mission.items[2] → mission.items[7], 432.1 m``).
        """
        out = list(self.warnings)
        if self.nothing_to_avoid:
            out.append(
                f"nothing to avoid: the mission has no no-fly zone and no fence; its "
                f"{len(self.mission.entries)} items are written back unchanged"
            )
            return out
        run: list[LegReport] = []
        for leg in [*self.legs, None]:
            if leg is not None and leg.status == "kept":
                run.append(leg)
                continue
            if len(run) == 1:
                out.append(run[0].line())
            elif run:
                metres = sum(r.length_m for r in run)
                out.append(f"kept: {len(run)} legs, {run[0].start} → {run[-1].end}, {metres:.1f} m")
            run = []
            if leg is not None:
                out.append(leg.line())
        kept = sum(leg.status == "kept" for leg in self.legs)
        passed = sum(leg.status in ("over", "under") for leg in self.legs)
        vertical = f", {passed} over or under a zone" if passed else ""
        area = (
            ""
            if self.area_margin_m is None
            else f"; no fence: the area is the mission's bounds + {self.area_margin_m:.0f} m"
        )
        out.append(
            f"{self.planner}: {len(self.legs)} legs, {kept} kept, {self.rerouted} rerouted"
            f"{vertical}; "
            f"{len(self.original.entries)} items in, {len(self.mission.entries)} out; "
            f"clearance {self.clearance_m:g} m ({_SOURCE[self.clearance_source]}){area}"
        )
        return out


_SOURCE = {
    "file": "from the file",
    "caller": "given",
    "default": "default: ArduPilot's OA_MARGIN_MAX",
}


def flown_track(mission: Mission) -> NDArray[np.float64]:
    """The positions ``mission`` flies in order, home first, and home again after an RTL."""
    out = [mission.home]
    for leg in legs(mission):
        if leg.kind != "jump":
            out.append(leg.b)
    return np.asarray(out, dtype=np.float64)
