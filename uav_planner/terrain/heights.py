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
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np

from ..errors import MissionError, OptionsError
from ..mission import Entry, Mission, MissionItem, deg_e7
from ..track import TAKEOFF_COMMANDS, Leg, insert_entries, legs
from ..vocabulary import Autopilot, Command, Frame
from .check import (
    LANDINGS,
    LegCheck,
    check_mission,
    home_ground,
    item_amsl,
    leg_ends,
    leg_name,
    takeoff_before,
)
from .model import GroundBounds, Terrain
from .profile import Infeasible, altitudes, feasible, fit, node_band

DEFAULT_MIN_AGL_M = 30.0
"""Lowest height above the ground, metres: clear of trees and masts of most open country."""

DEFAULT_MAX_AGL_M = 120.0
"""Highest height above the ground, metres: the EU open category's limit (Regulation (EU)
2019/947, UAS.OPEN.010), counted above the closest point of the surface."""

DEFAULT_CLIMB_M_S = 2.5
"""A multicopter's largest climb rate, m/s: ArduPilot Copter's ``WPNAV_SPEED_UP`` (PX4's is 3)."""

DEFAULT_DESCENT_M_S = 1.5
"""A multicopter's largest descent rate, m/s: ArduPilot's ``WPNAV_SPEED_DN``, PX4's
``MPC_Z_VEL_MAX_DN``."""

FIXED_WING_RATE_M_S = 5.0
"""A fixed wing's (or a VTOL's in cruise) largest climb and sink rate, m/s: ArduPilot Plane's
``TECS_CLMB_MAX`` and ``TECS_SINK_MAX``, PX4's ``FW_T_CLMB_MAX`` and ``FW_T_SINK_MAX``."""

DEFAULT_SPEED_M_S = 15.0
"""Horizontal speed the gradients are taken at when the mission gives no cruise speed, m/s."""

ROTORCRAFT = frozenset({2, 3, 4, 13, 14, 15})
"""MAV_TYPEs that climb in place: quadrotor, coaxial, helicopter, hexa-, octo- and tricopter."""

STEEPEST_GRADIENT = 1e3
"""The gradient bound of a vehicle that climbs in place, metres per metre (all but vertical)."""

TERRAIN_FRAMES = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
CALC_ABOVE_TERRAIN = 3
"""QGroundControl's ``AltitudeMode`` "calculated above terrain"."""


class Profile(Enum):
    """How altitude changes along the route."""

    FOLLOW = "follow"
    """Keep each item's altitude; add waypoints only where the band needs them."""
    CONSTANT = "constant"
    """One AMSL altitude over as many consecutive items as the band allows."""


