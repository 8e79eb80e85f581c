"""Fixed-wing routes: success, breaches of the flown track, length and time, both firmwares.

Maps: 4 km plane maps (a 4 km window of a 20 km region of the scale set's generator,
:func:`uav_planner.bench.scale.region_zones`: reserves and towns of 80–800 m, airports, narrow
passages), the scale set's 20 km region, and the bundled sites (``missions/*.plan``). Queries:
on the 4 km maps, random free pairs over 1 km apart whose straight line is blocked; on the
region, its own start and goal and two random pairs over 5 km apart; on the sites, their own.
Each starts on a heading within 45° of the goal's bearing from which the plane can circle
(:func:`flyable_heading`: a start heading into a zone a few metres ahead has no route at any
radius). Airframes: minimum turn radius 40, 80 and 150 m in still air (30° bank; cruise 15.0,
21.3, 29.1 m/s); with a 10 m/s wind the route is planned for the worst-case ground speed
(radius 110, 174, 276 m) and predicted in that wind.

Per run: :func:`~uav_planner.planning.fixed_wing.plan_leg_fixed_wing` (default options), then
the route's waypoints are flown by the fixed-wing model (:mod:`uav_planner.flown`, the
simulator's flight: ``sitl_tests/test_sitl_fixedwing.py`` shows the MAVLink simulator streams the
same track) and the track is checked against the free space. Length is compared with the best
Dubins route of a long run (``--long-s`` seconds, same planner, same radius and wind); a query
counts as feasible when any run (ours, the long run, OMPL) found a route.

OMPL (``pip install '.[bench]'``): its RRT* in its ``DubinsStateSpace`` at the same radius,
range, goal headings and search budget, with a state validity checker and a motion validator
on our own geometry (:func:`ompl_run`); its route is written and flown as ours. Left out, with
a note, when ``ompl`` is not installed.

``--tune`` sweeps the radius factor and the track margin, ``--tune-guide`` the guide's share
and corridor width, both on held-out maps (seeds :data:`HELD_OUT_SEEDS` and the region
:data:`HELD_OUT_REGION_SEED`).

    PYTHONPATH=. python benchmarks/plane_bench.py --out /tmp/plane_bench.json
    PYTHONPATH=. python benchmarks/plane_bench.py --tune-guide
    PYTHONPATH=. python benchmarks/plane_bench.py --figure /tmp/plane_route.png
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.affinity
from numpy.typing import ArrayLike

from uav_planner.bench.scale import SCALE_SEED_BASE, free_pairs, region, region_zones
from uav_planner.geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from uav_planner.geometry.kernels import point_free
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.io.localmap import parse_local_map
from uav_planner.planning.dubins import SAGITTA_M, path_free, shortest
from uav_planner.planning.dubins_rrt import DubinsOptions, DubinsRoute
from uav_planner.planning.fixed_wing import (
    FixedWingOptions,
    corner_waypoints,
    margin_workspace,
    plan_leg_fixed_wing,
    predict_track,
    recipe_sampler,
)
from uav_planner.vehicle import Airframe, Firmware, G

ROOT = Path(__file__).resolve().parents[1]
RADII_M = (40.0, 80.0, 150.0)
BANK_DEG = 30.0
WIND_M_S = 10.0
TEST_SEEDS = (101, 102, 103)
HELD_OUT_SEEDS = (201, 202)
HELD_OUT_REGION_SEED = SCALE_SEED_BASE + 205
"""A 20 km region the benchmark does not use (it uses ``SCALE_SEED_BASE + 5``)."""


def plane_map(seed: int, side: float = 4000.0) -> Workspace:
    """A ``side`` metre window of a 20 km region's zones (the scale set's generator), clearance 10 m.

    The first window, scanning the region, that leaves 40–85 % of it free: reserves and towns
    of 80–800 m, airports of 1–4 km, narrow passages of 30–200 m.
    """
    rng = np.random.default_rng(seed)
    zones = region_zones(rng, 20_000.0)
    fence = shapely.box(0, 0, side, side)
    for x0 in np.arange(0, 20_000 - side + 1, side / 2):
        for y0 in np.arange(0, 20_000 - side + 1, side / 2):
            window = shapely.box(x0, y0, x0 + side, y0 + side)
            near = [z for z in zones if z.intersects(window)]
            if not near:
                continue
            blocked = shapely.intersection(shapely.union_all(near), window)
            if 0.15 <= blocked.area / window.area <= 0.6:
                shifted = shapely.affinity.translate(blocked, -x0, -y0)
                parts = [g for g in getattr(shifted, "geoms", [shifted]) if g.area > 1.0]
                return Workspace(
                    LocalFrame(*LOCAL_MAP_ORIGIN), fence, parts, 10.0, geographic=False
                )
    raise RuntimeError(f"no window of seed {seed} is 40–85 % free")


def escape_radius_m() -> float:
    """Radius of the circle a start pose must have free beside it, metres.

    The largest radius any run plans at (R = 150 m in a 10 m/s wind, times the default radius
    factor) plus the default track margin.
    """
    o = FixedWingOptions()
    r = airframe(RADII_M[-1], Firmware.ARDUPLANE, WIND_M_S).turn_radius_m
    return r * o.radius_factor + o.track_margin_m


def flyable_heading(
    ws: Workspace, start: ArrayLike, goal: ArrayLike, rng: np.random.Generator, spread: float
) -> float | None:
    """A start heading within ``spread`` radians of the goal's bearing that a plane can fly on.

    A plane arriving from its last leg is at a pose from which it can always circle: the turn
    circle on its left or its right (:func:`escape_radius_m`) lies in the free space. A pose
    heading into a zone a few metres ahead has no route at any turn radius, so such queries
    are not drawn. ``None`` if 64 draws find none.
    """
    s = np.asarray(start, dtype=np.float64)
    d = np.asarray(goal) - s
    bearing = math.atan2(d[1], d[0])
    r = escape_radius_m()
    ang = np.linspace(0.0, 2.0 * math.pi, 181)
    ring = np.column_stack([np.cos(ang), np.sin(ang)]) * r
    for _ in range(64):
        h = bearing + rng.uniform(-spread, spread)
        for side in (1.0, -1.0):
            pts = s + side * r * np.array([-math.sin(h), math.cos(h)]) + ring
            if ws.segments_free(pts[:-1], pts[1:]).all():
                return float(h)
    return None


def blocked_pairs(
    ws: Workspace, n: int, rng: np.random.Generator, *, min_m: float = 1000.0, blocked: bool = True
) -> list[tuple[Any, Any, float]]:
    """``n`` random free ``(start, goal, heading)`` over ``min_m`` apart (straight line blocked).

    The heading is within 45° of the goal's bearing and flyable (:func:`flyable_heading`).
    """
    out: list[tuple[Any, Any, float]] = []
    while len(out) < n:
        for q in free_pairs(ws, 4 * n, rng):
            if q.straight_m <= min_m:
                continue
            if blocked and ws.segments_free(q.start[None], q.goal[None])[0]:
                continue
            h = flyable_heading(ws, q.start, q.goal, rng, math.pi / 4)
            if h is not None:
                out.append((q.start, q.goal, h))
    return out[:n]


def region_map(seed: int, rng: np.random.Generator) -> tuple[str, Workspace, list]:
    """The scale set's 20 km region of ``seed``: its own start and goal, and two pairs 5 km apart."""
    doc = region(20.0, seed)
    mission = parse_local_map(Path("region_20.json"), doc)
    ws = Workspace.from_mission(mission)
    q = ws.mission_query(mission)
    extra = blocked_pairs(ws, 2, rng, min_m=5000.0, blocked=False)
    return "region_20", ws, [(q.start, q.goal, _own_heading(ws, q, rng)), *extra]


