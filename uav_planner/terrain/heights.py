"""Safe heights over the DEM for a whole mission: :func:`apply_terrain`.

Every item with a position gets an altitude inside the band (``min_agl_m`` to ``max_agl_m``
above the DEM's ground, its margin included), in the frame its autopilot takes:

- PX4 takes no terrain frames (QGroundControl #28372): every item is written AMSL
  (``GLOBAL_INT``) from the DEM.
- ArduPilot keeps each item's frame: relative to home, AMSL, or the terrain frame
  (``GLOBAL_TERRAIN_ALT_INT``: it then follows its own terrain data between waypoints), and with
  :attr:`TerrainOptions.terrain_frame` every item is put in the terrain frame.
- An item whose ``AltitudeMode`` is 3 ("calculated above terrain") is resolved as
  QGroundControl does: AMSL (``GLOBAL``) at the DEM's height under it plus its ``Altitude``,
  the mode and ``Altitude`` kept so that a written ``.plan`` says so.

What an item's altitude means (relative to home, AMSL, above terrain) is its target; a target
outside the band at the item is moved to the band's nearer edge (a note says so). Then every leg
is fitted (:mod:`.profile`): :attr:`Profile.FOLLOW` keeps the items' altitudes and adds
waypoints only where the straight line between them leaves the band; :attr:`Profile.CONSTANT`
first gives runs of consecutive items one AMSL altitude wherever the band allows one, so that the
route changes altitude only where the ground makes it. Finally :func:`.check.check_mission`
checks every leg of the result, independently, on a finer resampling of the DEM.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..airspace.rules import DEFAULT_VERTICAL_MARGIN_M
from ..autopilots import firmware_conventions
from ..errors import MissionError
from ..mission import Entry, Mission, MissionItem, deg_e7
from ..track import Leg, insert_detours, legs, repeats_forever
from ..vocabulary import INT_FRAMES, Autopilot, Command, Frame
from .check import LegCheck, check_mission, home_ground, leg_ends, leg_name, takeoff_before
from .model import GroundBounds, Terrain
from .options import CALC_ABOVE_TERRAIN, TERRAIN_FRAMES, TerrainOptions
from .profile import Infeasible, altitudes, feasible, fit, node_band
from .targets import choose_altitudes, impossible
from .zones import ZoneBand, ZoneCheck, check_zones, lift


@dataclass(frozen=True)
class TerrainReport:
    """What :func:`apply_terrain` did and found.

    Attributes
    ----------
    legs
        The independent check of every leg of the result.
    added
        Waypoints added.
    worst_margin_m
        Smallest distance to the band's nearer edge over all legs, metres (≥ 0).
    time_s
        Wall-clock time of the whole, seconds.
    home_ground_m
        The DEM's height at home, metres AMSL (what relative altitudes are counted from).
    terrain
        The DEM, one line per grid (:meth:`Terrain.describe`).
    notes
        Items moved into the band, resolved or put in another frame, one line each.
    options
        The options used.
    zones
        The independent check of the zones the route passes over or under
        (:func:`~.zones.check_zones`), one per leg and zone.
    """

    legs: tuple[LegCheck, ...]
    added: int
    worst_margin_m: float
    time_s: float
    home_ground_m: float
    terrain: tuple[str, ...]
    notes: tuple[str, ...]
    options: TerrainOptions = field(default_factory=TerrainOptions)
    zones: tuple[ZoneCheck, ...] = ()

    def lines(self) -> list[str]:
        """The report as text, one line each."""
        o = self.options
        head = (
            f"terrain: {len(self.legs)} legs checked in the band {o.min_agl_m:g}–"
            f"{o.max_agl_m:g} m AGL ({o.profile.value}), worst margin {self.worst_margin_m:.1f} m, "
            f"{self.added} waypoints added, {self.time_s:.2f} s"
        )
        passes = [f"  {c.line()}" for c in self.zones]
        return [
            head,
            *(f"  DEM {t}" for t in self.terrain),
            *passes,
            *(f"  {n}" for n in self.notes),
        ]

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready values."""
        return {
            "legs_checked": len(self.legs),
            "worst_margin_m": round(self.worst_margin_m, 3),
            "added_waypoints": self.added,
            "time_s": round(self.time_s, 4),
            "home_ground_m": round(self.home_ground_m, 3),
            "min_agl_m": self.options.min_agl_m,
            "max_agl_m": self.options.max_agl_m,
            "profile": self.options.profile.value,
            "terrain": list(self.terrain),
            "notes": list(self.notes),
            "legs": [c.to_dict() for c in self.legs],
            "zones": [
                {"leg": c.leg, "zone": c.zone, "margin_m": round(c.margin_m, 3)} for c in self.zones
            ],
        }


