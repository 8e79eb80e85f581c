"""Write the scale set (cities of 4–64 blocks per side, regions of 20 and 50 km) as local maps.

    python benchmarks/make_scale_maps.py [--out out/scale-maps]

One local-map JSON file per entry of :func:`uav_planner.bench.scale.scale_set`, with how long
each took to generate (the check of its workspace included) and its zone and vertex counts.
The files are not committed: they are the same for every run.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from uav_planner.bench.scale import generate_scale_map, scale_set
from uav_planner.io.atomic import write_text


def main() -> None:
    """Generate and write every map of the scale set, one line per map."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/scale-maps"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for entry in scale_set():
        t0 = time.perf_counter()
        doc = generate_scale_map(entry)
        seconds = time.perf_counter() - t0
        path = args.out / f"{entry.name}.json"
        write_text(path, json.dumps(doc, separators=(",", ":")) + "\n")
        vertices = sum(len(z) for z in doc["no_fly"])
        print(
            f"{path}: {len(doc['no_fly'])} zones, {vertices} vertices, generated in {seconds:.2f} s"
        )


if __name__ == "__main__":
    main()
