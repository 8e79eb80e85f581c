"""Surveys around no-fly zones on seeded areas: coverage, safety, length, photos and time.

    python benchmarks/survey_bench.py              # the held-out maps (seeds 1000 …)
    python benchmarks/survey_bench.py --tune       # the tuning maps (seeds 0 …), parameter grid
    python benchmarks/survey_bench.py --corridors  # seeded corridor scans (seeds 3000 …)
    python benchmarks/survey_bench.py --fly        # held-out maps flown in the simulator

Areas of 0.1–5 km², convex and concave, with 0–30 zones (buildings, masts and trees as circles,
on some maps a no-fly strip across the area), from :mod:`uav_planner.bench.surveymaps`. The
camera is a 6.29 × 4.55 mm sensor with a 6 mm lens and 4056 × 3040 images at 80 m (GSD 2.07
cm/px), 70 % side and 75 % frontal overlap: spacing 25.2 m, a photo every 15.7 m.

Reported per map class, medians of one run:

- coverage: the free area inside the photos' footprints (and, strictly, inside their
  spacing × trigger-distance rectangles);
- safety: legs of the flown path (turnarounds included) that leave the free space, by the
  route checker of a workspace built apart from the planner's, and whether
  :func:`~uav_planner.geometry.safety.check_items` passes the items;
- length over a lower bound (free area / spacing + the minimum spanning tree of the free area's
  parts), and length and photos against QGC's survey of the same area ignoring the zones (its
  algorithm: every line spans the two farthest crossings of the polygon) at the angle chosen,
  and its length at QGC's default angle 0 (``length_over_qgc0``);
- time: the whole :func:`~uav_planner.planning.survey.survey` call (workspace, navigation mesh,
  planning, items and the coverage check) and the planning alone (angle search, cells, order,
  routes, items).

``--corridors``: corridor scans (:func:`~uav_planner.planning.corridor.corridor`) along seeded
polylines of 3–6 edges of 150–500 m turning up to 70°, 40–120 m wide, with 0–10 zones on the
corridor (masts and trees as circles, buildings) and on some a no-fly strip across it; every
other map has a manual camera whose footprint is the spacing (no overlap to spare). Zone-free
maps are QGC's own pattern; maps with zones take a photo at each bend as ``plan`` does. The
same figures, against QGC's pattern of the same corridor ignoring the zones.
With ``--fly`` the held-out maps of at most 1 km² among the first 20, and two of the timing
maps (1 km², 20 zones), are flown in the simulated vehicle under each personality
(:func:`~uav_planner.bench.survey_flight.fly_survey`: uploaded with take-off and landing, the
camera triggered as the autopilot does): per map the legs of the streamed track that leave the
fence or a zone's clearance, the free area inside the footprints of the photos the vehicle
took, and their count against QGC's.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from itertools import product

import numpy as np
import shapely
from shapely.geometry import Polygon

from uav_planner.bench.survey_flight import fly_survey
from uav_planner.bench.surveymaps import BENCH_CAMERA, ORIGIN, SurveyMap, survey_map
from uav_planner.errors import PlanningError
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_items
from uav_planner.geometry.workspace import Workspace
from uav_planner.mission import Flavour, GeoCircle, LatLon, Ring
from uav_planner.planning import cell_order, coverage, sweep
from uav_planner.planning.camera import CameraCalc
from uav_planner.planning.corridor import CorridorOptions, corridor, corridor_area
from uav_planner.planning.survey import SurveyOptions, SurveyResult, survey
from uav_planner.planning.sweep import clip_lines, qgc_scale, sweep_lines

CLEARANCE_M = 5.0
TUNE_SEEDS = range(0, 24)
HELD_OUT_SEEDS = range(1000, 1060)
TIMING_SEEDS = range(2000, 2010)
"""Held-out maps of the time goal: 1 km² with 20 zones (half of them concave)."""
FLY_SEEDS = [*HELD_OUT_SEEDS[:20], *TIMING_SEEDS[:2]]
"""Maps flown with ``--fly``: those of at most :data:`FLY_MAX_KM2` among them."""
FLY_MAX_KM2 = 1.0
SIZES_KM2 = (0.1, 0.5, 1.0, 2.0, 5.0)
ZONES = (0, 5, 10, 20, 30)
CORRIDOR_SEEDS = range(3000, 3040)
CORRIDOR_ZONES = (0, 1, 3, 6, 10)
MANUAL_CAMERA = CameraCalc.manual(BENCH_CAMERA.spacing_m, BENCH_CAMERA.trigger_distance_m, 80.0)
"""A camera whose footprint is the spacing and the trigger distance: no overlap to spare."""


def map_of(seed: int) -> SurveyMap:
    """The seed's map class and map: size, zones, convexity and strip from the seed."""
    if seed in TIMING_SEEDS:
        return survey_map(seed, size_km2=1.0, zones=20, strip=False, convex=seed % 2 == 0)
    rng = np.random.default_rng(seed)
    size = float(rng.choice(SIZES_KM2))
    zones = int(rng.choice(ZONES))
    convex = bool(rng.random() < 0.5)
    strip = bool(zones and rng.random() < 0.4)
    return survey_map(seed, size_km2=size, zones=zones, strip=strip, convex=convex)