@dataclass(frozen=True)
class TerrainOptions:
    """The height band and the vehicle's vertical limits.

    Attributes
    ----------
    min_agl_m, max_agl_m
        The band above the ground, metres (the DEM's margin is kept on top).
    climb_m_s, descent_m_s
        Largest climb and descent rates, m/s; ``None``: by the mission's vehicle type
        (:data:`DEFAULT_CLIMB_M_S` and :data:`DEFAULT_DESCENT_M_S` for a multicopter,
        :data:`FIXED_WING_RATE_M_S` otherwise).
    speed_m_s
        Horizontal speed, m/s; ``None``: the mission's cruise speed, else
        :data:`DEFAULT_SPEED_M_S`.
    profile
        :class:`Profile`.
    terrain_frame
        ArduPilot only: put every item in the terrain frame.
    gradient_limited
        Whether the climb and descent rates bound the path's gradient (rate / speed): a fixed
        wing's (and a VTOL's in cruise) do; a multicopter flies any straight 3D line, slowing
        down to climb. ``None``: by the mission's vehicle type (multicopters and helicopters
        not, any other or unknown type yes).
    """

    min_agl_m: float = DEFAULT_MIN_AGL_M
    max_agl_m: float = DEFAULT_MAX_AGL_M
    climb_m_s: float | None = None
    descent_m_s: float | None = None
    speed_m_s: float | None = None
    profile: Profile = Profile.FOLLOW
    terrain_frame: bool = False
    gradient_limited: bool | None = None

    def __post_init__(self) -> None:
        for name in ("min_agl_m", "climb_m_s", "descent_m_s"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise OptionsError(f"{name} must be a finite number ≥ 0, got {v}")
        if not (math.isfinite(self.max_agl_m) and self.max_agl_m > self.min_agl_m):
            raise OptionsError(
                f"max_agl_m must exceed min_agl_m ({self.min_agl_m:g}), got {self.max_agl_m}"
            )
        if self.speed_m_s is not None and not (
            math.isfinite(self.speed_m_s) and self.speed_m_s > 0
        ):
            raise OptionsError(f"speed_m_s must be > 0, got {self.speed_m_s}")

    def rates(self, vehicle_type: int | None) -> tuple[float, float]:
        """Largest climb and descent rates for a MAV_TYPE, m/s (see climb_m_s)."""
        copter = vehicle_type in ROTORCRAFT
        climb = DEFAULT_CLIMB_M_S if copter else FIXED_WING_RATE_M_S
        descent = DEFAULT_DESCENT_M_S if copter else FIXED_WING_RATE_M_S
        return (
            climb if self.climb_m_s is None else self.climb_m_s,
            descent if self.descent_m_s is None else self.descent_m_s,
        )

    def gradients(self, mission: Mission) -> tuple[float, float]:
        """Largest climb and descent gradients, metres per metre flown (see gradient_limited)."""
        limited = self.gradient_limited
        if limited is None:
            limited = mission.info.vehicle_type not in ROTORCRAFT
        if not limited:
            return STEEPEST_GRADIENT, STEEPEST_GRADIENT
        climb, descent = self.rates(mission.info.vehicle_type)
        speed = self.speed_m_s or mission.info.cruise_speed_m_s or DEFAULT_SPEED_M_S
        return climb / speed, descent / speed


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
    """

    legs: tuple[LegCheck, ...]
    added: int
    worst_margin_m: float
    time_s: float
    home_ground_m: float
    terrain: tuple[str, ...]
    notes: tuple[str, ...]
    options: TerrainOptions = field(default_factory=TerrainOptions)

    def lines(self) -> list[str]:
        """The report as text, one line each."""
        o = self.options
        head = (
            f"terrain: {len(self.legs)} legs checked in the band {o.min_agl_m:g}–"
            f"{o.max_agl_m:g} m AGL ({o.profile.value}), worst margin {self.worst_margin_m:.1f} m, "
            f"{self.added} waypoints added, {self.time_s:.2f} s"
        )
        return [head, *(f"  DEM {t}" for t in self.terrain), *(f"  {n}" for n in self.notes)]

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
        }


def apply_terrain(
    mission: Mission, terrain: Terrain, options: TerrainOptions | None = None
) -> tuple[Mission, TerrainReport]:
    """Give every item of ``mission`` a safe altitude over ``terrain``, adding waypoints as needed.

    Parameters
    ----------
    mission
        The mission (its entries; a start-and-goal mission is one leg at its altitude above home).
    terrain
        The DEM.
    options
        The band, the limits and the profile (default :class:`TerrainOptions`).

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
    px4 = mission.info.firmware_type == Autopilot.PX4
    entries = list(mission.entries)
    targets = _targets(mission, terrain, home_m, notes)
    band = _clamp(mission, track, grounds, targets, opts, notes)
    if opts.profile is Profile.CONSTANT:
        _constant_runs(mission, track, grounds, targets, opts, band)
    for i, z in targets.items():
        entries[i] = _framed(entries[i], z, terrain, home_m, px4, opts.terrain_frame, notes)
    framed = replace(mission, entries=tuple(entries))
    before = _added(framed, mission, track, grounds, terrain, home_m, opts)
    out = replace(framed, entries=insert_entries(framed.entries, before))
    checks = check_mission(out, terrain, opts.min_agl_m, opts.max_agl_m, home_m)
    bad = [c for c in checks if c.margin_m < -1e-3]
    if bad:  # a bug, not bad input: the fit and the check disagree
        raise AssertionError(f"terrain check failed after fitting: {bad[0].line()}")
    added = sum(len(v) for v in before.values())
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
    )


