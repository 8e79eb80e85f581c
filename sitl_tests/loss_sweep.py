"""Success rate of seeded uploads (with read-back) over a lossy link to the simulated vehicle.

Not a test: a measurement. Each run starts a vehicle whose link loses ``--loss`` of the packets
each way (and duplicates ``--duplicate``), uploads a mission of ``--items`` items with verify,
and counts it a success if it completes and the vehicle holds exactly the uploaded items. A
failure must be a MavlinkError, and the vehicle must then hold the old (empty) mission or the
whole new one, never part of it; anything else stops the sweep.

    PYTHONPATH=$PWD python sitl_tests/loss_sweep.py --loss 0.2 0.4 --runs 100
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter

import numpy as np
from sitl_helpers import ROOT, held_as_sent, straight_route

from uav_planner.errors import MavlinkError
from uav_planner.io import load_mission
from uav_planner.mavlink.discovery import connect
from uav_planner.mission import Flavour
from uav_planner.sim.faults import Faults
from uav_planner.sim.vehicle import SimConfig, SimVehicle


def sweep(
    loss: float, runs: int, n_items: int, duplicate: float, step_timeout_s: float, retries: int
) -> dict[str, object]:
    """Run ``runs`` seeded uploads at ``loss`` and return the tallies."""
    mission = load_mission(ROOT / "missions" / "bench" / "sparse_1.json")
    items = straight_route(mission, n_items - 3, Flavour.ARDUPILOT)  # + home, takeoff, land
    assert len(items) == n_items
    outcomes: Counter[str] = Counter()
    examples: dict[str, str] = {}
    seconds: list[float] = []
    for seed in range(runs):
        faults = Faults.loss(loss, duplicate=duplicate)
        sim = SimVehicle("udpin:127.0.0.1:0", SimConfig(faults=faults, seed=seed)).start()
        start = time.monotonic()
        try:
            with connect(
                sim.client_url, timeout_s=10, step_timeout_s=step_timeout_s, retries=retries
            ) as vehicle:
                vehicle.upload(items, verify=True)
            outcome = "ok"
        except MavlinkError as e:
            outcome = e.result.name
            examples.setdefault(outcome, f"seed {seed}: {e}")
        finally:
            seconds.append(time.monotonic() - start)
            sim.stop()
        held = sim.items(0)
        whole = held_as_sent(held, items, Flavour.ARDUPILOT)
        if outcome == "ok" and not whole:
            raise SystemExit(
                f"seed {seed}: upload reported success but the vehicle holds {len(held)} other items"
            )
        if not whole and held:
            raise SystemExit(
                f"seed {seed}: partial mission of {len(held)} items left on the vehicle"
            )
        outcomes[outcome] += 1
    return {
        "loss_each_way": loss,
        "duplicate": duplicate,
        "runs": runs,
        "items": n_items,
        "step_timeout_s": step_timeout_s,
        "retries": retries,
        "success_rate": outcomes["ok"] / runs,
        "outcomes": dict(outcomes),
        "first_error_of_each_kind": examples,
        "median_s": round(float(np.median(seconds)), 3),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loss", type=float, nargs="+", default=[0.2, 0.4])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--items", type=int, default=30)
    parser.add_argument("--duplicate", type=float, default=0.0)
    parser.add_argument(
        "--step-timeout",
        type=float,
        default=0.05,
        help="seconds per protocol step (1.5 on real links; short here so that 100 runs take minutes)",
    )
    parser.add_argument("--retries", type=int, default=5)
    args = parser.parse_args()
    for loss in args.loss:
        print(
            json.dumps(
                sweep(loss, args.runs, args.items, args.duplicate, args.step_timeout, args.retries)
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
