"""A fingerprint of the bench's paths: every planner's routes on every bench map, hashed.

    python benchmarks/fingerprint.py [--maps missions/bench] [--iterations 1500] [--seeds 0,1]

Plans each ``missions/bench/*.json`` map with ``rrt-star``, ``informed-rrt-star``,
``neural-informed-rrt-star`` and ``shortest`` at each seed (the bench's options: no exact floor,
no time budget), and prints one line per run: map, planner, seed, raw and smoothed length
(``float.hex``, so bit for bit) and a sha256 of the raw and smoothed paths' bytes. A last line
hashes them all. A change that must not move the bench's results leaves the output the same:
``diff`` two runs' outputs.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np

from uav_planner.bench.runner import load_maps
from uav_planner.planning.planners import Planner, PlannerOptions

PLANNERS = ("rrt-star", "informed-rrt-star", "neural-informed-rrt-star", "shortest")


def main() -> None:
    """Print the fingerprint lines."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=Path, default=Path("missions/bench"))
    ap.add_argument("--iterations", type=int, default=1500)
    ap.add_argument("--seeds", default="0,1")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    options = PlannerOptions(iterations=args.iterations, exact_floor=False)
    planners = [Planner(name, options) for name in PLANNERS]
    total = hashlib.sha256()
    for m in load_maps(args.maps):
        for planner in planners:
            for seed in seeds:
                r = planner.plan(
                    m.workspace,
                    start=m.query.start,
                    goal=m.query.goal,
                    rng=np.random.default_rng(seed),
                )
                raw = np.ascontiguousarray(r.raw_path, dtype=np.float64)
                smooth = np.ascontiguousarray(r.smoothed_path, dtype=np.float64)
                digest = hashlib.sha256(raw.tobytes() + b"|" + smooth.tobytes()).hexdigest()
                line = (
                    f"{m.name} {planner.name} {seed} {float(r.raw.length_m).hex()} "
                    f"{float(r.smoothed.length_m).hex()} {digest[:16]}"
                )
                total.update(line.encode())
                print(line, flush=True)
    print("all", total.hexdigest())


if __name__ == "__main__":
    main()