def qgc_reference(area: Polygon, angle: float, options: SurveyOptions) -> tuple[float, int]:
    """Length and ``CameraShots`` of QGC's own survey of ``area`` (metres), zones ignored."""
    scale = qgc_scale(ORIGIN[0])
    q = shapely.transform(area, lambda xy: xy * scale)
    lines = sweep_lines(q, angle, BENCH_CAMERA.spacing_m)
    spans = [(k, p[0][0], p[-1][1]) for k, p in enumerate(clip_lines(q, lines)) if p]
    pts = []
    forward = True
    for k, t0, t1 in spans:
        base = lines.centre + lines.offsets[k] * lines.normal
        a, b = (t0, t1) if forward else (t1, t0)
        s = 1.0 if forward else -1.0
        turn = options.turnaround_m
        pts += [base + (a - s * turn) * lines.direction, base + (b + s * turn) * lines.direction]
        forward = not forward
    path = np.asarray(pts) / scale
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    if options.trigger_in_turnaround:
        return length, math.ceil(length / BENCH_CAMERA.trigger_distance_m)
    shots = sum(math.ceil((t1 - t0) / BENCH_CAMERA.trigger_distance_m) for _, t0, t1 in spans)
    return length, shots


def lower_bound(result: SurveyResult) -> float:
    """Free area / spacing + the minimum spanning tree of the distances between its parts."""
    parts = list(shapely.get_parts(result.free))
    tree, todo = 0.0, set(range(1, len(parts)))
    done = {0}
    while todo:
        d, j = min((parts[i].distance(parts[j]), j) for i in done for j in todo)
        tree += d
        done.add(j)
        todo.discard(j)
    return result.free_area_m2 / BENCH_CAMERA.spacing_m + tree


def unsafe_legs(
    area: list[LatLon], zones: list[Ring | GeoCircle], result: SurveyResult
) -> tuple[int, bool]:
    """Legs leaving the free space (a workspace of its own) and whether check_items passes."""
    frame = LocalFrame(*area[0])
    items = [i for i in result.items if i.command == 16]
    path = frame.to_local(np.asarray([[i.lat, i.lon] for i in items]))
    xy = frame.to_local(np.asarray(area))
    big = Polygon(xy).buffer(500.0)
    local = [Polygon(frame.to_local(np.asarray(z))) for z in zones if isinstance(z, tuple)]
    circles = [
        (frame.point_to_local(z.center), z.radius_m) for z in zones if not isinstance(z, tuple)
    ]
    ws = Workspace.from_local(big, [*local, *circles], clearance_m=CLEARANCE_M, frame=frame)
    try:
        check_items(list(result.items), [], zones=zones, clearance_m=CLEARANCE_M)
        passed = True
    except PlanningError:
        passed = False
    return len(ws.path_violations(path)), passed