def _added(
    framed: Mission,
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    terrain: Terrain,
    home_m: float,
    opts: TerrainOptions,
) -> dict[int, list[Entry]]:
    """The waypoints each leg needs, keyed by the entry they go before (:func:`insert_entries`)."""
    climb, descent = opts.gradients(mission)
    px4 = mission.info.firmware_type == Autopilot.PX4
    entries = framed.entries
    before: dict[int, list[Entry]] = {}
    for n, (leg, ground) in enumerate(zip(track, grounds, strict=True)):
        z0, z1, follows = leg_ends(framed, leg, terrain, home_m)
        if follows:
            continue  # ArduPilot follows the ground itself; the check weighs the ends' AGL
        s = ground.t * ground.length_m
        lo, hi = node_band(ground, opts.min_agl_m, opts.max_agl_m)
        f = feasible(s, lo, hi, z0, z1, climb, descent)
        if isinstance(f, Infeasible):
            raise _impossible(mission, n, leg, f)
        vertices = fit(s, *f, z0, z1, climb, descent)
        if not vertices:
            continue
        if leg.kind == "jump":
            raise _impossible(
                mission,
                n,
                leg,
                Infeasible(
                    vertices[0][0] / len(s),
                    "a jump's path needs waypoints added (not done on jumps)",
                ),
            )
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
            before.setdefault(at, []).append(Entry(item))
    return before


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


def _impossible(mission: Mission, n: int, leg: Leg, why: Infeasible) -> MissionError:
    lat = leg.a[0] + why.t * (leg.b[0] - leg.a[0])
    lon = leg.a[1] + why.t * (leg.b[1] - leg.a[1])
    return MissionError(
        leg_name(mission, n, leg),
        f"no altitude keeps the band at ({lat:.6f}, {lon:.6f}): {why.what}",
        "widen the band (--min-agl/--max-agl), raise the climb or descent limits, or move the leg",
    )


def _targets(
    mission: Mission, terrain: Terrain, home_m: float, notes: list[str]
) -> dict[int, float]:
    """Each positioned item's altitude target, metres AMSL (take-offs too: they are at home)."""
    out: dict[int, float] = {}
    for i, e in enumerate(mission.entries):
        if not (e.item.has_position or e.item.command in TAKEOFF_COMMANDS):
            continue
        z = item_amsl(e, terrain, home_m, resolve=True)
        if z is None:
            raise MissionError(
                e.label or f"entry {i}", "has no altitude", "give it one, or AltitudeMode 3"
            )
        if e.altitude_mode == CALC_ABOVE_TERRAIN:
            notes.append(f"{e.label}: above terrain {e.altitude:g} m, resolved to {z:.1f} m AMSL")
        out[i] = z
    return out


def _item_band(
    track: list[Leg], grounds: list[GroundBounds], opts: TerrainOptions
) -> dict[int | None, tuple[float, float]]:
    """The band at each leg end (``None``: home), every leg touching it, metres AMSL."""
    band: dict[int | None, tuple[float, float]] = {}
    for leg, g in zip(track, grounds, strict=True):
        lo, hi = node_band(g, opts.min_agl_m, opts.max_agl_m)
        for at, k in ((leg.start, 0), (leg.end, -1)):
            a, b = band.get(at, (-math.inf, math.inf))
            band[at] = (max(a, float(lo[k])), min(b, float(hi[k])))
    return band


