"""DEM readers against files made by hand (.hgt) and by rasterio (GeoTIFF), and the EGM96 geoid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uav_planner.errors import MissionError, MissionFileError
from uav_planner.terrain import Terrain
from uav_planner.terrain.dem import HGT_VOID, SRTM_ACCURACY_M, read_hgt
from uav_planner.terrain.geoid import GRID_ERROR_M, undulation_m

# NGA's test values for its EGM96 interpolation program (the 15′ grid WW15MGH.GRD), metres:
# (lat, lon east, N).
NGA_EGM96 = [
    (38.6281550, 269.7791550, -31.628),
    (-14.6212170, 305.0211140, -2.969),
    (46.8743190, 102.4487290, -43.575),
    (-23.6174460, 133.8747120, 15.871),
    (38.6254730, 359.9995000, 50.066),
    (-0.4667440, 0.0023000, 17.329),
]


@pytest.mark.parametrize("lat, lon, n", NGA_EGM96)
def test_the_geoid_matches_published_egm96_values(lat: float, lon: float, n: float) -> None:
    assert float(undulation_m(lat, lon)) == pytest.approx(n, abs=0.1)


def test_the_geoid_wraps_longitude_and_spans_the_globe() -> None:
    assert float(undulation_m(10.0, 190.0)) == pytest.approx(float(undulation_m(10.0, -170.0)))
    n = undulation_m(np.linspace(-90, 90, 181)[:, None], np.linspace(-180, 180, 361)[None, :])
    assert n.shape == (181, 361)
    assert -107.5 < float(n.min()) < -100 and 80 < float(n.max()) < 86.5  # EGM96's range


def _hgt(folder: Path, name: str, n: int, fill: np.ndarray | None = None) -> Path:
    heights = np.zeros((n, n), dtype=">i2") if fill is None else fill.astype(">i2")
    path = folder / name
    heights.tofile(path)
    return path


def test_an_hgt_tile_written_by_hand_reads_post_for_post(tmp_path: Path) -> None:
    n = 1201
    rows, cols = np.indices((n, n))
    h = (rows + 2 * cols).astype(np.int32) % 3000  # a plane, north-west post (0, 0)
    h[600, 700] = HGT_VOID
    grid = read_hgt(_hgt(tmp_path, "S12W077.hgt", n, h))
    assert grid.accuracy_m == SRTM_ACCURACY_M and grid.datum == "EGM96"
    t = Terrain([grid], lateral_m=0.0)
    # Post (col 100, row 50) is at latitude -11 - 50/1200, longitude -77 + 100/1200.
    assert t.height_at(-11 - 50 / 1200, -77 + 100 / 1200) == pytest.approx(250.0, abs=1e-6)
    # Between posts the surface is bilinear: the plane exactly.
    assert t.height_at(-11 - 50.5 / 1200, -77 + 100.25 / 1200) == pytest.approx(251.0, abs=1e-6)
    with pytest.raises(MissionError, match="off the DEM"):
        t.height_at(-11 - 600 / 1200, -77 + 700 / 1200)  # the void
    void_lon = -77 + 700 / 1200
    assert not t.bounds((-11.49, void_lon), (-11.51, void_lon)).covered.all()
    assert t.bounds((-11.49, void_lon + 0.01), (-11.51, void_lon + 0.01)).covered.all()


def test_one_arc_second_tiles_and_bad_files(tmp_path: Path) -> None:
    grid = read_hgt(_hgt(tmp_path, "N00E000.hgt", 3601))
    assert grid.heights.shape == (3601, 3601) and grid.transform[0] == pytest.approx(1 / 3600)
    (tmp_path / "N01E000.hgt").write_bytes(b"\0" * 100)
    with pytest.raises(MissionFileError, match="100 bytes is no SRTM tile"):
        read_hgt(tmp_path / "N01E000.hgt")
    (tmp_path / "tile.hgt").write_bytes(b"\0" * 100)
    with pytest.raises(MissionFileError, match="named for its south-west corner"):
        read_hgt(tmp_path / "tile.hgt")
    with pytest.raises(MissionFileError, match="no such file"):
        Terrain.from_files([tmp_path / "none.hgt"])
    (tmp_path / "dem.xyz").write_text("1 2 3")
    with pytest.raises(MissionFileError, match="no DEM this reads"):
        Terrain.from_files([tmp_path / "dem.xyz"])


def test_neighbouring_tiles_join_so_a_leg_across_their_edge_is_covered(tmp_path: Path) -> None:
    n = 1201
    west = _hgt(tmp_path, "N47E008.hgt", n, np.full((n, n), 400))
    east = _hgt(tmp_path, "N47E009.hgt", n, np.full((n, n), 600))
    t = Terrain.from_files([west, east], lateral_m=0.0)
    assert len(t.grids) == 1 and t.grids[0].heights.shape == (n, 2 * n - 1)
    g = t.bounds((47.5, 8.9), (47.5, 9.1))
    assert g.covered.all()
    assert float(np.max(g.upper)) == 600 + SRTM_ACCURACY_M  # the shared edge keeps the higher


rasterio = pytest.importorskip("rasterio")


def _origin(west: float, north: float, dx: float, dy: float) -> object:
    """The affine transform of a north-up raster (rasterio's ``from_origin`` without its warning)."""
    return rasterio.Affine(dx, 0.0, west, 0.0, -dy, north)


def _tif(path: Path, data: np.ndarray, crs: str, transform: object, **tags: str) -> Path:
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=data.shape[0],
        width=data.shape[1],
        count=1,
        dtype="float32",
        crs=crs,
        transform=transform,
        nodata=-9999.0,
    ) as f:
        f.write(data.astype(np.float32), 1)
        if tags:
            f.update_tags(**tags)
    return path


