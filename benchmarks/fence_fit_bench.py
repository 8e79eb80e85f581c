"""Fence fitting on the scale set's cities up to 1 km: does every mission's fence fit, how fast.

    python benchmarks/fence_fit_bench.py [--sizes 4,8,16] [--seeds 3] [--queries 10]
        [--near 150] [--planner shortest]

Cities of 4, 8 and 16 blocks per side (240 m, 480 m, 960 m; :func:`uav_planner.bench.scale.city`),
each with the scale set's seed and ``--seeds - 1`` more. The missions on each city are the
scale bench's: its own query (corner to corner) and ``--queries`` random free pairs
(:func:`~uav_planner.bench.scale.free_pairs`, seed 0), each planned with ``--planner`` on the
prebuilt workspace. Each route's fence is fitted as ``--fence-near-route --near`` does
(:func:`~uav_planner.geometry.fence_fit.fit_fence`, timed) for both personalities' storage (ArduPilot's
bytes, PX4's items: :data:`~uav_planner.autopilots.ARDUPILOT_SITL`, ``PX4_SITL``).

Printed per personality and city size: fitted and refused, how many fits tightened the
distance, the median and worst fitting time on the wall clock and on this process's CPU clock
(what a fit costs when nothing else competes), and the most vertices sent. Every fit is
checked again, and a failure counted as ``bad``: the fence fits the storage, the union of the
polygons sent holds each zone within the distance used, each polygon that is not a zone as it
is keeps the clearance from the route (exactly, with shapely, after rounding to 1e-7°; where it
holds a zone that the route passes nearer, that zone's distance less 3 cm), and the route
passes the upload's safety check against the fence sent. Exit status 1 on any refusal or bad
fit.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from uav_planner.autopilots import storage
from uav_planner.bench.scale import SCALE_SEED_BASE, city, free_pairs, scale_set
from uav_planner.errors import PlanningError
from uav_planner.geometry.fence_fit import FenceFit, fit_fence
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_items, route_track
from uav_planner.geometry.workspace import Workspace
from uav_planner.io.localmap import parse_local_map
from uav_planner.items import RouteStyle, fence_items
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.planning.planners import Planner

EXTRA_SEED_BASE = SCALE_SEED_BASE + 500_000
"""Seeds of the cities beyond the scale set's own, apart from every other seed range."""


def _bad(mission: Mission, items: list[MissionItem], fit: FenceFit, flavour: Flavour) -> str | None:
    """Why ``fit`` is not a fence to send for ``items`` (None: it is)."""
    sent = fit.mission
    if storage(flavour).fence_room(fence_items(sent)) is not None:
        return "does not fit"
    frame = LocalFrame(*mission.frame_origin)
    line = LineString(frame.to_local(route_track(items)))
    polys = [Polygon(frame.to_local(np.asarray(r))) for r in sent.no_fly]
    union = shapely.union_all(polys)
    for ring in mission.no_fly:
        zone = Polygon(frame.to_local(np.asarray(ring)))
        # Covered, to a square millimetre (a union of overlapping polygons is noded).
        if zone.distance(line) <= fit.near_m and zone.difference(union).area > 1e-6:
            return "a zone is not held"
    own = set(mission.no_fly)
    zones = [Polygon(frame.to_local(np.asarray(r))) for r in mission.no_fly]
    for ring, poly in zip(sent.no_fly, polys, strict=True):
        # The clearance; or, holding a zone the route passes nearer, that zone's distance - 3 cm.
        nearest = min(z.distance(line) for z in zones if z.intersects(poly))
        if ring not in own and poly.distance(line) < min(mission.clearance_m, nearest - 0.03):
            return f"a polygon {poly.distance(line):.3f} m from the route"
    try:
        check_items(items, fence_items(sent))
    except PlanningError as e:
        return str(e)
    return None


def main() -> int:
    """Fit every mission's fence for both personalities and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="4,8,16", help="city blocks per side")
    parser.add_argument("--seeds", type=int, default=3, help="cities per size")
    parser.add_argument("--queries", type=int, default=10, help="random pairs per city")
    parser.add_argument("--near", type=float, default=150.0, help="--fence-near-route, m")
    parser.add_argument("--planner", default="shortest")
    args = parser.parse_args()
    scale_seed = {int(e.size): e.seed for e in scale_set() if e.kind == "city"}
    planner = Planner(args.planner, seed=0)
    flavours = (Flavour.ARDUPILOT, Flavour.PX4)
    tally: dict[tuple[str, int], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    failed = no_path = 0
    for k in (int(s) for s in args.sizes.split(",")):
        seeds = [scale_seed.get(k, EXTRA_SEED_BASE + k)]
        seeds += [EXTRA_SEED_BASE + 1000 * k + j for j in range(1, args.seeds)]
        for seed in seeds:
            doc = city(k, seed)
            mission = parse_local_map(Path(f"{doc['name']}.json"), doc)
            ws = Workspace.from_mission(mission)
            queries = [
                ws.mission_query(mission),
                *free_pairs(ws, args.queries, np.random.default_rng(0)),
            ]
            for q in queries:
                result = planner.plan(ws, start=q.start, goal=q.goal)
                if not result.success:
                    no_path += 1
                    continue
                for flavour in flavours:
                    row = tally[(flavour.value, k)]
                    items = result.mission_items(style=RouteStyle(flavour=flavour))
                    room = storage(flavour)
                    t0, c0 = time.perf_counter(), time.process_time()
                    try:
                        fit = fit_fence(
                            mission,
                            route_track(items),
                            near_m=args.near,
                            room=lambda m: room.fence_room(fence_items(m)),  # noqa: B023
                        )
                    except PlanningError as e:
                        row["refused"].append(time.perf_counter() - t0)
                        row["cpu"].append(time.process_time() - c0)
                        print(f"# {doc['name']} {flavour.value}: refused: {e}", flush=True)
                        failed += 1
                        continue
                    row["time"].append(time.perf_counter() - t0)
                    row["cpu"].append(time.process_time() - c0)
                    row["vertices"].append(sum(len(r) for r in fit.mission.no_fly))
                    row["tightened"].append(float(fit.near_m < args.near))
                    if fit.near_m < args.near or row["time"][-1] > 1.0:
                        print(
                            f"# {doc['name']} {flavour.value}: {row['time'][-1]:.2f} s: "
                            f"{fit.describe(args.near)}",
                            flush=True,
                        )
                    if (why := _bad(mission, items, fit, flavour)) is not None:
                        row["bad"].append(1.0)
                        failed += 1
                        print(f"# {doc['name']} {flavour.value}: bad fit: {why}", flush=True)
        print(f"# city of {k} blocks done", flush=True)
    print(
        f"\n--fence-near-route {args.near:g} m, routes from {args.planner} ({no_path} found none)"
    )
    print(
        "| personality | city | fitted | refused | tightened | bad | median time | worst time "
        "| median CPU | worst CPU | most vertices |\n|---|---|---|---|---|---|---|---|---|---|---|"
    )
    for (name, k), row in sorted(tally.items()):
        times = row["time"] + row["refused"]
        print(
            f"| {name} | {k * 60} m | {len(row['time'])} | {len(row['refused'])} "
            f"| {int(sum(row['tightened']))} | {len(row['bad'])} "
            f"| {statistics.median(times):.3f} s | {max(times):.3f} s "
            f"| {statistics.median(row['cpu']):.3f} s | {max(row['cpu']):.3f} s "
            f"| {max(row['vertices'], default=0)} |"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
