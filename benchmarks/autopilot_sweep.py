"""Sweep of random missions against the sim's ArduPilot and PX4 personalities, outside CI.

    python benchmarks/autopilot_sweep.py [--flavour ardupilot|px4|both] [--missions 200] [--seed 0]

Each mission is a seeded random local map (:func:`uav_planner.bench.mapgen.generate_map`: sparse,
medium or dense fields of convex and concave zones, with a clearance of 2 m), planned with
``informed-rrt-star``, then uploaded to a fresh simulated vehicle of the personality (mission,
fence and rally; the fence fitted with ``--fence-near-route`` 60 m when the whole fence does not
fit the flavour's storage), verified, armed, started and flown to the end at 500× time, and the
streamed track is checked exactly against the fence and every zone's clearance
(:func:`uav_planner.sim.flight.check_flight`).

Counts per personality:

- ``flown``: missions uploaded, verified and flown to the end; ``no path``: the planner found none;
  ``refused``: the vehicle or the fit refused (each reason is printed);
- ``breaches``: flights with a streamed leg outside the free space (want 0);
- ``false verified``: verifications that passed although the vehicle holds something else. Two
  ways: (1) after each verified upload, the held mission is compared with the route by an
  independent check (commands in order, positions to 1e-7°, altitudes to 1 cm); (2) each mission
  is uploaded once more to a vehicle whose personality corrupts one stored item at random (a
  position moved by 2e-7°, an altitude off by 0.5 m, a hold time of 1 s, a frame from relative to
  absolute, a command changed, a fence vertex moved, a rally altitude off by 3 m), and that upload
  must fail verification (want 0 passing).

Exit status 1 if there was any breach or false verification.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

from uav_planner.autopilots import ARDUPILOT_SITL, PX4_SITL, storage
from uav_planner.bench.mapgen import generate_map
from uav_planner.errors import MavlinkError, MavlinkResult, UavPlannerError
from uav_planner.io.localmap import parse_local_map
from uav_planner.items import RouteStyle, fence_items, rally_items
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_plan
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.planning.planners import Planner
from uav_planner.planning.result import PlanResult
from uav_planner.sim.flight import check_flight
from uav_planner.sim.personalities import PX4, ArduPilot, Personality
from uav_planner.sim.vehicle import SimConfig, SimVehicle
from uav_planner.vocabulary import Command, Frame, MissionType

DENSITIES = ("sparse", "medium", "dense")
CLEARANCE_M = 2.0
NEAR_ROUTE_M = 60.0
SEED_BASE = 7_000_000
"""Map seeds start here, apart from the benchmark and training seeds of the map generator."""


def _random_mission(seed: int) -> Mission:
    """A random map with a 2 m clearance and a rally point near home (its altitude not whole)."""
    doc = generate_map(SEED_BASE + seed, DENSITIES[seed % 3])
    doc["clearance_m"] = CLEARANCE_M
    mission = parse_local_map(Path(doc["name"]), doc)
    rng = np.random.default_rng(seed)
    lat, lon = mission.home
    rally = (lat + rng.uniform(-2e-5, 2e-5), lon + rng.uniform(-2e-5, 2e-5), rng.uniform(15, 40))
    return replace(mission, rally=(rally,))


class _CorruptOne:
    """Mixin of a personality that stores item ``target`` of each upload wrongly."""

    rng: np.random.Generator
    target = -1
    seen = 0
    what = ""

    def store(self, item: MissionItem, mt: int) -> MissionItem:
        stored: MissionItem = super().store(item, mt)  # type: ignore[misc]
        k, self.seen = self.seen, self.seen + 1
        if k != self.target:
            return stored
        self.what, bad = _corrupt(stored, mt, self.rng)
        return bad


class _BadArduPilot(_CorruptOne, ArduPilot):
    pass


class _BadPX4(_CorruptOne, PX4):
    pass


def _corrupt(item: MissionItem, mt: int, rng: np.random.Generator) -> tuple[str, MissionItem]:
    """One wrong way of storing ``item``: what it is, and the item stored."""
    if mt == MissionType.FENCE:
        return "fence vertex moved", replace(item, x=item.x + 2)
    if mt == MissionType.RALLY:
        return "rally altitude", replace(item, z=item.z + 3.0)
    choices = ["command"]
    if item.has_position:
        choices += ["position", "altitude", "frame"]
    if item.command == Command.NAV_WAYPOINT:
        choices.append("hold")
    what = choices[int(rng.integers(len(choices)))]
    if what == "position":
        return what, replace(item, y=item.y + 2)
    if what == "altitude":
        return what, replace(item, z=item.z + 0.5)
    if what == "frame":
        relative = item.frame in (Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT)
        return what, replace(item, frame=Frame.GLOBAL if relative else Frame.GLOBAL_RELATIVE_ALT)
    if what == "hold":
        return what, replace(item, param1=item.param1 + 1.0)
    other = (
        Command.NAV_LOITER_UNLIM
        if item.command != Command.NAV_LOITER_UNLIM
        else Command.NAV_WAYPOINT
    )
    return what, replace(item, command=other)


def _held_differs(held: list[MissionItem], sent: list[MissionItem], flavour: Flavour) -> str | None:
    """An independent check of what the vehicle holds against the route (None: the same)."""
    first = 1 if flavour is Flavour.ARDUPILOT else 0
    if [h.command for h in held[first:]] != [s.command for s in sent[first:]]:
        return "commands"
    for h, s in zip(held[first:], sent[first:], strict=True):
        if s.has_position and (h.x, h.y) != (s.x, s.y):
            return "position"
        if s.has_position and abs(h.z - s.z) > 0.01 + 1e-6:
            return "altitude"
    return None


def _home(mission: Mission) -> tuple[float, float, float]:
    return (mission.home[0], mission.home[1], mission.home_amsl_m)


def _fly(result: PlanResult, flavour: Flavour, counts: Counter[str]) -> None:
    """Upload (fitting the fence if need be), verify, check what is held, fly and check the track."""
    mission = result.mission
    fits = storage(flavour).fence_room(fence_items(mission)) is None
    near = None if fits else NEAR_ROUTE_M
    config = SimConfig(
        flavour=flavour,
        home=_home(mission),
        time_scale=500.0,
        speed_m_s=15.0,
        position_rate_hz=100.0,
    )
    with (
        SimVehicle("udpin:127.0.0.1:0", config) as sim,
        connect(sim.client_url, timeout_s=5) as vehicle,
    ):
        sent = upload_plan(vehicle, result, fence_near_route_m=near)
        counts["fence fitted"] += near is not None
        wrong = _held_differs(
            sim.items(0), result.mission_items(style=RouteStyle(flavour=flavour)), flavour
        )
        if wrong is not None:
            counts["false verified"] += 1
            print(f"  FALSE VERIFIED: the vehicle holds another {wrong}")
        vehicle.arm()
        vehicle.start_mission()
        flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=60)
    check = check_flight(flight, result.workspace)
    counts["flown"] += 1
    if not check.ok:
        counts["breaches"] += 1
        print(f"  BREACH on legs {list(check.violations)}")


def _corrupted_upload(
    result: PlanResult, flavour: Flavour, rng: np.random.Generator, counts: Counter[str]
) -> None:
    """Upload to a vehicle that stores one item wrongly: the verification must fail."""
    mission = result.mission
    room = storage(flavour)
    sets = [(MissionType.MISSION, result.mission_items(style=RouteStyle(flavour=flavour)))]
    if room.fence_room(fence_items(mission)) is None:
        sets.append((MissionType.FENCE, fence_items(mission)))
    sets.append((MissionType.RALLY, rally_items(mission)))
    sets = [(t, its) for t, its in sets if its]
    mt, items = sets[int(rng.integers(len(sets)))]
    bad: _CorruptOne = (
        _BadArduPilot(_home(mission), ARDUPILOT_SITL)
        if flavour is Flavour.ARDUPILOT
        else _BadPX4(_home(mission), PX4_SITL)
    )
    bad.rng = rng
    # Not ArduPilot's mission item 0: it answers that with its home, whatever it stored.
    low = 1 if flavour is Flavour.ARDUPILOT and mt == MissionType.MISSION else 0
    bad.target = int(rng.integers(low, len(items)))
    config = SimConfig(flavour=flavour, home=_home(mission))
    rules: Personality = bad  # type: ignore[assignment]
    with (
        SimVehicle("udpin:127.0.0.1:0", config, rules=rules) as sim,
        connect(sim.client_url, timeout_s=5) as vehicle,
    ):
        try:
            vehicle.upload(items, mt)
        except MavlinkError as e:
            caught = e.result is MavlinkResult.VERIFY_MISMATCH
            counts["corruptions caught"] += caught
            if not caught:
                print(f"  a corrupted upload failed otherwise: {e}")
            return
    counts["false verified"] += 1
    print(f"  FALSE VERIFIED: a stored {bad.what} corruption passed the verification")


def sweep(flavour: Flavour, missions: int, seed: int) -> Counter[str]:
    """Run the sweep for one personality; the counts."""
    counts: Counter[str] = Counter()
    planner = Planner("informed-rrt-star", iterations=1500, seed=seed)
    rng = np.random.default_rng([seed, 1 if flavour is Flavour.ARDUPILOT else 2])
    for k in range(missions):
        try:
            mission = _random_mission(seed * 100_000 + k)
            result = planner.plan(mission)
        except UavPlannerError as e:
            counts["no mission"] += 1
            print(f"  mission {k}: {e}")
            continue
        if not result.success:
            counts["no path"] += 1
            continue
        try:
            _fly(result, flavour, counts)
        except UavPlannerError as e:
            counts["refused"] += 1
            print(f"  mission {k} ({mission.name}): {e}")
        _corrupted_upload(result, flavour, rng, counts)
    return counts


def main(argv: list[str] | None = None) -> int:
    """Run the sweep; exit status 1 on any breach or false verification."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--flavour", choices=["ardupilot", "px4", "both"], default="both")
    parser.add_argument("--missions", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    flavours = list(Flavour) if args.flavour == "both" else [Flavour(args.flavour)]
    bad = 0
    for flavour in flavours:
        t0 = time.monotonic()
        counts = sweep(flavour, args.missions, args.seed)
        spent = time.monotonic() - t0
        shown = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        print(f"{flavour.value}: {args.missions} missions in {spent:.0f} s: {shown}")
        print(
            f"{flavour.value}: breaches {counts['breaches']}, false verified {counts['false verified']}"
        )
        bad += counts["breaches"] + counts["false verified"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
