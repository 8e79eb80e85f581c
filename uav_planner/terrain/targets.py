"""Each item's altitude before the legs are fitted: its target, in the band, within the limits.

An item's target is what its altitude means (relative to home, AMSL, above terrain; QGC's
``AltitudeMode`` 3 resolved from the DEM). It is moved into the band at the item (over every leg
through it) and, with :attr:`~.options.Profile.CONSTANT`, runs of items share one altitude where
the band allows. Then each run of consecutive legs is made fittable as a whole: the climb and
descent gradients may not allow two neighbouring items' altitudes over a short leg, so the items
are moved the least, in order, that keeps every leg of the run feasible (:func:`_hold_chain`).
Each move is a note.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import MissionError
from ..mission import Mission
from ..track import TAKEOFF_COMMANDS, Leg
from ..vocabulary import Autopilot, Command
from .check import LANDINGS, item_amsl, leg_name, takeoff_before
from .model import GroundBounds, Terrain
from .options import CALC_ABOVE_TERRAIN, ROTORCRAFT, Profile, TerrainOptions
from .profile import Infeasible, node_band


def impossible(mission: Mission, n: int, leg: Leg, why: Infeasible) -> MissionError:
    """The error of leg ``n`` on which no profile holds the band (``why``)."""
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
    mission: Mission, track: list[Leg], grounds: list[GroundBounds], opts: TerrainOptions
) -> dict[int | None, tuple[float, float]]:
    """The band at each leg end (``None``: home), every leg touching it, metres AMSL.

    A leg to home (RTL) or to a landing ends at its start's altitude (:func:`~.check.leg_ends`):
    the start holds the band at the leg's end too, the ground under home or the landing.
    """
    band: dict[int | None, tuple[float, float]] = {}
    for leg, g in zip(track, grounds, strict=True):
        lo, hi = node_band(g, opts.min_agl_m, opts.max_agl_m)
        level = leg.kind == "rtl" or (
            leg.end is not None and mission.entries[leg.end].item.command in LANDINGS
        )
        ends = [(leg.start, 0), (leg.end, -1)] + ([(leg.start, -1)] if level else [])
        for at, k in ends:
            a, b = band.get(at, (-math.inf, math.inf))
            band[at] = (max(a, float(lo[k])), min(b, float(hi[k])))
    return band


def _clamp(
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    targets: dict[int, float],
    terrain: Terrain,
    opts: TerrainOptions,
    notes: list[str],
) -> dict[int | None, tuple[float, float]]:
    """Move each target into the band at its item (every leg through it); the bands used.

    A landing keeps its target (it descends to the ground), but a fixed wing's NAV_LAND gets
    the DEM's height under it: ArduPlane and PX4 flare for the ground at the item's altitude, so
    one relative to home over higher ground would fly the approach into it.
    """
    band = _item_band(mission, track, grounds, opts)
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
        item = mission.entries[i].item
        if item.command in LANDINGS:  # the leg to it is flown at the one before's altitude
            if item.command == Command.NAV_LAND and mission.info.vehicle_type not in ROTORCRAFT:
                ground = terrain.height_at(item.lat, item.lon)
                if abs(ground - z) > 0.05:  # a fixed wing's flare aims at the item's altitude
                    notes.append(
                        f"{label}: a fixed wing lands at the item's altitude: set to the ground "
                        f"there, {ground:.1f} m AMSL (it said {z:.1f} m)"
                    )
                    targets[i] = ground
            continue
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


def _chains(mission: Mission, track: list[Leg], follows: list[bool]) -> list[list[int]]:
    """Runs of consecutive plain legs, each starting where the one before ends (leg numbers).

    A run starts at home only after a take-off (the take-off's altitude is then free); a leg
    to a landing or in the terrain frame ends a run, as do RTLs and jumps.
    """
    out: list[list[int]] = []
    run: list[int] = []
    for n, leg in enumerate(track):
        plain = (
            leg.kind == "leg"
            and leg.end is not None
            and not follows[n]
            and mission.entries[leg.end].item.command not in LANDINGS
            and (leg.start is not None or takeoff_before(mission, leg) is not None)
        )
        if plain and run and track[run[-1]].end == leg.start:
            run.append(n)
            continue
        if run:
            out.append(run)
        run = [n] if plain else []
    if run:
        out.append(run)
    return out


def _line(
    track: list[Leg], grounds: list[GroundBounds], run: list[int], opts: TerrainOptions
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int], list[int | None]]:
    """A run's chord ends as one line: distance, band, leg and item (``None`` home) of each.

    A junction node is both the leg before's end and the next leg's start: its band holds both.
    """
    s_parts: list[np.ndarray] = []
    lo_parts: list[np.ndarray] = []
    hi_parts: list[np.ndarray] = []
    leg_of: list[int] = []
    item_at: list[int | None] = []
    offset = 0.0
    for j, n in enumerate(run):
        g = grounds[n]
        lo, hi = node_band(g, opts.min_agl_m, opts.max_agl_m)
        s = offset + g.t * g.length_m
        first = 0 if j == 0 else 1
        if j:
            lo_parts[-1][-1] = max(lo_parts[-1][-1], lo[0])
            hi_parts[-1][-1] = min(hi_parts[-1][-1], hi[0])
        s_parts.append(s[first:])
        lo_parts.append(lo[first:].copy())
        hi_parts.append(hi[first:].copy())
        leg_of += [n] * (len(s) - first)
        ends: list[int | None] = [_CHORD] * (len(s) - first)
        if j == 0:
            ends[0] = track[n].start
        ends[-1] = track[n].end
        item_at += ends
        offset = float(s[-1])
    return (
        np.concatenate(s_parts),
        np.concatenate(lo_parts),
        np.concatenate(hi_parts),
        leg_of,
        item_at,
    )


def _hold_chain(
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    run: list[int],
    home_takeoff: int | None,
    targets: dict[int, float],
    band: dict[int | None, tuple[float, float]],
    opts: TerrainOptions,
    notes: list[str],
) -> None:
    """Move the run's items' altitudes (least, in order) so that every leg of it can be fitted.

    The run's chord ends make one line of nodes (:func:`_line`); a backward pass gives at each
    the altitudes from which the rest of the run keeps the band within the climb and descent
    gradients, and a forward pass then fixes each item at the altitude nearest its target that
    stays reachable from the item before. A run from home starts at its take-off.
    """
    climb, descent = opts.gradients(mission)
    s, lo, hi, leg_of, item_at = _line(track, grounds, run, opts)
    for k, at in enumerate(item_at):
        if at != _CHORD:
            a, b = band.get(at, (-math.inf, math.inf))
            lo[k], hi[k] = max(lo[k], a), min(hi[k], b)
    b_lo, b_hi = lo.copy(), hi.copy()
    for k in range(len(s) - 2, -1, -1):
        ds = s[k + 1] - s[k]
        b_lo[k] = max(lo[k], b_lo[k + 1] - climb * ds)
        b_hi[k] = min(hi[k], b_hi[k + 1] + descent * ds)
        if b_lo[k] > b_hi[k] + 1e-6:
            n = leg_of[k]
            last = len(leg_of) - 1 - leg_of[::-1].index(n)
            t = 1.0 - (s[last] - s[k]) / max(grounds[n].length_m, 1e-9)
            why = _NO_WAY
            if lo[k] > hi[k] + 1e-6:
                why = f"the ground varies by more than the band allows ({lo[k] - hi[k]:.1f} m too much)"
            raise impossible(mission, n, track[n], Infeasible(min(max(t, 0.0), 1.0), why))
    r_lo, r_hi = -math.inf, math.inf
    for k, at in enumerate(item_at):
        if k:
            ds = s[k] - s[k - 1]
            r_lo, r_hi = r_lo - descent * ds, r_hi + climb * ds
        r_lo, r_hi = max(r_lo, b_lo[k]), min(r_hi, b_hi[k])
        index = home_takeoff if at is None else at
        if index is None or index == _CHORD:
            continue
        z = targets[index]
        new = min(max(z, r_lo), r_hi)
        if abs(new - z) > 1e-6:
            label = mission.entries[index].label or f"entry {index}"
            way = "raised" if new > z else "lowered"
            notes.append(
                f"{label}: {way} by {abs(new - z):.1f} m to {new:.1f} m AMSL to keep the band "
                "within the climb and descent limits"
            )
            targets[index] = new
        r_lo = r_hi = targets[index]


_CHORD = -1
"""An inner chord end (no item) in :func:`_line`'s item list."""

_NO_WAY = "the climb and descent limits cannot keep the band along these legs"


def choose_altitudes(
    mission: Mission,
    track: list[Leg],
    grounds: list[GroundBounds],
    follows: list[bool],
    terrain: Terrain,
    home_m: float,
    opts: TerrainOptions,
    notes: list[str],
) -> dict[int, float]:
    """Each item's altitude, metres AMSL: its target, moved into the band and the limits.

    Parameters
    ----------
    mission, track, grounds
        The mission, its legs and the ground under each.
    follows
        Which legs ArduPilot flies in the terrain frame.
    terrain, home_m, opts
        The DEM, the ground at home (metres AMSL) and the options.
    notes
        Gets a line for each item moved.

    Returns
    -------
    dict
        Entry index → altitude AMSL, for every positioned item and take-off.

    Raises
    ------
    MissionError
        No altitude keeps the band at an item, or along a run of legs.
    """
    targets = _targets(mission, terrain, home_m, notes)
    band = _clamp(mission, track, grounds, targets, terrain, opts, notes)
    if opts.profile is Profile.CONSTANT:
        _constant_runs(mission, track, grounds, targets, opts, band)
    home_takeoff = takeoff_before(mission, track[0]) if track else None
    for run in _chains(mission, track, follows):
        _hold_chain(mission, track, grounds, run, home_takeoff, targets, band, opts, notes)
    return targets
