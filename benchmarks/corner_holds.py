"""Corner holds, breaches and length of smoothed routes: ``python benchmarks/corner_holds.py``.

An autopilot turns for the next waypoint once it is within the acceptance radius; where that cut
would enter the clearance the route puts a hold on the waypoint (the vehicle stops there). This
sweeps the bundled missions (``missions/*.plan``) and the 15 benchmark maps
(``missions/bench/``) at a clearance of 2 m and an acceptance radius of 2 m, for the default
planner and ``shortest``, over the mission's own start and goal and ``--pairs`` random ones per
seed, and prints:

- holds: the held interior waypoints over all interior waypoints, in %;
- breaches: routes whose legs, or whose modelled cut track
  (:func:`~uav_planner.planning.waypoints.flown_path` with the holds), leave the free space;
- length: the smoothed route (its waypoints) over the taut route (the raw path shortcut and
  pulled taut), median and worst; and the modelled track the vehicle flies over the taut route;
- short legs: consecutive waypoints closer than the acceptance radius.

``--max-maps N`` sweeps the first N maps only (a quick look); ``--first-seed S`` sweeps seeds
S..S+N-1 instead of 0..N-1 (held-out seeds for choosing parameters; the own pair is seed 0's);
``--cut-ratio X`` sets
:attr:`~uav_planner.planning.smoothing.SmoothingOptions.cut_length_ratio` (the trade of length
for holds).
"""

from __future__ import annotations

import argparse
import statistics
from dataclasses import replace
from pathlib import Path
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.planning.metrics import path_length
from uav_planner.planning.planners import Planner, PlannerOptions
from uav_planner.planning.smoothing import SmoothingOptions
from uav_planner.planning.taut import shortcut, tauten
from uav_planner.planning.waypoints import flown_path

ROOT = Path(__file__).resolve().parents[1]
MAPS = sorted((ROOT / "missions").glob("*.plan")) + sorted(
    (ROOT / "missions" / "bench").glob("*.json")
)
CLEARANCE_M = 2.0
ACCEPTANCE_M = 2.0
PLANNERS = ("neural-informed-rrt-star", "shortest")


Pair: TypeAlias = tuple[ArrayLike, ArrayLike]


def _pairs(ws: Workspace, own: Pair, seed: int, n: int) -> list[Pair]:
    """The mission's own start and goal (seed 0 only) and ``n`` random free pairs far apart."""
    out: list[Pair] = [own] if seed == 0 else []
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = ws.bounds
    span = max(xmax - xmin, ymax - ymin)
    while len(out) < n + (seed == 0):
        p = rng.uniform((xmin, ymin), (xmax, ymax), size=(2, 2))
        if ws.points_free(p).all() and np.hypot(*(p[1] - p[0])) > span / 2:
            out.append((p[0], p[1]))
    return out


def main() -> None:
    """Run the sweep and print one line per planner."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds (0..N-1) per map")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed of the sweep")
    ap.add_argument("--pairs", type=int, default=1, help="random start/goal pairs per seed")
    ap.add_argument("--max-maps", type=int, default=len(MAPS))
    ap.add_argument("--cut-ratio", type=float, default=SmoothingOptions.cut_length_ratio)
    args = ap.parse_args()
    smoothing = SmoothingOptions(acceptance_radius_m=ACCEPTANCE_M, cut_length_ratio=args.cut_ratio)
    for name in PLANNERS:
        interior = holds = breaches = routes = short = failed = 0
        ratios: list[float] = []
        flown: list[float] = []
        for path in MAPS[: args.max_maps]:
            mission = replace(load_mission(path), clearance_m=CLEARANCE_M)
            ws = Workspace.from_mission(mission)
            own = (ws.frame.point_to_local(mission.home), ws.frame.point_to_local(mission.goal))
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                planner = Planner(name, PlannerOptions(smoothing=smoothing), seed=seed)
                for start, goal in _pairs(ws, own, seed, args.pairs):
                    r = planner.plan(ws, start=start, goal=goal)
                    if not r.success:
                        failed += 1
                        continue
                    s = r.smoothed_path
                    routes += 1
                    interior += len(s) - 2
                    holds += len(r.stops)
                    track = flown_path(s, ACCEPTANCE_M, r.stops)
                    breaches += bool(ws.path_violations(s) or ws.path_violations(track))
                    short += int((np.hypot(*np.diff(s, axis=0).T) < ACCEPTANCE_M).sum())
                    taut = path_length(tauten(ws, shortcut(ws, r.raw_path)))
                    ratios.append(path_length(s) / taut)
                    flown.append(path_length(track) / taut)
        print(
            f"{name}: {routes} routes ({failed} unsolved), holds {holds}/{interior} = "
            f"{100 * holds / max(interior, 1):.1f} % of interior waypoints, "
            f"breaches {breaches}, length/taut median {statistics.median(ratios):.4f} "
            f"max {max(ratios):.4f}, flown/taut median {statistics.median(flown):.4f} "
            f"max {max(flown):.4f}, legs < {ACCEPTANCE_M:g} m: {short}"
        )


if __name__ == "__main__":
    main()