def apply_terrain(
    mission: Mission,
    terrain: Terrain,
    options: TerrainOptions | None = None,
    *,
    zones: Sequence[ZoneBand] = (),
    clearance_m: float = 0.0,
    zone_margin_m: float = DEFAULT_VERTICAL_MARGIN_M,
) -> tuple[Mission, TerrainReport]:
    """Give every item of ``mission`` a safe altitude over ``terrain``, adding waypoints as needed.

    Parameters
    ----------
    mission
        The mission (its entries; a start-and-goal mission, without entries, has no legs and
        comes back unchanged).
    terrain
        The DEM.
    options
        The band, the limits and the profile (default :class:`TerrainOptions`).
    zones
        Zone volumes the route passes over or under (:func:`~.zones.zone_bands`; the route's
        waypoints put it there, ``route_mission(..., vertical=)``, ``MissionRoute.passed``):
        every leg within ``clearance_m`` of one keeps ``zone_margin_m`` above its ceiling
        (below its floor, when the leg is under it already), and :func:`~.zones.check_zones`
        checks it.
    clearance_m, zone_margin_m
        The horizontal clearance and the vertical margin kept from those zones, metres.

    Returns
    -------
    tuple
        The new mission (altitudes set, frames per autopilot, inserted waypoints labelled
        ``""``) and the :class:`TerrainReport`.

    Raises
    ------
    MissionError
        A leg leaves the DEM (all such legs named), or no profile holds the band on a leg.
    """
    began = time.perf_counter()
    opts = options or TerrainOptions()
    home_m = home_ground(mission, terrain)
    notes: list[str] = []
    if mission.home_amsl_m and abs(mission.home_amsl_m - home_m) > terrain.grids[0].margin_m:
        notes.append(
            f"home: the mission says {mission.home_amsl_m:g} m AMSL, the DEM "
            f"{home_m:.1f} m: relative altitudes are counted from the DEM's"
        )
    track = legs(mission)
    grounds = [terrain.bounds(leg.a, leg.b) for leg in track]
    _check_extent(mission, track, grounds)
    if zones:
        grounds = [
            lift(g, leg.a, leg.b, zones, opts, under=_under(mission, leg, zones, terrain, home_m,
                                                             zone_margin_m),
                 clearance_m=clearance_m, margin_m=zone_margin_m)
            for leg, g in zip(track, grounds, strict=True)
        ]  # fmt: skip
    px4 = mission.info.firmware_type == Autopilot.PX4
    entries = list(mission.entries)
    follows = [_follows(mission, leg, opts) for leg in track]
    targets = choose_altitudes(mission, track, grounds, follows, terrain, home_m, opts, notes)
    for i, z in targets.items():
        entries[i] = _framed(entries[i], z, terrain, home_m, px4, opts.terrain_frame, notes)
    framed = replace(mission, entries=tuple(entries))
    before, jumps = _added(framed, mission, track, grounds, terrain, home_m, opts, notes)
    forever = firmware_conventions(mission.info.firmware_type).forever
    out = replace(framed, entries=insert_detours(framed.entries, before, jumps, forever))
    checks = check_mission(out, terrain, opts.min_agl_m, opts.max_agl_m, home_m)
    bad = [c for c in checks if c.margin_m < -1e-3]
    if bad:  # a bug, not bad input: the fit and the check disagree
        raise AssertionError(f"terrain check failed after fitting: {bad[0].line()}")
    passes = check_zones(
        out, zones, terrain, home_m, clearance_m=clearance_m, margin_m=zone_margin_m
    )
    low = [c for c in passes if c.margin_m < -1e-3]
    if low:
        raise MissionError(
            low[0].leg,
            f"{low[0].line()}: its altitude cannot hold over (under) the zone",
            "keep the leg in a frame other than the terrain frame, or widen the band",
        )
    added = sum(len(v) for v in before.values()) + sum(len(v) for _, v in jumps)
    worst = min((c.margin_m for c in checks), default=math.inf)
    return out, TerrainReport(
        tuple(checks),
        added,
        worst,
        time.perf_counter() - began,
        home_m,
        tuple(terrain.describe()),
        tuple(notes),
        opts,
        tuple(passes),
    )


