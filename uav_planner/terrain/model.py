"""The ground under a mission: heights at points and rigorous bounds along legs.

A leg is flown along the straight line in latitude and longitude between its ends (what
ArduPilot's and PX4's flat-earth position control follow; over a 10 km leg it departs from the
great circle by under 2 m, well inside :attr:`Terrain.lateral_m`'s default). The leg is cut into
*chords* short enough (a quarter of a post spacing) that each lies in a few interpolation cells;
the bound of a chord is taken over every post of every cell that the chord, widened by the
lateral margin, touches. The bilinear surface over a cell lies between its posts, so the surface
under the chord lies within ``[lower, upper]`` exactly, and ± the DEM's vertical accuracy the
true ground does (as far as the DEM's stated accuracy holds).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MissionError, MissionFileError
from ..geometry.sphere import distance_m
from ..mission import LatLon
from .dem import Grid, mosaic, read_geotiff, read_hgt

CHORDS_PER_POST = 4
"""Chords per post spacing along a leg: each chord then spans at most two cells a side."""

MAX_CHORDS = 2_000_000
"""Most chords one leg is cut into (a 2000 km leg over 1″ SRTM)."""

DEFAULT_LATERAL_M = 5.0
"""How far either side of the leg the ground counts, metres: a small UAS's cross-track error in
wind is a few metres (and the leg's departure from the great circle is under 2 m at 10 km)."""


@dataclass(frozen=True)
class GroundBounds:
    """The ground under a leg, chord by chord.

    Attributes
    ----------
    t
        ``(N + 1,)`` chord ends as fractions of the leg, 0 to 1.
    upper, lower
        ``(N,)`` bounds on the ground under each chord, metres AMSL, the DEM's margin included;
        NaN where no grid covers the chord.
    length_m
        The leg's length, metres.
    """

    t: NDArray[np.float64]
    upper: NDArray[np.float64]
    lower: NDArray[np.float64]
    length_m: float

    @property
    def covered(self) -> NDArray[np.bool_]:
        """Whether each chord lies on the DEM."""
        return np.isfinite(self.upper)


class Terrain:
    """Elevation data: one or more grids, heights above mean sea level (EGM96), metres.

    Parameters
    ----------
    grids
        The grids (see :meth:`from_files`); grids on one lattice are joined.
    lateral_m
        How far either side of a leg the ground counts, metres (:data:`DEFAULT_LATERAL_M`).
    """

    def __init__(self, grids: Sequence[Grid], lateral_m: float = DEFAULT_LATERAL_M) -> None:
        if not grids:
            raise ValueError("Terrain needs at least one grid")
        if not (math.isfinite(lateral_m) and lateral_m >= 0):
            raise ValueError(f"lateral_m must be ≥ 0, got {lateral_m}")
        self.grids = tuple(mosaic(list(grids)))
        self.lateral_m = lateral_m

    @classmethod
    def from_files(
        cls,
        paths: Sequence[str | Path],
        *,
        accuracy_m: float | None = None,
        lateral_m: float = DEFAULT_LATERAL_M,
    ) -> Terrain:
        """Read DEM files: SRTM ``.hgt`` tiles and GeoTIFFs (``.tif``/``.tiff``, any CRS).

        Parameters
        ----------
        paths
            The files; neighbouring tiles are joined.
        accuracy_m
            The DEMs' vertical accuracy, metres, where a GeoTIFF does not state it.
        lateral_m
            As :class:`Terrain` has it.

        Raises
        ------
        MissionFileError
            A file is missing, of an unknown kind, or unreadable.
        """
        grids: list[Grid] = []
        for p in map(Path, paths):
            if not p.is_file():
                raise MissionFileError(p, "file", "no such file", "give a DEM file (.tif, .hgt)")
            suffix = p.suffix.lower()
            if suffix == ".hgt":
                grids.append(read_hgt(p))
            elif suffix in (".tif", ".tiff", ".gtiff"):
                grids.append(read_geotiff(p, accuracy_m))
            else:
                raise MissionFileError(
                    p, "file", f"'{suffix}' is no DEM this reads", "give a GeoTIFF or an SRTM .hgt"
                )
        if not grids:
            raise MissionFileError("--terrain", "files", "no DEM given", "name one or more files")
        return cls(grids, lateral_m)

    def heights_at(self, lat: NDArray[np.float64], lon: NDArray[np.float64]) -> NDArray[np.float64]:
        """The DEM's surface (bilinear) at points, metres AMSL; NaN off every grid.

        Where grids overlap, the highest is taken.
        """
        lat = np.asarray(lat, dtype=np.float64)
        lon = np.asarray(lon, dtype=np.float64)
        out = np.full(lat.shape, np.nan)
        for g in self.grids:
            col, row = g.from_geo(lat.ravel(), lon.ravel())
            out = np.fmax(out, g.bilinear(col, row).reshape(lat.shape))
        return out

    def height_at(self, lat: float, lon: float) -> float:
        """The DEM's surface at one point, metres AMSL.

        Raises
        ------
        MissionError
            The point lies off the DEM (or over a void).
        """
        h = float(self.heights_at(np.array([lat]), np.array([lon]))[0])
        if not math.isfinite(h):
            raise MissionError(
                f"({lat:.7f}, {lon:.7f})", "lies off the DEM", "give a DEM that covers it"
            )
        return h

    def bounds(self, a: LatLon, b: LatLon) -> GroundBounds:
        """Upper and lower bounds on the ground under the leg ``a`` → ``b``, chord by chord.

        Parameters
        ----------
        a, b
            The leg's ends ``(lat, lon)``, degrees.

        Returns
        -------
        GroundBounds
            Per chord: the highest and the lowest post of every cell the chord, widened by
            :attr:`lateral_m`, touches, ± the grid's margin; the max (min) over grids that
            cover the chord whole.
        """
        lat = np.array([a[0], b[0]])
        lon = np.array([a[1], b[1]])
        mid = (a[0] + b[0]) / 2
        length = distance_m(a, b)
        n = 1
        for g in self.grids:
            col, row = g.from_geo(lat, lon)
            span = float(np.hypot(col[1] - col[0], row[1] - row[0]))
            n = max(n, math.ceil(span * CHORDS_PER_POST))
        n = min(n, MAX_CHORDS)
        t = np.linspace(0.0, 1.0, n + 1)
        upper = np.full(n, np.nan)
        lower = np.full(n, np.nan)
        for g in self.grids:
            col, row = g.from_geo(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
            dc, dr = g.post_spacing_m(mid)
            slack = 0.0 if g.crs is None else 0.01  # chords of a curve in a projected CRS
            hi, lo = _chord_bounds(
                g.heights, col, row, self.lateral_m / dc + slack, self.lateral_m / dr + slack
            )
            hi, lo = hi + g.margin_m, lo - g.margin_m
            upper = np.where(np.isnan(upper), hi, np.fmax(upper, hi))
            lower = np.where(np.isnan(lower), lo, np.fmin(lower, lo))
        return GroundBounds(t, upper, lower, length)

    def describe(self) -> list[str]:
        """One line per grid: file, size, datum (stated, assumed or converted) and margin."""
        out = []
        for g in self.grids:
            rows, cols = g.heights.shape
            datum = "heights above EGM96" + ("" if g.datum_stated else " (assumed)")
            if g.datum != "EGM96":
                datum = f"heights above the {g.datum}, converted to EGM96"
            acc = f"accuracy {g.accuracy_m:g} m" + ("" if g.accuracy_stated else " (assumed)")
            crs = "WGS84 lat/lon" if g.crs is None else "projected CRS"
            out.append(
                f"{g.source}: {cols}×{rows} posts, {crs}, {datum}, {acc}, margin ±{g.margin_m:g} m"
            )
        return out


def _chord_bounds(
    h: NDArray[np.float64],
    col: NDArray[np.float64],
    row: NDArray[np.float64],
    rc: float,
    rr: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Max and min post over the cells each chord's box, widened by ``rc``/``rr`` posts, meets.

    A chord between fractional post indices meets the cells whose closure meets its bounding
    box; their posts are the columns ``floor(c_min − rc) … ceil(c_max + rc)`` (and so for rows).
    NaN where one of those posts is off the grid or void.
    """
    rows, cols = h.shape
    c_lo = np.floor(np.minimum(col[:-1], col[1:]) - rc).astype(np.int64)
    c_hi = np.ceil(np.maximum(col[:-1], col[1:]) + rc).astype(np.int64)
    r_lo = np.floor(np.minimum(row[:-1], row[1:]) - rr).astype(np.int64)
    r_hi = np.ceil(np.maximum(row[:-1], row[1:]) + rr).astype(np.int64)
    inside = (c_lo >= 0) & (c_hi <= cols - 1) & (r_lo >= 0) & (r_hi <= rows - 1)
    hi = np.full(len(c_lo), -np.inf)
    lo = np.full(len(c_lo), np.inf)
    width = int((c_hi - c_lo).max(initial=0)) + 1
    height = int((r_hi - r_lo).max(initial=0)) + 1
    for dc in range(width):
        cc = c_lo + dc
        use_c = cc <= c_hi
        for dr in range(height):
            rr_ = r_lo + dr
            use = use_c & (rr_ <= r_hi)
            v = h[np.clip(rr_, 0, rows - 1), np.clip(cc, 0, cols - 1)]
            hi = np.where(use, np.maximum(hi, v), hi)  # NaN (a void) propagates
            lo = np.where(use, np.minimum(lo, v), lo)
    bad = ~inside | np.isnan(hi) | np.isnan(lo)
    return np.where(bad, np.nan, hi), np.where(bad, np.nan, lo)
