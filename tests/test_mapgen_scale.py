"""The scale generators: seeded, valid, connected cities and regions with touching zones."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from uav_planner.bench import mapgen, scale
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.io.atomic import write_text

SEED = scale.SCALE_SEED_BASE + 123


@pytest.fixture(scope="module")
def region_20() -> dict[str, Any]:
    return scale.region(20, SEED)


def _polygons(doc: dict[str, Any]) -> tuple[Polygon, list[Polygon]]:
    return Polygon(doc["fence"]), [Polygon(z) for z in doc["no_fly"]]


def _check_valid(doc: dict[str, Any]) -> None:
    """Every polygon valid, the workspace builds, takes the endpoints and connects them."""
    fence, zones = _polygons(doc)
    assert doc["frame"] == "local" and fence.is_valid
    assert all(z.is_valid and z.area > 1.0 for z in zones)
    assert all(z.intersects(fence) for z in zones)
    ws = Workspace.from_local(fence, zones, clearance_m=doc["clearance_m"])
    ws.query(doc["start"], doc["goal"])
    part = next(g for g in getattr(ws.free, "geoms", [ws.free]) if g.covers(Point(doc["start"])))
    assert part.covers(Point(doc["goal"]))


def _pairs(zones: list[Polygon]) -> list[tuple[Polygon, Polygon]]:
    tree = shapely.STRtree(zones)
    left, right = tree.query(zones, predicate="intersects")
    return [(zones[i], zones[j]) for i, j in zip(left, right, strict=True) if i < j]


def test_scale_seeds_apart_from_training_and_bench() -> None:
    entries = scale.scale_set()
    seeds = [e.seed for e in entries]
    assert len(set(seeds)) == len(seeds)
    assert min(seeds) >= scale.SCALE_SEED_BASE > mapgen.BENCH_SEED_BASE + 1000
    assert [e.size for e in entries if e.kind == "city"] == [4, 8, 16, 32, 64]
    assert [e.size for e in entries if e.kind == "region"] == [20, 50]


def test_city_is_seeded() -> None:
    assert scale.city(4, SEED) == scale.city(4, SEED)
    assert scale.city(4, SEED)["no_fly"] != scale.city(4, SEED + 1)["no_fly"]


@pytest.mark.parametrize("k", [4, 8, 16])
def test_city_is_valid(k: int) -> None:
    doc = scale.city(k, SEED)
    _check_valid(doc)
    side = k * scale.BLOCK_PITCH_M
    fence, zones = _polygons(doc)
    assert fence.bounds == (0, 0, side, side)
    assert doc["clearance_m"] == scale.CITY_CLEARANCE_M
    # Opposite corners, in the streets; every building inside the fence, off the fence streets.
    assert doc["start"] == [3.0, 3.0] and doc["goal"] == [side - 3, side - 3]
    assert all(fence.buffer(-scale.STREET_M / 2 + 1e-6).covers(z) for z in zones)


def test_city_has_courtyards_avenues_and_parks() -> None:
    rng = np.random.default_rng(SEED)
    zones = scale.city_zones(rng, 16)
    touching = [(a, b) for a, b in _pairs(zones) if a.touches(b)]
    assert touching, "no courtyard ring of touching buildings"
    assert not any(a.overlaps(b) for a, b in _pairs(zones))
    lo, hi = scale._lot_edges(scale._street_widths(np.random.default_rng(SEED), 16))
    streets = lo[1:] - hi[:-1]
    assert streets.min() >= scale.STREET_M - 1e-9
    assert streets.max() >= 2 * scale.STREET_M - 1e-9
    # Parks: some blocks hold no building at all.
    centres = shapely.points(
        [
            ((i + 0.5) * scale.BLOCK_PITCH_M, (j + 0.5) * scale.BLOCK_PITCH_M)
            for i in range(16)
            for j in range(16)
        ]
    )
    blocks = shapely.buffer(centres, 20.0, cap_style="square")
    tree = shapely.STRtree(zones)
    empty = sum(1 for b in blocks if len(tree.query(b, predicate="intersects")) == 0)
    assert empty >= round(scale.PARK_SHARE * 256)


@pytest.mark.parametrize(("k", "low", "high"), [(16, 200, 320), (64, 3600, 4400)])
def test_city_counts_near_targets(k: int, low: int, high: int) -> None:
    zones = scale.city_zones(np.random.default_rng(SEED), k)
    vertices = sum(len(z.exterior.coords) - 1 for z in zones)
    assert low <= len(zones) <= high
    assert 4.8 <= vertices / len(zones) <= 6.2  # ~22 000 vertices for ~4 000 buildings


def test_region_is_seeded(region_20: dict[str, Any]) -> None:
    assert scale.region(20, SEED) == region_20
    one, again, other = (
        scale.region_zones(np.random.default_rng([s, 0]), 20_000.0) for s in (SEED, SEED, SEED + 1)
    )
    assert [z.wkb for z in one] == [z.wkb for z in again]
    assert [z.wkb for z in one[:5]] != [z.wkb for z in other[:5]]


def test_region_is_valid(region_20: dict[str, Any]) -> None:
    _check_valid(region_20)
    fence, zones = _polygons(region_20)
    assert fence.bounds == (0, 0, 20_000, 20_000)
    assert 150 <= len(zones) <= 400
    assert np.hypot(*np.subtract(region_20["goal"], region_20["start"])) > 0.6 * 20_000 * 2**0.5
    sizes = [len(z.exterior.coords) - 1 for z in zones]
    rings = [np.asarray(z.exterior.coords)[:-1] for z in zones]
    dist = [np.hypot(*(r - r.mean(axis=0)).T) for r in rings if len(r) == 32]
    radii = [d.mean() for d in dist if d.std() < 1e-3 * d.mean()]  # the circles
    assert radii and min(radii) >= 950 and max(radii) <= 10_000
    assert max(sizes) <= 500 and sum(50 <= n <= 500 for n in sizes) > 0.5 * len(zones)


def test_region_has_overlapping_touching_and_close_zones(region_20: dict[str, Any]) -> None:
    _, zones = _polygons(region_20)
    pairs = _pairs(zones)
    assert any(a.intersection(b).area > 1.0 for a, b in pairs), "no overlapping zones"
    assert any(a.touches(b) for a, b in pairs), "no touching zones"
    tree = shapely.STRtree(zones)
    left, right = tree.query(zones, predicate="dwithin", distance=250.0)
    gaps = [zones[i].distance(zones[j]) for i, j in zip(left, right, strict=True) if i < j]
    assert any(20.0 < g < 250.0 for g in gaps), "no narrow passage"


def test_region_loads_as_a_mission(region_20: dict[str, Any], tmp_path: Path) -> None:
    path = tmp_path / "region.json"
    write_text(path, json.dumps(region_20))
    mission = load_mission(path)
    assert mission.category == "region" and mission.local_frame
    assert len(mission.no_fly) == len(region_20["no_fly"])
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    assert np.allclose(q.start, region_20["start"], atol=1e-3)


def test_write_scale_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    small = [scale.ScaleMap("city_4", "city", 4.0, SEED), scale.ScaleMap("c8", "city", 8, SEED)]
    monkeypatch.setattr(scale, "scale_set", lambda: small)
    paths = scale.write_scale_set(tmp_path / "maps")
    assert [p.name for p in paths] == ["city_4.json", "c8.json"]
    for path, entry in zip(paths, small, strict=True):
        mission = load_mission(path)
        assert mission.name == entry.name and mission.category == "city"
        assert json.loads(path.read_text())["seed"] == entry.seed


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="2 blocks"):
        scale.city(1, SEED)
    with pytest.raises(ValueError, match="20–50 km"):
        scale.region(10, SEED)
    with pytest.raises(ValueError, match="kind"):
        scale.generate_scale_map(scale.ScaleMap("x", "forest", 1, SEED))


def test_pairwise_lots_do_not_overlap() -> None:
    for axis_seed in range(5):
        lo, hi = scale._lot_edges(scale._street_widths(np.random.default_rng(axis_seed), 12))
        assert (lo[1:] > hi[:-1]).all() and lo[0] > 0 and hi[-1] < 12 * scale.BLOCK_PITCH_M
        assert (hi - lo).min() >= 24.0