def maps(seeds: tuple[int, ...], *, sites: bool) -> list[tuple[str, Workspace, list]]:
    """``(name, workspace, [(start, goal, heading)])`` for each map (fixed seeds).

    A site's or the region's own start keeps its place; its heading is flyable within 45° of
    the goal's bearing, or failing that any flyable heading (or the bearing if none is).
    """
    out = []
    for seed in seeds:
        ws = plane_map(seed)
        out.append((f"plane4km_{seed}", ws, blocked_pairs(ws, 3, np.random.default_rng(seed))))
    if sites:
        rng = np.random.default_rng(1)
        out.append(region_map(SCALE_SEED_BASE + 5, rng))
        for plan in sorted((ROOT / "missions").glob("*.plan")):
            mission = load_mission(plan)
            ws = Workspace.from_mission(mission)
            q = ws.mission_query(mission)
            out.append((plan.stem, ws, [(q.start, q.goal, _own_heading(ws, q, rng))]))
    return out


def _own_heading(ws: Workspace, q: Any, rng: np.random.Generator) -> float:
    for spread in (math.pi / 4, math.pi):
        h = flyable_heading(ws, q.start, q.goal, rng, spread)
        if h is not None:
            return h
    d = q.goal - q.start
    return float(math.atan2(d[1], d[0]))