def _under(
    mission: Mission,
    leg: Leg,
    bands: Sequence[ZoneBand],
    terrain: Terrain,
    home_m: float,
    margin_m: float,
) -> bool:
    """Whether ``leg`` passes under the zones: it is flown below every floor less the margin."""
    z0, z1, _ = leg_ends(mission, leg, terrain, home_m)
    return max(z0, z1) <= min(v.floor_m for v in bands) - margin_m + 1e-3


def _added(
    framed: Mission,
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    terrain: Terrain,
    home_m: float,
    opts: TerrainOptions,
    notes: list[str],
) -> tuple[dict[int, list[Entry]], list[tuple[int, list[Entry]]]]:
    """The waypoints each leg needs, keyed by the entry they go before (:func:`insert_entries`).

    A jump's (its DO_JUMP's back edge, from the item before it to its target) come apart, with
    the DO_JUMP's index: :func:`~uav_planner.track.jump_block` puts them where only the jump
    flies them, its last pass flying on as before (as a detour around a zone is put). A leg in
    the terrain frame needs none; where the ground along it is steeper than the
    vehicle's gradients, it cannot follow the ground exactly: a note says so.
    """
    climb, descent = opts.gradients(mission)
    px4 = mission.info.firmware_type == Autopilot.PX4
    entries = framed.entries
    before: dict[int, list[Entry]] = {}
    jumps: dict[int, list[Entry]] = {}
    for n, (leg, ground) in enumerate(zip(track, grounds, strict=True)):
        z0, z1, follows = leg_ends(framed, leg, terrain, home_m)
        if follows:  # ArduPilot follows the ground itself; the check weighs the ends' AGL
            steep = _steepest(terrain, leg, ground)
            if steep[0] > climb or steep[1] > descent:
                notes.append(
                    f"{leg_name(mission, n, leg)}: the ground rises {steep[0]:.2f} and falls "
                    f"{steep[1]:.2f} m/m, the vehicle climbs {climb:.2f} and sinks {descent:.2f}: "
                    "in the terrain frame it lags behind the ground there"
                )
            continue
        s = ground.t * ground.length_m
        lo, hi = node_band(ground, opts.min_agl_m, opts.max_agl_m)
        f = feasible(s, lo, hi, z0, z1, climb, descent)
        if isinstance(f, Infeasible):
            raise impossible(mission, n, leg, f)
        vertices = fit(s, *f, z0, z1, climb, descent)
        if not vertices:
            continue
        last_pass = leg.via is not None and leg.via + 1 >= len(entries)
        if leg.kind == "jump" and last_pass and not repeats_forever(entries[leg.via or 0].item):
            raise impossible(
                mission, n, leg,
                Infeasible(
                    vertices[0][0] / len(s),
                    "the jump's path needs waypoints, and as the last item the jump leaves no "
                    "room for them that its last pass would skip; add an item after it",
                ),
            )  # fmt: skip
        at = leg.via if leg.kind == "rtl" and leg.via is not None else leg.end
        at = len(entries) if at is None else at
        end_frame = _leg_frame(framed, leg, px4)
        zs = altitudes(s, z0, z1, vertices)
        if leg.start is None and takeoff_before(framed, leg) is None:
            vertices = [(0, z0), *vertices]  # the leg's start altitude, held at home first
        for k, _ in vertices:
            t = float(ground.t[k])
            lat = leg.a[0] + t * (leg.b[0] - leg.a[0])
            lon = leg.a[1] + t * (leg.b[1] - leg.a[1])
            z = float(zs[k]) - (home_m if end_frame == Frame.GLOBAL_RELATIVE_ALT_INT else 0.0)
            item = MissionItem(
                Command.NAV_WAYPOINT,
                end_frame,
                deg_e7(lat),
                deg_e7(lon),
                z,
                0.0,
                0.0,
                0.0,
                float("nan"),
            )
            if leg.kind == "jump":  # flown on the back edge only (jump_block)
                jumps.setdefault(leg.via or 0, []).append(Entry(item))
            else:
                before.setdefault(at, []).append(Entry(item))
    return before, list(jumps.items())


def _steepest(terrain: Terrain, leg: Leg, ground: GroundBounds) -> tuple[float, float]:
    """The steepest rise and fall of the DEM's surface along a leg, metres per metre."""
    t = ground.t
    h = terrain.heights_at(
        leg.a[0] + t * (leg.b[0] - leg.a[0]), leg.a[1] + t * (leg.b[1] - leg.a[1])
    )
    if len(t) < 2 or ground.length_m <= 0:
        return 0.0, 0.0
    slope = np.diff(h) / (np.diff(t) * ground.length_m)
    return max(float(slope.max()), 0.0), max(float(-slope.min()), 0.0)


