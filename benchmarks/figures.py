"""The README's figures: ``python benchmarks/figures.py [--out docs]``.

- ``fig1_comparison.png``: the paper's Fig. 1 on benchmark map ``dense_2``: the trees, samples and
  paths of RRT*, Neural RRT* and Neural Informed RRT* (1000 iterations, seed 0) and all final
  paths;
- ``demo.png``: the demo's route on ``missions/default.plan`` (as ``uav-planner demo`` plots it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_planner.io import load_mission
from uav_planner.planning.planners import Planner
from uav_planner.viz.plot import plot_comparison, plot_plan

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    """Plan ``--map`` with three planners and the demo mission; write both PNGs to ``--out``.

    Prints each planner's raw path length (metres), planning time (ms) and success.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    parser.add_argument("--map", default="dense_2")
    args = parser.parse_args()
    mission = load_mission(ROOT / "missions" / "bench" / f"{args.map}.json")
    names = ("rrt-star", "neural-rrt-star", "neural-informed-rrt-star")
    results = {n: Planner(n, seed=0).plan(mission) for n in names}
    plot_comparison(
        results,
        args.out / "fig1_comparison.png",
        title=f"{args.map}: 1000 iterations, step 10, radius 10",
    )
    demo = load_mission(ROOT / "missions" / "default.plan")
    plot_plan(Planner("neural-informed-rrt-star", seed=0).plan(demo), args.out / "demo.png")
    for n, r in results.items():
        print(
            f"{n}: {r.raw.length_m:.1f} m raw, {1000 * r.planning_time_s:.1f} ms, success {r.success}"
        )


if __name__ == "__main__":
    main()
