"""The exact planner's navigation mesh against its size, and ``plan --planner shortest`` end to end.

    python benchmarks/mesh_bench.py [--runs 5] [--blocks 8,16,32,64] [--shapely]
                                    [--cli-blocks 64] [--cli-runs 3] [--root DIR ...]

For each scale-set city of ``--blocks`` blocks per side (64: the 3.84 km city), the free space's
vertex count and the medians over ``--runs`` of :func:`~uav_planner.geometry.navmesh.build_mesh`
on the planners' free space (wall and CPU seconds), with the time per 1000 vertices, so that its
growth shows; ``--shapely`` adds shapely's constrained Delaunay triangulation alone, as before.
Then ``python -m uav_planner plan CITY.json --planner shortest --out TMP/x.plan`` on the city of
``--cli-blocks``, in a fresh process ``--cli-runs`` times per checkout (``--root``, default this
one; several run in turn, run by run, so that a busy machine slows them alike), after one untimed
run that fills numba's cache: wall and CPU (user + system) medians.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import shapely
from child_time import timed_run

from uav_planner.bench.scale import BLOCK_PITCH_M, scale_set
from uav_planner.bench.scale import city as make_city
from uav_planner.geometry.navmesh import build_mesh
from uav_planner.geometry.workspace import Workspace

ROOT = Path(__file__).resolve().parents[1]


def _city(blocks: int) -> dict[str, Any]:
    entry = next(e for e in scale_set() if e.kind == "city" and int(e.size) == blocks)
    return make_city(blocks, entry.seed, name=entry.name)


def _timed(work: Callable[[], object], runs: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``work()`` over ``runs`` calls."""
    walls, cpus = [], []
    for _ in range(runs):
        c0, w0 = time.process_time(), time.perf_counter()
        work()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def mesh_table(blocks: list[int], runs: int, with_shapely: bool) -> None:
    """Print the mesh time of each city, one row per size."""
    print(
        "| city | zone vertices | free-space vertices | polygons | mesh wall s | mesh CPU s "
        "| CPU ms per 1000 vertices |" + (" shapely CDT wall s |" if with_shapely else "")
    )
    print("|---|---|---|---|---|---|---|" + ("---|" if with_shapely else ""))
    for k in blocks:
        doc = _city(k)
        ws = Workspace.from_local(
            shapely.Polygon(doc["fence"]),
            [shapely.Polygon(z) for z in doc["no_fly"]],
            clearance_m=doc["clearance_m"],
        )
        free = ws.planning_free
        shapely.prepare(free)
        rings = shapely.get_rings(shapely.get_parts(free))
        vertices = len(shapely.get_coordinates(free)) - len(rings)
        mesh = build_mesh(free)  # compiles (or loads) the kernels once, untimed
        wall, cpu = _timed(functools.partial(build_mesh, free), runs)
        zone_vertices = sum(len(z) for z in doc["no_fly"])
        row = f"| {k * BLOCK_PITCH_M / 1000:g} km ({k}×{k}) | {zone_vertices} | {vertices} "
        row += f"| {mesh.polygons} | {wall:.3f} | {cpu:.3f} | {1e6 * cpu / vertices:.2f} |"
        if with_shapely:
            cdt, _ = _timed(
                functools.partial(shapely.constrained_delaunay_triangles, free), max(1, runs // 2)
            )
            row += f" {cdt:.3f} |"
        print(row, flush=True)


def time_plan(root: Path, mission: Path, out: Path) -> tuple[float, float]:
    """Wall and CPU seconds one ``plan --planner shortest`` process takes (it must succeed)."""
    command = [sys.executable, "-m", "uav_planner", "plan", str(mission), "--planner", "shortest"]
    command += ["--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(root)}
    wall, cpu, run = timed_run(command, env, root)
    run.check_returncode()
    return wall, cpu


def cli_table(blocks: int, runs: int, roots: list[Path]) -> None:
    """Print the end-to-end wall and CPU medians of each checkout."""
    with tempfile.TemporaryDirectory() as tmp:
        mission = Path(tmp) / f"city_{blocks}.json"
        mission.write_text(json.dumps(_city(blocks)))
        out = Path(tmp) / "x.plan"
        for root in roots:
            time_plan(root, mission, out)  # fills numba's cache for this checkout
        times: dict[Path, list[tuple[float, float]]] = {root: [] for root in roots}
        for _ in range(runs):
            for root in roots:
                times[root].append(time_plan(root, mission, out))
    print(f"\n`plan city_{blocks}.json --planner shortest --out x.plan`, {runs} runs:")
    for root, rows in times.items():
        walls = ", ".join(f"{w:.2f}" for w, _ in rows)
        print(
            f"{root}: wall median {statistics.median(w for w, _ in rows):.2f} s ({walls}), "
            f"CPU median {statistics.median(c for _, c in rows):.2f} s"
        )


def main() -> None:
    """Print the mesh table, then the end-to-end times."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--blocks", default="8,16,32,64", help="city sizes, blocks per side")
    parser.add_argument("--shapely", action="store_true", help="also time shapely's CDT")
    parser.add_argument("--cli-blocks", type=int, default=64, help="0: no end-to-end run")
    parser.add_argument("--cli-runs", type=int, default=3)
    parser.add_argument("--root", type=Path, action="append", help="checkout to run the CLI of")
    args = parser.parse_args()
    mesh_table([int(k) for k in args.blocks.split(",")], args.runs, args.shapely)
    if args.cli_blocks:
        cli_table(args.cli_blocks, args.cli_runs, args.root or [ROOT])


if __name__ == "__main__":
    main()