def _clamp(
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    targets: dict[int, float],
    opts: TerrainOptions,
    notes: list[str],
) -> dict[int | None, tuple[float, float]]:
    """Move each target into the band at its item (every leg through it); the bands used."""
    band = _item_band(track, grounds, opts)
    first = track[0] if track else None
    if (
        first
        and first.start is None
        and first.end is not None
        and None in band
        and takeoff_before(mission, first) is None
    ):  # flown from home at its altitude
        (a, b), (c, d) = band[first.end], band[None]
        band[first.end] = (max(a, c), min(b, d))
    for i, z in list(targets.items()):
        at: int | None = i if mission.entries[i].item.has_position else None
        if mission.entries[i].item.command in TAKEOFF_COMMANDS and (
            mission.info.firmware_type != Autopilot.PX4
        ):
            at = None  # ArduPilot climbs where it is: at home
        if at not in band:
            continue  # no leg flies through it (after an RTL, a landing)
        lo, hi = band[at]
        label = mission.entries[i].label or f"entry {i}"
        if lo > hi:
            raise MissionError(
                label,
                f"no altitude keeps the band here ({lo - hi:.1f} m too narrow)",
                "widen the band (--min-agl/--max-agl)",
            )
        if mission.entries[i].item.command in LANDINGS:
            continue  # it descends to the ground: the leg to it is flown at the one before
        new = min(max(z, lo), hi)
        if abs(new - z) > 1e-6:
            way = "raised" if new > z else "lowered"
            notes.append(
                f"{label}: {way} by {abs(new - z):.1f} m to {new:.1f} m AMSL (band "
                f"{lo:.1f}–{hi:.1f} m AMSL)"
            )
            targets[i] = new
    return band


def _constant_runs(
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    targets: dict[int, float],
    opts: TerrainOptions,
    band: dict[int | None, tuple[float, float]],
) -> None:
    """One altitude per run of consecutive plain legs whose bands share one; targets set.

    An item where the run's altitude leaves its own band (the next leg's ground) keeps the
    nearest altitude inside it.
    """
    run: list[int] = []
    lo, hi = -math.inf, math.inf

    def close() -> None:
        if run:
            z = min(max(targets[run[0]], lo), hi)
            for i in run:
                a, b = band.get(i, (-math.inf, math.inf))
                targets[i] = min(max(z, a), b)

    for leg, g in zip(track, grounds, strict=True):
        if leg.kind != "leg" or leg.end is None or leg.end not in targets:
            continue
        if mission.entries[leg.end].item.command in LANDINGS:
            continue
        a = float(np.max(g.upper)) + opts.min_agl_m
        b = float(np.min(g.lower)) + opts.max_agl_m
        if max(lo, a) <= min(hi, b):
            lo, hi = max(lo, a), min(hi, b)
            run.append(leg.end)
            if leg.start is not None and leg.start in targets and leg.start not in run:
                run.insert(0, leg.start)
        else:
            close()
            run, lo, hi = [leg.end], a, b
    close()


def _leg_frame(mission: Mission, leg: Leg, px4: bool) -> Frame:
    """The frame of waypoints added on ``leg``: AMSL for PX4, else as its end item (INT form)."""
    end = leg.start if leg.kind == "rtl" else leg.end
    frame = mission.entries[end].item.frame if end is not None else Frame.GLOBAL_RELATIVE_ALT
    if px4 or frame in (Frame.GLOBAL, Frame.GLOBAL_INT):
        return Frame.GLOBAL_INT
    return Frame.GLOBAL_RELATIVE_ALT_INT


_INT: Mapping[int, int] = {
    Frame.GLOBAL: Frame.GLOBAL_INT,
    Frame.GLOBAL_RELATIVE_ALT: Frame.GLOBAL_RELATIVE_ALT_INT,
    Frame.GLOBAL_TERRAIN_ALT: Frame.GLOBAL_TERRAIN_ALT_INT,
}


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
    label = entry.label or "an item"
    if entry.altitude_mode == CALC_ABOVE_TERRAIN:
        # QGC: frame GLOBAL, z the DEM's height + Altitude; the mode stays in the file.
        return replace(entry, item=replace(item, frame=Frame.GLOBAL, z=z))
    ground = terrain.height_at(item.lat, item.lon) if item.has_position else home_m
    frame = item.frame
    if px4:
        if frame in TERRAIN_FRAMES:
            notes.append(f"{label}: terrain frame → AMSL (PX4 takes no terrain frames)")
        frame = (
            Frame.GLOBAL
            if frame in (Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_TERRAIN_ALT)
            else Frame.GLOBAL_INT
        )
    elif terrain_frame and item.has_position:
        frame = Frame.GLOBAL_TERRAIN_ALT if frame in _INT else Frame.GLOBAL_TERRAIN_ALT_INT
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