def _check_extent(mission: Mission, track: list[Leg], grounds: list[GroundBounds]) -> None:
    off = [n for n, g in enumerate(grounds) if not bool(np.all(g.covered))]
    if not off:
        return
    names = [leg_name(mission, n, track[n]) for n in off]
    more = f" (and {len(names) - 5} more)" if len(names) > 5 else ""
    raise MissionError(
        "terrain",
        f"{len(off)} legs leave the DEM: {'; '.join(names[:5])}{more}",
        "give DEM files that cover the whole mission (--terrain FILE...)",
    )


def _leg_frame(mission: Mission, leg: Leg, px4: bool) -> Frame:
    """The frame of waypoints added on ``leg``: AMSL for PX4, else as its end item (INT form)."""
    end = leg.start if leg.kind == "rtl" else leg.end
    frame = mission.entries[end].item.frame if end is not None else Frame.GLOBAL_RELATIVE_ALT
    if px4 or frame in (Frame.GLOBAL, Frame.GLOBAL_INT):
        return Frame.GLOBAL_INT
    return Frame.GLOBAL_RELATIVE_ALT_INT


def _frame_for(entry: Entry, px4: bool, terrain_frame: bool) -> int:
    """The frame an item is written in: AMSL for PX4 and QGC's mode 3, else its own (or terrain)."""
    frame = entry.item.frame
    if entry.altitude_mode == CALC_ABOVE_TERRAIN:
        return Frame.GLOBAL  # as QGroundControl writes it: AMSL, the mode kept in the file
    if px4:
        float_frames = (Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_TERRAIN_ALT)
        return Frame.GLOBAL if frame in float_frames else Frame.GLOBAL_INT
    if terrain_frame and entry.item.has_position:
        return Frame.GLOBAL_TERRAIN_ALT if frame in INT_FRAMES else Frame.GLOBAL_TERRAIN_ALT_INT
    return frame


def _follows(mission: Mission, leg: Leg, opts: TerrainOptions) -> bool:
    """Whether ArduPilot flies ``leg`` in the terrain frame (its end's, an RTL's start's)."""
    decides = leg.start if leg.kind == "rtl" else leg.end
    if mission.info.firmware_type == Autopilot.PX4 or decides is None:
        return False
    return _frame_for(mission.entries[decides], False, opts.terrain_frame) in TERRAIN_FRAMES


def _framed(
    entry: Entry,
    z: float,
    terrain: Terrain,
    home_m: float,
    px4: bool,
    terrain_frame: bool,
    notes: list[str],
) -> Entry:
    """``entry`` at altitude ``z`` (metres AMSL), in the frame its autopilot takes."""
    item = entry.item
    frame = _frame_for(entry, px4, terrain_frame)
    if entry.altitude_mode == CALC_ABOVE_TERRAIN:
        return replace(entry, item=replace(item, frame=frame, z=z))
    if px4 and item.frame in TERRAIN_FRAMES:
        notes.append(
            f"{entry.label or 'an item'}: terrain frame → AMSL (PX4 takes no terrain frames)"
        )
    ground = terrain.height_at(item.lat, item.lon) if item.has_position else home_m
    if frame in TERRAIN_FRAMES:
        value = z - ground
    elif frame in (Frame.GLOBAL, Frame.GLOBAL_INT):
        value = z
    else:
        value = z - home_m
    if frame == item.frame and abs(value - item.z) < 1e-6:
        return entry
    mode = entry.altitude_mode
    return replace(
        entry,
        item=replace(item, frame=frame, z=value),
        altitude_mode=None if mode is None else _MODE.get(frame, mode),
        altitude=None if mode is None else value,
    )


_MODE: Mapping[int, int] = {
    Frame.GLOBAL: 2,
    Frame.GLOBAL_INT: 2,
    Frame.GLOBAL_RELATIVE_ALT: 1,
    Frame.GLOBAL_RELATIVE_ALT_INT: 1,
    Frame.GLOBAL_TERRAIN_ALT: 4,
    Frame.GLOBAL_TERRAIN_ALT_INT: 4,
}
"""QGroundControl's ``AltitudeMode`` of each frame (1 relative, 2 AMSL, 4 terrain frame)."""