def airframe(radius_m: float, firmware: Firmware, wind: float) -> Airframe:
    """The airframe whose still-air turn radius at 30° bank is ``radius_m``."""
    v = math.sqrt(radius_m * G * math.tan(math.radians(BANK_DEG)))
    return Airframe(firmware=firmware, cruise_m_s=v, max_bank_deg=BANK_DEG, wind_m_s=wind)


def run(
    ws: Workspace,
    start: ArrayLike,
    goal: ArrayLike,
    heading: float,
    af: Airframe,
    wind: tuple[float, float],
    options: FixedWingOptions,
) -> dict[str, Any]:
    """One planned, flown and checked leg."""
    t0 = time.perf_counter()
    leg = plan_leg_fixed_wing(ws, start, heading, goal, af, options)
    dt = time.perf_counter() - t0
    breaches = len(leg.breaches) if leg.route.solved else 0
    return {
        "solved": leg.route.solved,
        "ok": leg.ok,
        "breaches": breaches,
        "length_m": leg.route.length_m,
        "flown_m": leg.track.length_m,
        "time_s": dt,
        "attempts": leg.attempts,
        "waypoints": len(leg.waypoints),
    }


def _bounds(ob: Any, ws: Workspace) -> Any:
    """OMPL's position bounds: the fence's box."""
    x0, y0, x1, y1 = ws.fence.bounds
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setLow(1, y0)
    bounds.setHigh(0, x1)
    bounds.setHigh(1, y1)
    return bounds