def run(seeds: range, options: SurveyOptions) -> list[dict[str, float]]:
    """One row of figures per map of ``seeds``."""
    rows = []
    for seed in seeds:
        m = map_of(seed)
        area, zones = m.geo()
        fence = [
            tuple(
                map(
                    tuple,
                    LocalFrame(*ORIGIN).to_geo(
                        np.asarray(m.area.buffer(60.0).exterior.coords)[:-1]
                    ),
                )
            )
        ]
        t0 = time.perf_counter()
        r = survey(area, BENCH_CAMERA, zones, options=options, clearance_m=CLEARANCE_M, fence=fence)
        total = time.perf_counter() - t0
        bad, passed = unsafe_legs(area, zones, r)
        q_len, q_shots = qgc_reference(m.area, r.angle_deg, options)
        q0_len, _ = qgc_reference(m.area, 0.0, options)
        lb = lower_bound(r)
        rows.append(
            {
                "seed": seed,
                "km2": round(m.area.area / 1e6, 1),
                "zones": m.zone_count,
                "convex": m.convex,
                "strip": m.strip,
                "coverage": r.coverage,
                "spacing_coverage": r.spacing_coverage,
                "unsafe_legs": bad,
                "check_items": passed,
                "length_over_lb": r.length_m / lb,
                "length_over_qgc": r.length_m / q_len,
                "length_over_qgc0": r.length_m / q0_len,
                "photos_over_qgc": r.photo_count / q_shots,
                "cells": r.cell_count,
                "time_ms": total * 1e3,
                "planning_ms": r.planning_time_s * 1e3,
            }
        )
    return rows


def medians_table(keys: list[str], groups: dict[str, list[dict[str, float]]]) -> list[str]:
    """The Markdown table's rows: per non-empty group of maps, medians of ``keys``.

    Each row has the group's count, the medians and how many of its maps failed
    :func:`~uav_planner.geometry.safety.check_items`.
    """
    out = [
        "| maps | n | " + " | ".join(keys) + " | check_items failures |",
        "|---" * (len(keys) + 3) + "|",
    ]
    for name, rs in groups.items():
        if rs:
            med = [statistics.median(r[k] for r in rs) for k in keys]
            fails = sum(not r["check_items"] for r in rs)
            cells = " | ".join(f"{v:.4g}" for v in med)
            out.append(f"| {name} | {len(rs)} | {cells} | {fails} |")
    return out


def table(rows: list[dict[str, float]]) -> str:
    """The medians of each map class, as a Markdown table."""
    keys = [
        "coverage",
        "spacing_coverage",
        "unsafe_legs",
        "length_over_lb",
        "length_over_qgc",
        "length_over_qgc0",
        "photos_over_qgc",
        "cells",
        "time_ms",
        "planning_ms",
    ]
    groups = {
        "all": rows,
        "zone-free": [r for r in rows if r["zones"] == 0],
        "with zones": [r for r in rows if r["zones"] > 0],
        "convex": [r for r in rows if r["convex"]],
        "concave": [r for r in rows if not r["convex"]],
        "with strip": [r for r in rows if r["strip"]],
        "1 km², 20 zones": [r for r in rows if r["km2"] == 1.0 and r["zones"] == 20],
    }
    out = medians_table(keys, groups)
    worst = min(rows, key=lambda r: r["coverage"])
    strict = min(rows, key=lambda r: r["spacing_coverage"])
    free = [r["photos_over_qgc"] for r in rows if r["zones"] == 0]
    out.append(
        f"\nlowest coverage {worst['coverage']:.4f} (seed {worst['seed']}), lowest spacing "
        f"coverage {strict['spacing_coverage']:.4f} (seed {strict['seed']}); unsafe legs in all "
        f"maps: {sum(r['unsafe_legs'] for r in rows)}; zone-free photos / QGC's: "
        f"{min(free):.4f} to {max(free):.4f}"
    )
    return "\n".join(out)