def test_a_geotiff_in_lat_lon_reads_pixel_centres(tmp_path: Path) -> None:
    data = np.arange(100, dtype=np.float64).reshape(10, 10) * 10
    data[5, 5] = -9999.0
    path = _tif(
        tmp_path / "dem.tif",
        data,
        "EPSG:4326",
        _origin(8.0, 47.01, 0.001, 0.001),
        VERTICAL_ACCURACY_M="2.5",
    )
    t = Terrain.from_files([path], lateral_m=0.0)
    g = t.grids[0]
    assert g.crs is None and g.accuracy_m == 2.5 and g.accuracy_stated
    # Pixel (row 2, col 3) has its centre at (47.01 - 0.0025, 8.0035).
    assert t.height_at(47.0075, 8.0035) == pytest.approx(230.0)
    with pytest.raises(MissionError):
        t.height_at(47.01 - 0.0055, 8.0055)  # nodata
    assert "accuracy 2.5 m" in t.describe()[0]
    assumed = Terrain.from_files(
        [_tif(tmp_path / "b.tif", data, "EPSG:4326", _origin(8.0, 47.01, 0.001, 0.001))]
    )
    assert "(assumed)" in assumed.describe()[0]


def test_a_projected_geotiff_is_read_in_its_own_crs(tmp_path: Path) -> None:
    from rasterio.warp import transform

    # UTM 32N around Zurich, 30 m pixels; heights a plane in easting and northing.
    x0, y0 = 460_000.0, 5_260_000.0
    rows, cols = np.indices((200, 200))
    east = x0 + (cols + 0.5) * 30.0
    north = y0 - (rows + 0.5) * 30.0
    data = 400.0 + 0.01 * (east - x0) + 0.02 * (y0 - north)
    path = _tif(tmp_path / "dem.tif", data, "EPSG:32632", _origin(x0, y0, 30.0, 30.0))
    t = Terrain.from_files([path], lateral_m=0.0)
    assert t.grids[0].crs is not None
    lon, lat = transform("EPSG:32632", "EPSG:4326", [x0 + 3000.0], [y0 - 2000.0])
    assert t.height_at(lat[0], lon[0]) == pytest.approx(400.0 + 30.0 + 40.0, abs=1e-3)
    lon2, lat2 = transform("EPSG:32632", "EPSG:4326", [x0 + 4000.0], [y0 - 2000.0])
    g = t.bounds((lat[0], lon[0]), (lat2[0], lon2[0]))
    assert g.covered.all()
    assert float(np.max(g.upper)) >= 400.0 + 40.0 + 40.0 - 1e-3  # the plane's highest end


def test_ellipsoid_heights_are_converted_to_egm96(tmp_path: Path) -> None:
    lat, lon = 47.005, 8.005
    n = float(undulation_m(lat, lon))
    data = np.full((10, 10), 500.0 + n)
    path = _tif(tmp_path / "dem.tif", data, "EPSG:4979", _origin(8.0, 47.01, 0.001, 0.001))
    t = Terrain.from_files([path], lateral_m=0.0)
    assert t.grids[0].datum == "WGS84 ellipsoid"
    assert t.height_at(lat, lon) == pytest.approx(500.0, abs=0.01)
    assert t.grids[0].margin_m == pytest.approx(t.grids[0].accuracy_m + GRID_ERROR_M)
    assert "converted to EGM96" in t.describe()[0]


def test_planning_and_hgt_tiles_need_no_rasterio(tmp_path: Path) -> None:
    import subprocess
    import sys

    tile = _hgt(tmp_path, "N47E008.hgt", 1201, np.full((1201, 1201), 420))
    code = (
        "import sys, uav_planner as up\n"
        f"t = up.Terrain.from_files([{str(tile)!r}])\n"
        "assert t.height_at(47.5, 8.5) == 420\n"
        "assert 'rasterio' not in sys.modules, 'rasterio imported'\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr


def test_a_compound_crs_names_its_egm96_heights(tmp_path: Path) -> None:
    data = np.full((10, 10), 250.0)
    path = _tif(tmp_path / "dem.tif", data, "EPSG:4326+5773", _origin(8.0, 47.01, 0.001, 0.001))
    t = Terrain.from_files([path], lateral_m=0.0)
    g = t.grids[0]
    assert g.crs is None and g.datum == "EGM96" and g.datum_stated
    assert t.height_at(47.005, 8.005) == pytest.approx(250.0)
    assert "(assumed)" not in t.describe()[0].split("accuracy")[0]