def ompl_run(
    ws: Workspace,
    start: ArrayLike,
    goal: ArrayLike,
    heading: float,
    afs: list[Airframe],
    wind: tuple[float, float],
    options: FixedWingOptions,
    *,
    informed: bool = False,
) -> dict[str, Any]:
    """OMPL's RRT* (or Informed RRT*) in its Dubins space, on our geometry, flown as ours is.

    The same planning free space as our first attempt (the clearance plus the track margin,
    :func:`~uav_planner.planning.fixed_wing.margin_workspace`), the same radius, range, goal
    headings and search budget; a state is valid where :func:`~uav_planner.geometry.kernels.point_free`
    says so, a motion where the Dubins path between the two states passes
    :func:`~uav_planner.planning.dubins.path_free` (the check our planner makes). The route is
    written and flown as ours (:func:`~uav_planner.planning.fixed_wing.corner_waypoints`,
    :func:`~uav_planner.planning.fixed_wing.predict_track`), once per airframe of ``afs``.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    o = options
    radius = afs[0].turn_radius_m * o.radius_factor
    plan_ws = margin_workspace(ws, o.track_margin_m)
    grid = plan_ws.grid
    space = ob.DubinsStateSpace(radius)
    space.setBounds(_bounds(ob, ws))
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda st: bool(point_free(grid, st.getX(), st.getY())))

    class Motion(ob.MotionValidator):
        def checkMotion(self, a: Any, b: Any, *rest: Any) -> bool:
            ax, ay, ath = a.getX(), a.getY(), a.getYaw()
            w, t, p, q, _ = shortest(ax, ay, ath, b.getX(), b.getY(), b.getYaw(), radius)
            return w >= 0 and bool(path_free(grid, ax, ay, ath, w, t, p, q, radius, SAGITTA_M))

    motion = Motion(si)
    si.setMotionValidator(motion)
    si.setup()
    a, b = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    s = space.allocState()
    s.setX(float(a[0]))
    s.setY(float(a[1]))
    s.setYaw(heading)
    goals = ob.GoalStates(si)
    for k in range(o.search.headings):
        gs = space.allocState()
        gs.setX(float(b[0]))
        gs.setY(float(b[1]))
        gs.setYaw(2.0 * math.pi * k / o.search.headings)
        goals.addState(gs)
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(s)
    pdef.setGoal(goals)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = og.InformedRRTstar(si) if informed else og.RRTstar(si)
    _, map_step = recipe_sampler(o.sampler, plan_ws, start, goal)
    planner.setRange(max(4.0 * radius, map_step))
    planner.setProblemDefinition(pdef)
    planner.setup()
    t0 = time.perf_counter()
    planner.solve(o.search.time_s)
    dt = time.perf_counter() - t0
    out: dict[str, Any] = {"solved": False, "length_m": math.inf, "time_s": dt, "ok": {}}
    if not pdef.hasExactSolution():
        return out
    states = pdef.getSolutionPath().getStates()
    poses = np.array([[st.getX(), st.getY(), st.getYaw()] for st in states])
    length, out["ok"] = _fly_poses(ws, poses, radius, heading, afs, wind, o)
    out.update(solved=True, length_m=length)
    return out


def _fly_poses(
    ws: Workspace,
    poses: np.ndarray,
    radius: float,
    heading: float,
    afs: list[Airframe],
    wind: tuple[float, float],
    o: FixedWingOptions,
) -> tuple[float, dict[str, bool]]:
    """A pose chain's Dubins length, and per firmware whether its flown track is clear."""
    pieces = np.array(
        [
            shortest(*(float(v) for v in (*poses[i], *poses[i + 1])), radius)[:4]  # type: ignore[call-arg]
            for i in range(len(poses) - 1)
        ],
        dtype=np.float64,
    )
    length = float(pieces[:, 1:].sum() * radius)
    route = DubinsRoute(True, poses, pieces, length, radius, 0, len(poses), 0.0, length)
    wps, acc = corner_waypoints(route, o.max_turn_deg)
    ok = {}
    for af in afs:
        track = predict_track(wps, af, heading, wind, acc)
        ok[af.firmware.value] = track.finished and not ws.path_violations(track.xy)
    return length, ok