def corridor_map(seed: int) -> tuple[list[LatLon], float, list[Ring | GeoCircle], bool]:
    """A seeded corridor: polyline, width, zones on it, and whether a strip crosses it."""
    rng = np.random.default_rng(seed)
    heading = rng.uniform(0, 2 * math.pi)
    pts = [np.zeros(2)]
    for _ in range(int(rng.integers(3, 7))):
        pts.append(
            pts[-1] + rng.uniform(150, 500) * np.array([math.sin(heading), math.cos(heading)])
        )
        heading += math.radians(rng.uniform(-70, 70))
    xy = np.asarray(pts)
    width = float(rng.choice((40.0, 80.0, 120.0)))
    count = int(rng.choice(CORRIDOR_ZONES))
    line = shapely.linestrings(xy)
    frame = LocalFrame(*ORIGIN)

    def ring(poly: Polygon) -> Ring:
        coords = np.asarray(poly.exterior.coords)[:-1]
        return tuple((float(a), float(b)) for a, b in frame.to_geo(coords))

    zones: list[Ring | GeoCircle] = []
    strip = bool(count and rng.random() < 0.3)
    if strip:  # 15 m wide, square across an edge and 20 m past the corridor's sides
        at = line.interpolate(rng.uniform(0.3, 0.7) * line.length)
        ahead = line.interpolate(min(line.project(at) + 1.0, line.length))
        d = np.asarray(ahead.coords[0]) - np.asarray(at.coords[0])
        d /= np.hypot(*d)
        n = np.array([-d[1], d[0]]) * (width / 2 + 20.0)
        c = np.asarray(at.coords[0])
        zones.append(
            ring(Polygon([c - n - 7.5 * d, c - n + 7.5 * d, c + n + 7.5 * d, c + n - 7.5 * d]))
        )
    while len(zones) < count:
        at = np.asarray(line.interpolate(rng.uniform(0.05, 0.95) * line.length).coords[0])
        c = at + rng.uniform(-width / 2, width / 2, 2)
        if rng.random() < 0.5:
            lat, lon = frame.to_geo(c)
            zones.append(GeoCircle((float(lat), float(lon)), float(rng.uniform(3.0, 15.0))))
        else:
            w, h = rng.uniform(8, 30, 2)
            zones.append(ring(Polygon(c + np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2)))
    geo = [(float(a), float(b)) for a, b in frame.to_geo(xy)]
    return geo, width, zones, strip


def run_corridors(seeds: range) -> list[dict[str, float]]:
    """One row of figures per corridor map of ``seeds``."""
    rows = []
    for seed in seeds:
        polyline, width, zones, strip = corridor_map(seed)
        camera = MANUAL_CAMERA if seed % 2 else BENCH_CAMERA
        options = CorridorOptions(width, photo_at_bends=bool(zones))
        frame = LocalFrame(*polyline[0])
        area = corridor_area(frame.to_local(np.asarray(polyline)), width, frame.lat0)
        ring = np.asarray(area.buffer(60.0).exterior.coords)[:-1]
        fence = [tuple((float(a), float(b)) for a, b in frame.to_geo(ring))]
        t0 = time.perf_counter()
        r = corridor(polyline, camera, options, zones, clearance_m=CLEARANCE_M, fence=fence)
        total = time.perf_counter() - t0
        edge = [(float(a), float(b)) for a, b in frame.to_geo(np.asarray(area.exterior.coords))]
        bad, passed = unsafe_legs(edge, zones, r)
        qgc = corridor(polyline, camera, CorridorOptions(width), [], clearance_m=0.0, fence=fence)
        lb = r.free_area_m2 / camera.spacing_m
        rows.append(
            {
                "seed": seed,
                "zones": len(zones),
                "strip": strip,
                "manual": camera is MANUAL_CAMERA,
                "coverage": r.coverage,
                "qgc_coverage": qgc.coverage,
                "unsafe_legs": bad,
                "check_items": passed,
                "length_over_area_lb": r.length_m / lb,
                "length_over_qgc": r.length_m / qgc.length_m,
                "photos_over_qgc": r.photo_count / max(qgc.photo_count, 1),
                "cells": r.cell_count,
                "time_ms": total * 1e3,
                "planning_ms": r.planning_time_s * 1e3,
            }
        )
    return rows


def corridor_table(rows: list[dict[str, float]]) -> str:
    """The medians of each corridor map class, as a Markdown table."""
    keys = [
        "coverage",
        "qgc_coverage",
        "unsafe_legs",
        "length_over_area_lb",
        "length_over_qgc",
        "photos_over_qgc",
        "cells",
        "time_ms",
        "planning_ms",
    ]
    groups = {
        "all": rows,
        "zone-free": [r for r in rows if r["zones"] == 0],
        "with zones": [r for r in rows if r["zones"] > 0],
        "with zones, sensor camera": [r for r in rows if r["zones"] > 0 and not r["manual"]],
        "with zones, manual camera": [r for r in rows if r["zones"] > 0 and r["manual"]],
        "with strip": [r for r in rows if r["strip"]],
    }
    out = medians_table(keys, groups)
    zoned = [r for r in rows if r["zones"] > 0]
    worst = min(zoned, key=lambda r: r["coverage"])
    out.append(
        f"\nwith zones: lowest coverage {worst['coverage']:.4f} (seed {worst['seed']}), "
        f"slowest {max(r['time_ms'] for r in zoned):.0f} ms; unsafe legs in all maps: "
        f"{sum(r['unsafe_legs'] for r in rows)}"
    )
    return "\n".join(out)


