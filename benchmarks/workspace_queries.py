"""The environment apart from the query: one workspace for many queries, and incremental zones.

What a workspace built once saves, and what an incremental zone costs against a full rebuild.

    python benchmarks/workspace_queries.py [--queries 100] [--repeats 30] [--accumulate 1000]

1. On the benchmark map with the most vertices: 100 queries planned on one workspace against the
   same 100 queries each planned from its mission (which rebuilds the workspace every time), with
   RRT* at 1000 iterations and the same seeds (the paths are the same).
2. ``add_zone`` + ``remove_zone`` of a small zone against building the workspace anew with that
   zone, on that map and on grids of k × k square buildings (k² zones), to show that the
   incremental cost follows the zone, not the map.
3. ``add_zone`` called ``--accumulate`` times in a row on an empty 20 km square, each zone apart
   from the others (a replanner told of zone after zone): the cost of the call with 1, 100 and
   1000 zones already there.

Medians of one run, side by side in one process.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import shapely

from uav_planner.geometry.workspace import Workspace
from uav_planner.geometry.zones import Zone
from uav_planner.io import load_mission
from uav_planner.planning.planners import Planner

BENCH = Path(__file__).resolve().parents[1] / "missions" / "bench"


def _free_pairs(ws: Workspace, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, ...]]:
    xmin, ymin, xmax, ymax = ws.bounds
    pts: list[np.ndarray] = []
    while len(pts) < 2 * n:
        p = rng.uniform([xmin, ymin], [xmax, ymax])
        if ws.points_free(p[None])[0]:
            pts.append(p)
    return list(zip(pts[::2], pts[1::2], strict=True))


def _ms(times: list[float]) -> str:
    return f"{1000 * statistics.median(times):.2f} ms"


def queries(n: int) -> None:
    """Time ``n`` RRT* queries on one workspace against the same queries planned from the mission.

    Prints the median time per query (ms) both ways, the median workspace build alone and the
    totals (s), and how many of the ``n`` paths are the same both ways.
    """
    path = max(BENCH.glob("*.json"), key=lambda p: len(load_mission(p).no_fly))
    mission = load_mission(path)
    ws = Workspace.from_mission(mission)
    planner = Planner("rrt-star", iterations=1000)
    pairs = _free_pairs(ws, n, np.random.default_rng(0))
    shared, rebuilt, build = [], [], []
    same = 0
    for i, (a, b) in enumerate(pairs):
        t0 = time.perf_counter()
        r1 = planner.plan(ws, start=a, goal=b, rng=np.random.default_rng(i))
        shared.append(time.perf_counter() - t0)
        ll = ws.frame.to_geo(np.stack([a, b]))
        m = replace(mission, home=tuple(ll[0]), goal=tuple(ll[1]))
        t0 = time.perf_counter()
        r2 = planner.plan(m, rng=np.random.default_rng(i))
        rebuilt.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        Workspace.from_mission(m).mission_query(m)
        build.append(time.perf_counter() - t0)
        same += r1.success == r2.success and np.allclose(r1.raw_path, r2.raw_path, atol=1e-6)
    print(
        f"{path.stem} ({len(ws.zones)} zones, {len(ws.planning_edges())} edges): {n} queries; "
        f"per query on one workspace {_ms(shared)}, from the mission (rebuilt) {_ms(rebuilt)} "
        f"(the build alone {_ms(build)}); total {sum(shared):.2f} s vs {sum(rebuilt):.2f} s; "
        f"{same}/{n} identical paths"
    )


def _time_add(ws: Workspace, zone: Zone, repeats: int) -> tuple[list[float], list[float]]:
    add, rebuild = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        zid = ws.add_zone(zone)
        add.append(time.perf_counter() - t0)
        zones = ws.no_fly
        ws.remove_zone(zid)
        t0 = time.perf_counter()
        Workspace.from_local(ws.fence, zones, clearance_m=ws.clearance_m, frame=ws.frame)
        rebuild.append(time.perf_counter() - t0)
    return add, rebuild


def zones(repeats: int) -> None:
    """Time ``add_zone`` + ``remove_zone`` against a full rebuild, ``repeats`` times each.

    First on the benchmark map with the most zones, then as a Markdown table on cities of 10 × 10
    to 80 × 80 buildings; times are medians in ms.
    """
    path = max(BENCH.glob("*.json"), key=lambda p: len(load_mission(p).no_fly))
    ws = Workspace.from_mission(replace(load_mission(path), clearance_m=1.0))
    add, rebuild = _time_add(ws, ((112.0, 112.0), 6.0), repeats)
    print(
        f"{path.stem}: add_zone {_ms(add)} vs full rebuild {_ms(rebuild)} "
        f"({statistics.median(rebuild) / statistics.median(add):.0f}×)"
    )
    print("| buildings | edges | add_zone + remove_zone | full rebuild | ratio |")
    print("|---|---|---|---|---|")
    for k in (10, 20, 40, 80):
        side = 60.0 * k
        blocks = [
            shapely.box(60 * i + 12, 60 * j + 12, 60 * i + 48, 60 * j + 48)
            for i in range(k)
            for j in range(k)
        ]
        city = Workspace.from_local(shapely.box(0, 0, side, side), blocks, clearance_m=2.0)
        # A small zone in a street, beside one building (it joins that building's component).
        c = 60.0 * (k // 2)
        zone = shapely.box(c + 40, c + 20, c + 55, c + 30)
        both, rebuild = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            zid = city.add_zone(zone)
            city.remove_zone(zid)
            both.append(time.perf_counter() - t0)
        _, rebuild = _time_add(city, zone, max(3, repeats // 10))
        print(
            f"| {k * k} | {len(city.planning_edges())} | {_ms(both)} | {_ms(rebuild)} "
            f"| {statistics.median(rebuild) / statistics.median(both):.0f}× |"
        )


def accumulating(n: int) -> None:
    """Time ``n`` calls of ``add_zone`` in a row, each zone apart.

    Prints the medians (ms) of the calls from 10 before to 10 after the 1st, 100th and 1000th
    (as far as ``n`` goes).
    """
    ws = Workspace.from_local(shapely.box(0, 0, 20_000, 20_000), [], clearance_m=2.0)
    ws.remove_zone(ws.add_zone(shapely.box(1, 1, 2, 2)))  # the first call's one-off set-up
    times = []
    for k in range(n):
        i, j = divmod(k, 48)
        zone = shapely.box(400 * i + 50, 400 * j + 50, 400 * i + 80, 400 * j + 80)
        t0 = time.perf_counter()
        ws.add_zone(zone)
        times.append(time.perf_counter() - t0)
    cells = [
        f"{at} zones {_ms(times[max(0, at - 11) : at + 10])}" for at in (1, 100, 1000) if at <= n
    ]
    print(f"add_zone after zone after zone ({n} in all): " + ", ".join(cells))


def main() -> None:
    """Compile the kernels, then run :func:`queries`, :func:`zones` and :func:`accumulating`."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--accumulate", type=int, default=1010)
    ap.add_argument("--only-accumulate", action="store_true", help="run only part 3")
    args = ap.parse_args()
    Planner("rrt-star")  # compile the kernels before timing
    if not args.only_accumulate:
        queries(args.queries)
        zones(args.repeats)
    accumulating(args.accumulate)


if __name__ == "__main__":
    main()
