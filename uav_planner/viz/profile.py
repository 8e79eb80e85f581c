"""The vertical profile of a mission over the DEM: terrain, route, height band and zone bands.

:func:`profile_along` samples the whole track once (:class:`VerticalProfile`); :func:`plot_profile`
draws it as a PNG and :func:`log_profile` logs it into a rerun recording, both from that.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from ..geometry.sphere import distance_m
from ..mission import Mission
from ..terrain.check import leg_ends
from ..terrain.model import Terrain
from ..terrain.zones import ZoneBand, crossed
from ..track import legs
from .plot import legend, plt, save

SAMPLES_PER_LEG = 400
"""Samples of the ground along each leg for the figure."""


@dataclass(frozen=True)
class VerticalProfile:
    """A mission's track unrolled: distance along it against heights AMSL.

    Attributes
    ----------
    s
        ``(N,)`` distance along the track, metres.
    ground, route
        ``(N,)`` the DEM's surface and the route's altitude there, metres AMSL.
    items, inserted
        ``(K, 2)`` ``(s, altitude)`` of the user's items and of inserted waypoints.
    zones
        ``(s_from, s_to, floor, ceiling, name)`` where the track passes under or over a zone.
    min_agl_m, max_agl_m
        The height band.
    margin_m
        The DEM's margin, metres.
    """

    s: NDArray[np.float64]
    ground: NDArray[np.float64]
    route: NDArray[np.float64]
    items: NDArray[np.float64]
    inserted: NDArray[np.float64]
    zones: tuple[tuple[float, float, float, float, str], ...]
    min_agl_m: float
    max_agl_m: float
    margin_m: float


def profile_along(
    mission: Mission,
    terrain: Terrain,
    home_m: float,
    min_agl_m: float,
    max_agl_m: float,
    bands: Sequence[ZoneBand] = (),
) -> VerticalProfile:
    """Sample ``mission``'s track over ``terrain``.

    Parameters
    ----------
    mission
        The mission as flown (items' frames and altitudes).
    terrain
        The DEM.
    home_m
        The ground at home, metres AMSL.
    min_agl_m, max_agl_m
        The height band, metres.
    bands
        Zone volumes to show where the track crosses them (:func:`uav_planner.terrain.zones.zone_bands`).
    """
    s_all: list[NDArray[np.float64]] = []
    g_all: list[NDArray[np.float64]] = []
    z_all: list[NDArray[np.float64]] = []
    items: list[tuple[float, float]] = []
    inserted: list[tuple[float, float]] = []
    zones: list[tuple[float, float, float, float, str]] = []
    s0 = 0.0
    for leg in legs(mission):
        z0, z1, follows = leg_ends(mission, leg, terrain, home_m)
        t = np.linspace(0.0, 1.0, SAMPLES_PER_LEG)
        lat = leg.a[0] + t * (leg.b[0] - leg.a[0])
        lon = leg.a[1] + t * (leg.b[1] - leg.a[1])
        ground = terrain.heights_at(lat, lon)
        length = distance_m(leg.a, leg.b)
        if follows:
            route = ground + (z0 - ground[0]) + t * ((z1 - ground[-1]) - (z0 - ground[0]))
        else:
            route = z0 + t * (z1 - z0)
        s = s0 + t * length
        s_all.append(s)
        g_all.append(ground)
        z_all.append(route)
        if leg.end is not None:
            (items if mission.entries[leg.end].label else inserted).append(
                (float(s[-1]), float(route[-1]))
            )
        for b in bands:
            hit = crossed(leg.a, leg.b, t, b.volume.shapes, 0.0)
            if hit.any():
                k = np.flatnonzero(hit)
                zones.append(
                    (float(s[k[0]]), float(s[k[-1] + 1]), b.floor_m, b.ceiling_m, b.zone.identifier)
                )
        s0 += length
    return VerticalProfile(
        np.concatenate(s_all) if s_all else np.zeros(0),
        np.concatenate(g_all) if g_all else np.zeros(0),
        np.concatenate(z_all) if z_all else np.zeros(0),
        np.asarray(items, dtype=np.float64).reshape(-1, 2),
        np.asarray(inserted, dtype=np.float64).reshape(-1, 2),
        tuple(zones),
        min_agl_m,
        max_agl_m,
        max(g.margin_m for g in terrain.grids),
    )


def plot_profile(profile: VerticalProfile, out: str | Path, title: str = "") -> None:
    """Write the vertical profile as a PNG (atomically).

    Terrain (filled, with its margin shaded), the band ``min_agl``–``max_agl`` above it
    (dashed), the route (the user's items as dots, inserted waypoints as crosses) and the zones'
    bands where the track passes them.
    """
    p = profile
    fig, ax = plt.subplots(figsize=(10, 4))
    low = float(np.nanmin(p.ground)) - 20 if len(p.ground) else 0.0
    top = max(float(np.nanmax(p.route)), float(np.nanmax(p.ground + p.max_agl_m))) + 20
    for s_from, s_to, floor, ceiling, name in p.zones:
        lo_z = max(floor, low) if math.isfinite(floor) else low
        hi_z = min(ceiling, top) if math.isfinite(ceiling) else top
        ax.fill_between([s_from, s_to], lo_z, hi_z, color="tab:red", alpha=0.2, lw=0)
        ax.text((s_from + s_to) / 2, hi_z, name, ha="center", va="bottom", fontsize=7)
    ax.fill_between(p.s, low, p.ground, color="sienna", alpha=0.5, lw=0, label="terrain (DEM)")
    if p.margin_m:
        ax.fill_between(
            p.s,
            p.ground - p.margin_m,
            p.ground + p.margin_m,
            color="sienna",
            alpha=0.2,
            lw=0,
            label=f"DEM margin ±{p.margin_m:g} m",
        )
    ax.plot(
        p.s, p.ground + p.min_agl_m, "--", color="tab:orange", lw=1, label=f"{p.min_agl_m:g} m AGL"
    )
    ax.plot(
        p.s, p.ground + p.max_agl_m, "--", color="tab:purple", lw=1, label=f"{p.max_agl_m:g} m AGL"
    )
    ax.plot(p.s, p.route, color="tab:green", lw=1.5, label="route")
    if len(p.items):
        ax.plot(p.items[:, 0], p.items[:, 1], "o", color="tab:blue", ms=4, label="items")
    if len(p.inserted):
        ax.plot(
            p.inserted[:, 0],
            p.inserted[:, 1],
            "x",
            color="tab:green",
            ms=5,
            label="added waypoints",
        )
    ax.set_ylim(low, top)
    ax.set_xlabel("distance along the route (m)")
    ax.set_ylabel("height AMSL, EGM96 (m)")
    if title:
        ax.set_title(title, fontsize=9)
    legend(ax)
    fig.tight_layout()
    save(fig, out)


def log_profile(rec: rr.RecordingStream, profile: VerticalProfile, prefix: str = "profile") -> None:
    """Log the profile into a rerun recording (static), distance × height in metres.

    Entities: ``{prefix}/terrain``, ``{prefix}/band/min``, ``{prefix}/band/max``,
    ``{prefix}/route``, ``{prefix}/items``, ``{prefix}/inserted`` and one box per zone crossed
    under ``{prefix}/zones``.
    """
    p = profile

    def strip(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.stack([p.s, z], axis=-1)

    lines = (
        ("terrain", p.ground, (140, 80, 40)),
        ("band/min", p.ground + p.min_agl_m, (230, 130, 0)),
        ("band/max", p.ground + p.max_agl_m, (140, 60, 180)),
        ("route", p.route, (0, 160, 0)),
    )
    for name, z, colour in lines:
        rec.log(f"{prefix}/{name}", rr.LineStrips2D([strip(z)], colors=[colour]), static=True)
    for name, pts, colour in (
        ("items", p.items, (30, 90, 200)),
        ("inserted", p.inserted, (0, 120, 0)),
    ):
        if len(pts):
            rec.log(f"{prefix}/{name}", rr.Points2D(pts, radii=2.0, colors=[colour]), static=True)
    top = float(np.nanmax(p.ground)) + p.max_agl_m + 50 if len(p.ground) else 0.0
    bottom = float(np.nanmin(p.ground)) if len(p.ground) else 0.0
    for k, (s_from, s_to, floor, ceiling, name) in enumerate(p.zones):
        lo_z = floor if math.isfinite(floor) else bottom
        hi_z = ceiling if math.isfinite(ceiling) else top
        rec.log(
            f"{prefix}/zones/{k}",
            rr.Boxes2D(
                mins=[s_from, lo_z],
                sizes=[s_to - s_from, hi_z - lo_z],
                labels=[name],
                colors=[(200, 40, 40)],
            ),
            static=True,
        )