def fly(seeds: list[int], options: SurveyOptions) -> str:
    """Each map flown under both personalities: breaches, photo coverage and count (Markdown)."""
    out = [
        "| seed | km² | zones | strip | convex | autopilot | breaches | photo coverage "
        "| photos / QGC's | stops | flight s (wall) |",
        "|---" * 11 + "|",
    ]
    worst: dict[str, list[float]] = {}
    for seed in seeds:
        m = map_of(seed)
        if m.area.area > FLY_MAX_KM2 * 1e6 + 1:
            continue
        area, zones = m.geo()
        for flavour in (Flavour.ARDUPILOT, Flavour.PX4):
            t0 = time.perf_counter()
            f = fly_survey(
                area, BENCH_CAMERA, zones, flavour, options=options, clearance_m=CLEARANCE_M
            )
            wall = time.perf_counter() - t0
            stops = sum(i.command == 16 and i.param1 > 0 for i in f.survey.items)
            share = f.coverage.count / f.survey.photo_count
            out.append(
                f"| {seed} | {m.area.area / 1e6:.1f} | {m.zone_count} | {m.strip} | {m.convex} "
                f"| {flavour.name} | {len(f.track.violations)} | {f.coverage.coverage:.4f} "
                f"| {share:.3f} | {stops} | {wall:.1f} |"
            )
            row = worst.setdefault(flavour.name, [0.0, 1.0, math.inf, 0.0])
            row[0] += len(f.track.violations)
            row[1] = min(row[1], f.coverage.coverage)
            row[2] = min(row[2], share)
            row[3] = max(row[3], share)
    out.append("")
    for name, (breaches, cover, low, high) in worst.items():
        out.append(
            f"{name}: {breaches:g} breaching legs in all; lowest photo coverage {cover:.4f}; "
            f"photos / QGC's {low:.3f} to {high:.3f}"
        )
    return "\n".join(out)


def main() -> int:
    """Run the held-out maps (or the tuning grid) and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tune", action="store_true", help="grid of parameters on the tuning maps")
    ap.add_argument("--corridors", action="store_true", help="seeded corridor scans instead")
    ap.add_argument("--fly", action="store_true", help="fly held-out maps in the simulator")
    args = ap.parse_args()
    options = SurveyOptions()
    warm_area, warm_zones = map_of(0).geo()
    survey(warm_area, BENCH_CAMERA, warm_zones)  # JIT-compiled kernels loaded before timing
    if args.corridors:
        print(corridor_table(run_corridors(CORRIDOR_SEEDS)))
        return 0
    if args.fly:
        print(fly(FLY_SEEDS, options))
        return 0
    if args.tune:
        grid: list[dict[str, float]] = [
            {"PLANNED_CANDIDATES": p, "NEAREST_ENTRIES": n} for p, n in product((1, 3, 5), (4, 8))
        ]
        grid += [{"JOIN_GAP_SPACINGS": g} for g in (0.0, 2.0, 4.0, 8.0)]
        grid += [{"TWO_OPT_PASSES": t} for t in (0, 4)]
        modules = (coverage, sweep, cell_order)
        defaults = {k: getattr(m, k) for m in modules for k in vars(m) if k.isupper()}
        for values in grid:
            for name, value in {**defaults, **values}.items():
                for m in modules:
                    if hasattr(m, name):
                        setattr(m, name, value)
            rows = run(TUNE_SEEDS, options)
            lb = [r["length_over_lb"] for r in rows]
            print(
                f"{values}: length/LB median {statistics.median(lb):.4f} mean "
                f"{statistics.mean(lb):.4f}, cells {statistics.median(r['cells'] for r in rows):g}, "
                f"time {statistics.median(r['time_ms'] for r in rows):.0f} ms"
            )
        return 0
    print(table(run(HELD_OUT_SEEDS, options) + run(TIMING_SEEDS, options)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