def main() -> int:
    """Run the benchmark (or, with --tune, the sweep) and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    parser.add_argument("--long-s", type=float, default=3.0, help="long run's budget, s")
    parser.add_argument("--tune", action="store_true", help="sweep the defaults on held-out maps")
    parser.add_argument("--figure", type=Path, help="draw one route and its flown tracks (PNG)")
    parser.add_argument(
        "--no-sites", action="store_true", help="only the 4 km maps (not the region and sites)"
    )
    parser.add_argument("--no-ompl", action="store_true", help="leave OMPL's RRT* out")
    parser.add_argument(
        "--tune-guide", action="store_true", help="sweep the guide's share and width (held out)"
    )
    args = parser.parse_args()
    if args.tune:
        return tune()
    if args.tune_guide:
        return tune_guide()
    if args.figure:
        return figure(args.figure)
    with_ompl = not args.no_ompl and importlib.util.find_spec("ompl") is not None
    if not args.no_ompl and not with_ompl:
        print("ompl is not installed (pip install '.[bench]'): OMPL left out", file=sys.stderr)
    rows = []
    rng = np.random.default_rng(0)
    every = maps(TEST_SEEDS, sites=not args.no_sites)
    _, ws0, ((s0, g0, h0), *_) = every[0]  # compile (or load) the JIT kernels before timing
    warm = FixedWingOptions(search=DubinsOptions(time_s=0.05))
    run(ws0, s0, g0, h0, airframe(80.0, Firmware.ARDUPLANE, 0.0), (0.0, 0.0), warm)
    if with_ompl:
        ompl_run(ws0, s0, g0, h0, [airframe(80.0, Firmware.PX4, 0.0)], (0.0, 0.0), warm)
    for name, ws, queries in every:
        for qi, (start, goal, heading) in enumerate(queries):
            wind_dir = float(rng.uniform(0, 2 * math.pi))
            for radius in RADII_M:
                for w in (0.0, WIND_M_S):
                    wind = (w * math.cos(wind_dir), w * math.sin(wind_dir))
                    long_opts = FixedWingOptions(
                        search=DubinsOptions(time_s=args.long_s, iterations=200_000), wind=wind
                    )
                    afs = [airframe(radius, fw, w) for fw in (Firmware.ARDUPLANE, Firmware.PX4)]
                    best = run(ws, start, goal, heading, afs[0], wind, long_opts)
                    opts = FixedWingOptions(wind=wind)
                    om = ompl_run(ws, start, goal, heading, afs, wind, opts) if with_ompl else {}
                    for af in afs:
                        row = run(ws, start, goal, heading, af, wind, opts)
                        row.update(
                            map=name,
                            query=qi,
                            radius_m=radius,
                            planned_radius_m=af.turn_radius_m,
                            firmware=af.firmware.value,
                            wind_m_s=w,
                            best_m=best["length_m"],
                            ompl_solved=om.get("solved"),
                            ompl_ok=om.get("ok", {}).get(af.firmware.value),
                            ompl_m=om.get("length_m", math.inf),
                        )
                        rows.append(row)
                        print(
                            f"{name} q{qi} R{radius:.0f} {af.firmware.value:9s} wind {w:2.0f}: "
                            f"ok {row['ok']} breaches {row['breaches']} "
                            f"len {row['length_m']:.0f} (long {best['length_m']:.0f}, "
                            f"OMPL {row['ompl_m']:.0f}) {row['time_s']:.2f} s",
                            file=sys.stderr,
                            flush=True,
                        )
    print(table(rows))
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1, default=float) + "\n")
    return 0


def table(rows: list[dict]) -> str:
    """Markdown: per map family, firmware and wind — success, breaches, lengths, time."""
    out = [
        "| maps | firmware | wind m/s | runs | feasible | solved | safe (0 breaches) | breaches | "
        "length / long run (median) | OMPL solved | OMPL safe | OMPL length / ours (median) | "
        "time s (median, max) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    fams = {
        "4 km plane maps": lambda m: m.startswith("plane4km"),
        "20 km region": lambda m: m == "region_20",
        "bundled sites": lambda m: not m.startswith(("plane4km", "region")),
    }

    def med(v: list[float]) -> str:
        return f"{statistics.median(v):.3f}" if v else "—"

    for fam, pick in fams.items():
        for fw in ("arduplane", "px4"):
            for w in (0.0, WIND_M_S):
                sel = [
                    r for r in rows if pick(r["map"]) and r["firmware"] == fw and r["wind_m_s"] == w
                ]
                if not sel:
                    continue
                solved = [r for r in sel if r["solved"]]
                feasible = [
                    r
                    for r in sel
                    if r["solved"] or math.isfinite(r["best_m"]) or math.isfinite(r["ompl_m"])
                ]
                ratio = [r["length_m"] / r["best_m"] for r in solved if math.isfinite(r["best_m"])]
                vs = [r["ompl_m"] / r["length_m"] for r in solved if math.isfinite(r["ompl_m"])]
                times = [r["time_s"] for r in sel]
                ompl = (
                    "—, —"
                    if sel[0]["ompl_solved"] is None
                    else (
                        f"{sum(bool(r['ompl_solved']) for r in sel)}, "
                        f"{sum(bool(r['ompl_ok']) for r in sel)}"
                    )
                )
                out.append(
                    f"| {fam} | {fw} | {w:g} | {len(sel)} | {len(feasible)} | {len(solved)} | "
                    f"{sum(r['ok'] for r in sel)} | {sum(r['breaches'] for r in sel)} | "
                    f"{med(ratio)} | {ompl.replace(', ', ' | ')} | {med(vs)} | "
                    f"{statistics.median(times):.2f}, {max(times):.2f} |"
                )
    return "\n".join(out)


def tune() -> int:
    """Radius factor × track margin on the held-out maps: safe runs and median length."""
    cases = []
    for _, ws, queries in maps(HELD_OUT_SEEDS, sites=False):
        for start, goal, heading in queries:
            cases.append((ws, start, goal, heading))
    print("| radius factor | margin m | encoding | runs | safe | median length m | median time s |")
    print("|---|---|---|---|---|---|---|")
    for encoding in ("corners", "arcs"):
        for factor in (1.0, 1.2, 1.5):
            for margin in (0.0, 5.0, 10.0):
                opts = FixedWingOptions(
                    radius_factor=factor,
                    track_margin_m=margin,
                    encoding=encoding,
                    max_turn_deg=90.0 if encoding == "corners" else 15.0,
                )
                res = [
                    run(ws, s, g, h, airframe(80.0, fw, 0.0), (0.0, 0.0), opts)
                    for ws, s, g, h in cases
                    for fw in (Firmware.ARDUPLANE, Firmware.PX4)
                ]
                lengths = [r["length_m"] for r in res if r["solved"]]
                print(
                    f"| {factor:g} | {margin:g} | {encoding} | {len(res)} | "
                    f"{sum(r['ok'] for r in res)} | "
                    f"{statistics.median(lengths) if lengths else float('nan'):.0f} | "
                    f"{statistics.median(r['time_s'] for r in res):.2f} |",
                    flush=True,
                )
    return 0


def tune_guide() -> int:
    """The guide's sample share × corridor width on held-out maps (4 km seeds and a region)."""
    cases = []
    held = maps(HELD_OUT_SEEDS, sites=False)
    held.append(region_map(HELD_OUT_REGION_SEED, np.random.default_rng(2)))
    for name, ws, queries in held:
        for start, goal, heading in queries:
            cases.append((name, ws, start, goal, heading))
    print(
        "| guide share | width (turn radii) | runs | safe | region safe | "
        "median length / best | median time s | max time s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    grid = [(0.0, 2.0)] + [(f, w) for f in (0.25, 0.5, 0.75) for w in (1.0, 2.0, 4.0)]
    results = {}
    for share, width in grid:
        opts = FixedWingOptions(
            search=DubinsOptions(guide_share=share, guide_width_radii=width), guide=share > 0
        )
        results[share, width] = [
            (name, run(ws, s, g, h, airframe(r, Firmware.ARDUPLANE, 0.0), (0.0, 0.0), opts))
            for name, ws, s, g, h in cases
            for r in RADII_M
        ]
    best = [min(results[k][i][1]["length_m"] for k in results) for i in range(len(cases) * 3)]
    for (share, width), res in results.items():
        ratio = [r["length_m"] / b for (_, r), b in zip(res, best, strict=True) if r["solved"]]
        times = [r["time_s"] for _, r in res]
        print(
            f"| {share:g} | {width:g} | {len(res)} | {sum(r['ok'] for _, r in res)} | "
            f"{sum(r['ok'] for n, r in res if n == 'region_20')} | "
            f"{statistics.median(ratio) if ratio else float('nan'):.3f} | "
            f"{statistics.median(times):.2f} | {max(times):.2f} |",
            flush=True,
        )
    return 0


def figure(path: Path) -> int:
    """The first 4 km map's first query at R = 80 m: route, waypoints, both firmwares' tracks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name, ws, queries = maps(TEST_SEEDS[:1], sites=False)[0]
    start, goal, heading = queries[0]
    fig, ax = plt.subplots(figsize=(8, 8))
    for zone in ws.zones.values():
        ax.fill(*zone.exterior.xy, color="0.75", lw=0)
    for firmware, colour in ((Firmware.ARDUPLANE, "tab:green"), (Firmware.PX4, "tab:red")):
        af = airframe(80.0, firmware, 0.0)
        leg = plan_leg_fixed_wing(ws, start, heading, goal, af)
        if firmware is Firmware.ARDUPLANE:
            ax.plot(*leg.path.T, color="tab:blue", lw=2.5, alpha=0.5, label="planned Dubins route")
            ax.plot(*leg.waypoints.T, "k^", ms=5, label="written waypoints (corners)")
        ax.plot(*leg.track.xy.T, color=colour, lw=1, label=f"{firmware.value} flown track")
    ax.set_aspect("equal")
    ax.set_title(f"{name}: R = 80 m (planned at 96 m), clearance 10 m")
    ax.legend(loc="best", fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
