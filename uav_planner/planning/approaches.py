"""A fixed wing's take-off climb-out, forward transitions and landing approach, as flown.

None of them can be rerouted: the firmware flies each straight, on a course it sets itself.

- **Climb-out** (ArduPlane ``do_takeoff``/``verify_takeoff``: the heading held from launch
  until the take-off altitude; PX4 FW take-off: the course from launch to the take-off
  position): a segment from where the vehicle is along that course, as long as the climb at the
  climb limit takes (:meth:`~uav_planner.vehicle.Airframe.climb_out_m`). The launch heading
  ArduPlane holds is the vehicle's own: taken here as the course to the first position flown to.
- **Forward transition** of a VTOL (PX4 VT_F_TRANS_DUR, ArduPlane Q_TRANSITION_MS): a segment
  from the position it starts at towards the next, over
  :attr:`~uav_planner.vehicle.Airframe.transition_distance_m`.
- **Landing approach** (PX4 ``FeasibilityChecker::checkFixedWindLandApproach``, ArduPlane
  ``AP_Landing`` slope landing): from the item before the NAV_LAND (a waypoint, or the tangent
  exit of a LOITER_TO_ALT circle) straight to the touchdown, down the glide slope from that
  item's altitude. PX4 refuses a slope steeper than FW_LND_ANG (+0.1°) and an entry not above the
  landing point. The legs of the landing sequence (after DO_LAND_START) are flown as they are.

Each segment must lie in the planning free space (inside the fence, the clearance from every
zone): touching is a breach.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..execution import DO_LAND_START, Visit, fixed_wing_landing, visits
from ..geometry.frames import LocalFrame
from ..geometry.workspace import Workspace
from ..mission import Mission, MissionItem
from ..vehicle import Airframe, Firmware
from ..vocabulary import INT_FRAMES, Command, Frame

LOITER_TO_ALT = 31
"""MAV_CMD_NAV_LOITER_TO_ALT (param2: the radius)."""

SLOPE_ROUNDING_DEG = 0.1
"""PX4 lets a slope through up to FW_LND_ANG plus this (its float rounding allowance)."""


@dataclass(frozen=True)
class Segment:
    """A straight piece of a flight the firmware flies as it is.

    Attributes
    ----------
    kind
        ``"climb-out"``, ``"transition"`` or ``"approach"``.
    seq
        Index of the item it belongs to (the take-off, the item transitioned towards, the
        NAV_LAND).
    a, b
        ``(2,)`` its ends, metres.
    """

    kind: str
    seq: int
    a: NDArray[np.float64]
    b: NDArray[np.float64]

    @property
    def length_m(self) -> float:
        """Its length, metres."""
        return float(np.hypot(*(self.b - self.a)))

    @property
    def course_deg(self) -> float:
        """Its course, degrees clockwise from north."""
        d = self.b - self.a
        return math.degrees(math.atan2(d[0], d[1])) % 360.0


def ahead(
    a: NDArray[np.float64], towards: NDArray[np.float64], length_m: float
) -> NDArray[np.float64]:
    """The point ``length_m`` from ``a`` on the course to ``towards`` (``a`` if they coincide)."""
    d = towards - a
    n = float(np.hypot(*d))
    return a.copy() if n < 1e-9 else a + d / n * length_m


def climb_height(item: MissionItem) -> float:
    """How high a take-off climbs above its start, metres (NaN unless relative to home)."""
    rel = INT_FRAMES.get(item.frame, item.frame) in (
        Frame.GLOBAL_RELATIVE_ALT_INT,
        Frame.GLOBAL_TERRAIN_ALT_INT,
    )
    return float(item.z) if rel and math.isfinite(item.z) else math.nan


def tangent_exit(
    centre: NDArray[np.float64], radius_m: float, clockwise: bool, to: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """Where a circle flown ``clockwise`` (or not) is left on the tangent to ``to``.

    ``None`` when ``to`` is within the circle (PX4: "the landing point must be outside the
    orbit radius").
    """
    d = to - centre
    dist = float(np.hypot(*d))
    if dist <= radius_m:
        return None
    beta = math.atan2(d[1], d[0])
    alpha = math.acos(radius_m / dist)
    for gamma in (beta + alpha, beta - alpha):
        p = centre + radius_m * np.array([math.cos(gamma), math.sin(gamma)])
        v = gamma - math.pi / 2 if clockwise else gamma + math.pi / 2
        if float((to - p) @ np.array([math.cos(v), math.sin(v)])) > 0:
            return p
    return None  # pragma: no cover - one of the two tangents always leads to ``to``


@dataclass(frozen=True)
class Approach:
    """A fixed wing's final approach to a NAV_LAND.

    Attributes
    ----------
    segment
        From the approach's entry (a waypoint, or a LOITER_TO_ALT's tangent exit) to touchdown.
    entry
        Index of the item the approach starts at.
    drop_m
        The entry's altitude above the landing point's, metres (NaN: their frames differ).
    """

    segment: Segment
    entry: int
    drop_m: float

    @property
    def slope_deg(self) -> float:
        """The glide slope, degrees (NaN when :attr:`drop_m` is)."""
        return math.degrees(math.atan2(self.drop_m, max(self.segment.length_m, 1e-9)))


def landing_approaches(
    items: Sequence[MissionItem],
    airframe: Airframe,
    flown: Sequence[Visit],
    positions: Mapping[int, NDArray[np.float64]],
) -> tuple[list[Approach], list[str]]:
    """The final approach of every fixed-wing NAV_LAND in ``flown``, and what cannot be flown.

    Parameters
    ----------
    items
        The mission items.
    airframe
        Loiter radius, glide slope, firmware.
    flown
        The visits, in flying order (:func:`~uav_planner.execution.visits`).
    positions
        Local ``(2,)`` position of every positioned item, metres.

    Returns
    -------
    tuple
        The approaches (one per landing, first pass only), and one line per landing whose entry
        is no waypoint or loiter above it, or whose glide slope is steeper than
        :attr:`~uav_planner.vehicle.Airframe.glide_slope_deg`.
    """
    out: list[Approach] = []
    lines: list[str] = []
    seen: set[int] = set()
    px4 = airframe.firmware is Firmware.PX4
    refuses = " (PX4 refuses such a mission)" if px4 else ""
    for k, v in enumerate(flown):
        if k == 0 or v.seq in seen or not fixed_wing_landing(v, items, airframe):
            continue
        seen.add(v.seq)
        prev = flown[k - 1]
        if prev.home:
            continue
        land, entry = items[v.seq], items[prev.seq]
        b = positions[v.seq]
        a = positions[prev.seq]
        if int(entry.command) == LOITER_TO_ALT:
            r = airframe.loiter_radius(float(entry.param2))
            exit_point = tangent_exit(a, r, float(entry.param2) >= 0, b)
            if exit_point is None:
                lines.append(
                    f"item {v.seq} (NAV_LAND) lies within the {r:.0f} m circle of its "
                    f"LOITER_TO_ALT, item {prev.seq}: the approach has no tangent exit{refuses}"
                )
                continue
            a = exit_point
        elif int(entry.command) != Command.NAV_WAYPOINT and px4:
            lines.append(
                f"item {v.seq} (NAV_LAND): the approach starts at item {prev.seq}, command "
                f"{int(entry.command)}; PX4 takes only a WAYPOINT or a LOITER_TO_ALT"
            )
        same = INT_FRAMES.get(land.frame, land.frame) == INT_FRAMES.get(entry.frame, entry.frame)
        drop = float(entry.z - land.z) if same else math.nan
        ap = Approach(Segment("approach", v.seq, a, b), prev.seq, drop)
        out.append(ap)
        if not math.isfinite(drop):
            continue
        if drop <= 0:
            lines.append(
                f"item {v.seq} (NAV_LAND): the approach entry, item {prev.seq}, is not above "
                f"the landing point{refuses}"
            )
            continue
        steepest = math.tan(math.radians(airframe.glide_slope_deg + SLOPE_ROUNDING_DEG))
        if drop > steepest * ap.segment.length_m:
            lower = drop - math.tan(math.radians(airframe.glide_slope_deg)) * ap.segment.length_m
            further = drop / math.tan(math.radians(airframe.glide_slope_deg)) - ap.segment.length_m
            limit = (
                f"PX4's FW_LND_ANG of {airframe.glide_slope_deg:g}°"
                if px4
                else f"the plane's {airframe.glide_slope_deg:g}° glide slope"
            )
            lines.append(
                f"item {v.seq} (NAV_LAND): the glide slope from item {prev.seq} is "
                f"{ap.slope_deg:.1f}°, steeper than {limit}{refuses}: lower item {prev.seq} by "
                f"{lower:.0f} m or start the approach {further:.0f} m further out"
            )
    return out, lines


def landing_sequences(
    items: Sequence[MissionItem], flown: Sequence[Visit], airframe: Airframe
) -> dict[int, int]:
    """The items whose legs are a fixed-wing landing's approach: ``{item index: NAV_LAND index}``.

    A landing's sequence runs from its DO_LAND_START (the last one before it) to the NAV_LAND;
    without one, it is the NAV_LAND's own leg. The firmware flies those legs as they are, so a
    planner may not reroute them.
    """
    out: dict[int, int] = {}
    for k, v in enumerate(flown):
        if not fixed_wing_landing(v, items, airframe):
            continue
        start = next(
            (i for i in range(v.seq - 1, -1, -1) if int(items[i].command) == DO_LAND_START), None
        )
        out[v.seq] = v.seq
        if start is None:
            continue
        for w in reversed(flown[:k]):
            if w.home or w.seq <= start:
                break
            out[w.seq] = v.seq
    return out


def blocked(ws: Workspace, seg: Segment) -> bool:
    """Whether ``seg`` leaves the planning free space (touching it counts)."""
    if seg.length_m < 1e-9:
        return not bool(ws.points_free(seg.a[None])[0])
    return not bool(ws.segments_free(seg.a[None], seg.b[None])[0])


def describe(seg: Segment, ws: Workspace, airframe: Airframe, items: Sequence[MissionItem]) -> str:
    """One line naming a blocked segment, its item and why."""
    clear = f"is not clear of the zones and the fence (clearance {ws.clearance_m:g} m)"
    if seg.kind == "climb-out":
        h = climb_height(items[seg.seq])
        return (
            f"item {seg.seq} (NAV_TAKEOFF): the climb-out from {ws.describe(seg.a)} on course "
            f"{seg.course_deg:.0f}° to {h:g} m ({seg.length_m:.0f} m at "
            f"{airframe.climb_m_s:g} m/s climb and {airframe.cruise_m_s:g} m/s) {clear}"
        )
    if seg.kind == "transition":
        return (
            f"item {seg.seq}: the forward transition on the way to it, from "
            f"{ws.describe(seg.a)} on course {seg.course_deg:.0f}° ({seg.length_m:.0f} m in "
            f"{airframe.transition_s:g} s), {clear}"
        )
    return (
        f"item {seg.seq} (NAV_LAND): its landing approach from {ws.describe(seg.a)} on course "
        f"{seg.course_deg:.0f}° ({seg.length_m:.0f} m) {clear}; a landing approach is not "
        "rerouted: move it or the landing"
    )


@dataclass(frozen=True)
class MissionFlight:
    """How a fixed wing (or VTOL) flies a mission's legs: what a router must respect.

    Attributes
    ----------
    fixed_wing_to
        Per item index: whether the way to it is flown in forward flight (the mode of the first
        position flown to at or after it, in list order).
    transition_to
        Indices of the items whose way starts with a forward transition.
    approach_of
        ``{item index: NAV_LAND index}`` for the legs of a landing approach
        (:func:`landing_sequences`): never rerouted.
    approaches
        The landing approaches (:func:`landing_approaches`).
    notes
        One line per landing that cannot be flown as planned (steep glide slope …).
    """

    fixed_wing_to: tuple[bool, ...]
    transition_to: frozenset[int]
    approach_of: Mapping[int, int]
    approaches: tuple[Approach, ...]
    notes: tuple[str, ...]

    @classmethod
    def of(
        cls,
        items: Sequence[MissionItem],
        airframe: Airframe,
        positions: Mapping[int, NDArray[np.float64]],
    ) -> MissionFlight:
        """The flight of ``items`` (local ``positions`` of the positioned ones, metres)."""
        linear = visits(items, airframe, order=range(len(items)))
        modes: list[bool] = []
        k = 0
        for i in range(len(items)):
            while k < len(linear) and linear[k].seq < i:
                k += 1
            modes.append(
                linear[k].fixed_wing if k < len(linear) else bool(linear and linear[-1].fixed_wing)
            )
        aps, notes = landing_approaches(items, airframe, visits(items, airframe), positions)
        return cls(
            tuple(modes),
            frozenset(v.seq for v in linear if v.transition),
            landing_sequences(items, linear, airframe),
            tuple(aps),
            tuple(notes),
        )

    @classmethod
    def for_mission(cls, mission: Mission, airframe: Airframe, frame: LocalFrame) -> MissionFlight:
        """The flight of ``mission``'s items, positioned in ``frame``."""
        items = list(mission.items)
        pos = {
            i: np.asarray(frame.point_to_local((it.lat, it.lon)), dtype=np.float64)
            for i, it in enumerate(items)
            if it.has_position
        }
        return cls.of(items, airframe, pos)
