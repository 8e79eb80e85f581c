"""Elevation grids read from the user's files: SRTM ``.hgt`` tiles and GeoTIFF DEMs.

A :class:`Grid` is a lattice of *posts* (heights at points) with an affine map from post index
``(col, row)`` to the grid's coordinates. The surface between posts is their bilinear
interpolation, so that over any cell it lies between the lowest and the highest of its four
posts: the bound :mod:`uav_planner.terrain.model` takes along a leg. A GeoTIFF pixel is a post at
its centre (what GDAL makes of ``AREA_OR_POINT`` either way); an ``.hgt`` post is at its node,
the tile's edges on whole degrees.

Heights are kept above mean sea level (EGM96): a DEM whose heights are above the WGS84 ellipsoid
is converted on reading with :func:`uav_planner.terrain.geoid.undulation_m`, and that conversion's
error joins the grid's margin.

SRTM tiles need numpy only; GeoTIFFs need rasterio (the ``terrain`` extra), imported on first use.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MissionFileError
from .geoid import GRID_ERROR_M, undulation_m

SRTM_ACCURACY_M = 16.0
"""SRTM's stated absolute vertical accuracy, metres (90 % linear error, Farr et al. 2007,
"The Shuttle Radar Topography Mission", Rev. Geophys. 45): the margin of an ``.hgt`` tile."""

DEFAULT_ACCURACY_M = SRTM_ACCURACY_M
"""The margin of a GeoTIFF that states no accuracy (tag ``VERTICAL_ACCURACY_M``), metres: SRTM's,
the data most free DEMs come from; the report says it was assumed."""

HGT_VOID = -32768
"""An ``.hgt`` post without data."""

_HGT_NAME = re.compile(r"^([NS])(\d{2})([EW])(\d{3})", re.IGNORECASE)
_HGT_SIZES = {1201 * 1201 * 2: 1201, 3601 * 3601 * 2: 3601}

Affine6 = tuple[float, float, float, float, float, float]
"""``(a, b, c, d, e, f)``: ``x = a·col + b·row + c``, ``y = d·col + e·row + f``."""


@dataclass(frozen=True, eq=False)
class Grid:
    """One elevation grid, heights above mean sea level (EGM96).

    Attributes
    ----------
    heights
        ``(rows, cols)`` post heights, metres AMSL; NaN where the file has no data.
    transform
        Post index ``(col, row)`` → grid coordinates (:data:`Affine6`).
    crs
        The grid's coordinate system as WKT or an authority string; ``None`` is WGS84
        longitude/latitude in degrees (``x`` longitude, ``y`` latitude).
    source
        The file, for messages.
    accuracy_m
        The DEM's vertical accuracy, metres (stated or assumed, see :attr:`accuracy_stated`).
    accuracy_stated
        Whether the file stated :attr:`accuracy_m`.
    datum
        What the file's heights were above: ``"EGM96"`` or ``"WGS84 ellipsoid"`` (converted).
    datum_stated
        Whether the file named its vertical datum (else EGM96 was assumed).
    unit_m
        Metres per unit of a projected CRS (a US survey foot is 0.3048006 m).
    """

    heights: NDArray[np.float64]
    transform: Affine6
    crs: str | None
    source: str
    accuracy_m: float
    accuracy_stated: bool = True
    datum: str = "EGM96"
    datum_stated: bool = True
    unit_m: float = 1.0

    @property
    def margin_m(self) -> float:
        """Vertical margin added above and below the surface, metres: accuracy + conversion."""
        return self.accuracy_m + (GRID_ERROR_M if self.datum != "EGM96" else 0.0)

    def to_index(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Grid coordinates to fractional post indices ``(col, row)``."""
        a, b, c, d, e, f = self.transform
        det = a * e - b * d
        dx, dy = x - c, y - f
        return (e * dx - b * dy) / det, (a * dy - d * dx) / det

    def from_geo(
        self, lat: NDArray[np.float64], lon: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Latitudes and longitudes (degrees) to fractional post indices ``(col, row)``."""
        if self.crs is None:
            return self.to_index(lon, lat)
        from rasterio.warp import transform  # the terrain extra; only projected grids need it

        xs, ys = transform("EPSG:4326", self.crs, lon.tolist(), lat.tolist())
        return self.to_index(np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64))

    def post_spacing_m(self, lat: float) -> tuple[float, float]:
        """Distance between neighbouring posts along columns and rows, metres, near ``lat``."""
        a, b, _, d, e, _ = self.transform
        if self.crs is None:
            east = 111_320.0 * math.cos(math.radians(lat))
            return math.hypot(a * east, d * 111_320.0), math.hypot(b * east, e * 111_320.0)
        return math.hypot(a, d) * self.unit_m, math.hypot(b, e) * self.unit_m

    def bilinear(self, col: NDArray[np.float64], row: NDArray[np.float64]) -> NDArray[np.float64]:
        """The surface at fractional post indices, metres AMSL; NaN outside or over a void."""
        rows, cols = self.heights.shape
        inside = (col >= 0) & (col <= cols - 1) & (row >= 0) & (row <= rows - 1)
        c = np.where(inside, col, 0.0)
        r = np.where(inside, row, 0.0)
        c0 = np.clip(np.floor(c).astype(np.intp), 0, max(cols - 2, 0))
        r0 = np.clip(np.floor(r).astype(np.intp), 0, max(rows - 2, 0))
        c1, r1 = np.minimum(c0 + 1, cols - 1), np.minimum(r0 + 1, rows - 1)
        fc, fr = c - c0, r - r0
        h = self.heights
        out = (h[r0, c0] * (1 - fc) + h[r0, c1] * fc) * (1 - fr) + (
            h[r1, c0] * (1 - fc) + h[r1, c1] * fc
        ) * fr
        return np.where(inside, out, np.nan)


def read_hgt(path: str | Path) -> Grid:
    """Read an SRTM ``.hgt`` tile (1″: 3601², 3″: 1201² big-endian int16 posts).

    Parameters
    ----------
    path
        A file named for its south-west corner, e.g. ``N47E008.hgt``.

    Returns
    -------
    Grid
        Heights above EGM96 (SRTM's datum), voids (−32768) as NaN, margin
        :data:`SRTM_ACCURACY_M`.

    Raises
    ------
    MissionFileError
        The name gives no corner or the size is neither tile size.
    """
    p = Path(path)
    m = _HGT_NAME.match(p.name)
    if m is None:
        raise MissionFileError(
            p,
            "name",
            "an .hgt tile is named for its south-west corner",
            "rename it, e.g. N47E008.hgt",
        )
    lat0 = int(m.group(2)) * (1 if m.group(1).upper() == "N" else -1)
    lon0 = int(m.group(4)) * (1 if m.group(3).upper() == "E" else -1)
    size = p.stat().st_size
    n = _HGT_SIZES.get(size)
    if n is None:
        raise MissionFileError(
            p,
            "size",
            f"{size} bytes is no SRTM tile (1201² or 3601² int16 posts: 2884802 or 25934402 bytes)",
            "give an unpacked 1″ or 3″ SRTM .hgt file",
        )
    raw = np.fromfile(p, dtype=">i2").reshape(n, n)
    heights = np.where(raw == HGT_VOID, np.nan, raw.astype(np.float64))
    step = 1.0 / (n - 1)
    return Grid(
        heights,
        (step, 0.0, float(lon0), 0.0, -step, float(lat0 + 1)),
        None,
        str(p),
        SRTM_ACCURACY_M,
    )


def read_geotiff(path: str | Path, accuracy_m: float | None = None) -> Grid:
    """Read band 1 of a GeoTIFF DEM in any coordinate system, through rasterio.

    Parameters
    ----------
    path
        The file.
    accuracy_m
        Its vertical accuracy, metres; default the ``VERTICAL_ACCURACY_M`` tag, else
        :data:`DEFAULT_ACCURACY_M` (reported as assumed).

    Returns
    -------
    Grid
        Heights above EGM96; heights the file's vertical CRS puts above the WGS84 ellipsoid
        (a 3D geographic CRS such as EPSG:4979, or a vertical datum named ellipsoidal) are
        converted. A file naming no vertical datum is taken as EGM96 and said so.

    Raises
    ------
    MissionFileError
        rasterio is not installed, or it cannot read the file.
    """
    try:
        import rasterio
    except ImportError:
        raise MissionFileError(
            path,
            "GeoTIFF",
            "reading GeoTIFF DEMs needs rasterio",
            "pip install 'uav-planner[terrain]'",
        ) from None
    try:
        with rasterio.open(path) as src:
            band = src.read(1, masked=True).astype(np.float64)
            tags = src.tags()
            t = src.transform
            crs = src.crs
    except rasterio.errors.RasterioError as e:
        raise MissionFileError(
            path, "GeoTIFF", str(e).split("\n")[0], "give a GeoTIFF DEM"
        ) from None
    if crs is None:
        raise MissionFileError(path, "GeoTIFF", "it has no coordinate system", "georeference it")
    heights = np.ma.filled(band, np.nan)
    # Post (col, row) is the centre of pixel (col, row): x = a(col + ½) + b(row + ½) + c.
    transform: Affine6 = (t.a, t.b, t.c + (t.a + t.b) / 2, t.d, t.e, t.f + (t.d + t.e) / 2)
    wkt = crs.to_wkt()
    epsg = crs.to_epsg()
    # Any geographic CRS is read as WGS84 lat/lon: ETRS89's and NAD83's datums lie within 2 m
    # of WGS84's, inside the lateral margin (and a compound CRS names its vertical part apart).
    geographic = bool(crs.is_geographic)
    unit_m = 1.0 if geographic else float(crs.linear_units_factor[1])
    lower = wkt.lower()
    at = max(lower.find("vertcrs"), lower.find("vert_cs"))
    vertical = lower[at:] if at >= 0 else ""
    ellipsoid = epsg == 4979 or "ellipsoid" in vertical
    named = epsg == 4979 or bool(vertical)
    stated = tags.get("VERTICAL_ACCURACY_M")
    acc = accuracy_m if accuracy_m is not None else float(stated or DEFAULT_ACCURACY_M)
    grid = Grid(
        heights,
        transform,
        None if geographic else wkt,
        str(path),
        acc,
        accuracy_m is not None or stated is not None,
        "WGS84 ellipsoid" if ellipsoid else "EGM96",
        named,
        unit_m,
    )
    if ellipsoid:
        rows, cols = np.indices(heights.shape, dtype=np.float64)
        lat, lon = post_geo(grid, cols.ravel(), rows.ravel())
        heights = heights - undulation_m(lat, lon).reshape(heights.shape)
        grid = replace(grid, heights=heights)
    return grid


def post_geo(
    grid: Grid, col: NDArray[np.float64], row: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Post indices to ``(lat, lon)``, degrees."""
    a, b, c, d, e, f = grid.transform
    x, y = a * col + b * row + c, d * col + e * row + f
    if grid.crs is None:
        return y, x
    from rasterio.warp import transform

    lon, lat = transform(grid.crs, "EPSG:4326", x.tolist(), y.tolist())
    return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)


def mosaic(grids: list[Grid]) -> list[Grid]:
    """Join grids on one lattice (same CRS and post spacing, posts aligned) into one each.

    Neighbouring SRTM tiles share their edge posts: joined, a leg crossing from one to the
    other is covered all along. Where posts overlap the higher height is kept.
    """
    out: list[Grid] = []
    groups: dict[tuple[object, ...], list[Grid]] = {}
    for g in grids:
        a, b, _, d, e, _ = g.transform
        if b or d:
            out.append(g)
            continue
        key = (g.crs, round(a, 12), round(e, 12), g.datum)
        groups.setdefault(key, []).append(g)
    for group in groups.values():
        out.extend(_join(group))
    return out


def _join(group: list[Grid]) -> list[Grid]:
    first = group[0]
    a, _, c0, _, e, f0 = first.transform
    offsets = []
    for g in group:
        col = (g.transform[2] - c0) / a
        row = (g.transform[5] - f0) / e
        if abs(col - round(col)) > 1e-6 or abs(row - round(row)) > 1e-6:
            return group  # not one lattice: kept apart
        offsets.append((round(col), round(row)))
    if len(group) == 1:
        return group
    c_min = min(o[0] for o in offsets)
    r_min = min(o[1] for o in offsets)
    cols = max(o[0] + g.heights.shape[1] for o, g in zip(offsets, group, strict=True)) - c_min
    rows = max(o[1] + g.heights.shape[0] for o, g in zip(offsets, group, strict=True)) - r_min
    heights = np.full((rows, cols), np.nan)
    for (oc, orow), g in zip(offsets, group, strict=True):
        r, c = orow - r_min, oc - c_min
        h, w = g.heights.shape
        heights[r : r + h, c : c + w] = np.fmax(heights[r : r + h, c : c + w], g.heights)
    transform: Affine6 = (a, 0.0, c0 + c_min * a, 0.0, e, f0 + r_min * e)
    return [
        Grid(
            heights,
            transform,
            first.crs,
            " + ".join(g.source for g in group),
            max(g.accuracy_m for g in group),
            all(g.accuracy_stated for g in group),
            first.datum,
            all(g.datum_stated for g in group),
            first.unit_m,
        )
    ]
