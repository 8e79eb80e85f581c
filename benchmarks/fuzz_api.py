"""Fuzz sweep of the Python API with hostile values, and of in-flight replanning, outside CI.

    nice -n 10 python benchmarks/fuzz_api.py [--seed 23] [--inputs 2000] [--limit 20]

Two surfaces, ``--inputs`` seeded cases each, every case under :func:`time_limit.time_limit`:

- **api**: one hostile call among ``Workspace.from_local`` (fences, zones and circles with NaN,
  infinite, huge, negative, degenerate and bow-tie values, clearances of the same), ``add_zone``,
  ``Planner(...)`` with hostile options, ``Planner.plan`` with hostile start and goal,
  ``Replanner(...)`` with hostile options, ``route_items`` with hostile waypoints and altitudes,
  and ``LocalFrame.to_geo`` / ``to_local`` with hostile coordinates.
- **flight**: a :class:`~uav_planner.planning.replan.Replanner` over the bundled default
  mission, fed a seeded run of zone changes (circles and rings: across the route, degenerate,
  huge, far away, covering the fence) and vehicle positions (on the route, off it, outside the
  fence, far away, latitude 95°, NaN) with random current items; every ``Replan`` it returns is
  checked again by the independent item check (``check_items``) against the mission's fence and
  every zone it holds, in WGS84.

Counts: *clean* is a :class:`~uav_planner.errors.UavPlannerError` with one printable line; *ok*
a call that returned; a *traceback* any other exception; a *hang* a case over the limit; *unsafe*
a returned replan whose items the independent check refuses. Peak memory is the process's.
Exit status 1 if any traceback, hang or unsafe result occurred.
"""

from __future__ import annotations

import argparse
import math
import random
import resource
import sys
import traceback
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from time_limit import Hung, time_limit

import uav_planner as up
from uav_planner.errors import UavPlannerError
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_items
from uav_planner.items import fence_items
from uav_planner.planning.replan import NoRoute, Replan

ROOT = Path(__file__).resolve().parents[1]
MISSION = up.load_mission(ROOT / "missions" / "default.plan")
HOSTILE = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e154, -1.0, 0.0, 1e-300, 5e6, 1e12]
PLANNERS = ["rrt-star", "informed-rrt-star", "shortest"]


def _num(rng: random.Random, typical: float, spread: float) -> float:
    """A typical value, or one of :data:`HOSTILE` one time in three."""
    if rng.random() < 1 / 3:
        return rng.choice(HOSTILE)
    return typical + rng.uniform(-spread, spread)


def _ring(rng: random.Random, scale: float = 200.0) -> list[tuple[float, float]]:
    kind = rng.randrange(6)
    if kind == 0:  # three equal points
        p = (_num(rng, 100, scale), _num(rng, 100, scale))
        return [p, p, p]
    if kind == 1:  # a bow-tie
        return [(0.0, 0.0), (scale, scale), (scale, 0.0), (0.0, scale)]
    if kind == 2:  # collinear
        return [(0.0, 0.0), (scale / 2, 0.0), (scale, 0.0)]
    n = rng.randrange(3, 9)
    cx, cy, r = _num(rng, 100, scale), _num(rng, 100, scale), abs(_num(rng, 20, 15))
    return [
        (cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n))
        for k in range(n)
    ]


def _zone(rng: random.Random) -> Any:
    if rng.random() < 0.5:
        return ((_num(rng, 100, 150), _num(rng, 100, 150)), _num(rng, 10, 8))
    ring = _ring(rng)
    if rng.random() < 0.5:  # a shapely polygon, where shapely builds one (the caller's part)
        try:
            return shapely.Polygon(ring)
        except shapely.errors.GEOSException:
            pass
    return ring


def _workspace(rng: random.Random) -> up.Workspace:
    side = _num(rng, 224, 100)
    zones = [_zone(rng) for _ in range(rng.randrange(0, 6))]
    return up.Workspace.from_local(
        shapely.box(0.0, 0.0, side, side) if math.isfinite(side) else shapely.box(0, 0, 1, 1),
        zones,
        clearance_m=_num(rng, 1.0, 1.0),
    )


def _api_case(rng: random.Random) -> Callable[[], object]:
    """One hostile API call, built from the seed, to run under the time limit."""
    kind = rng.randrange(7)
    if kind == 0:
        return lambda: _workspace(rng)
    if kind == 1:

        def add() -> object:
            ws = up.Workspace.from_local(shapely.box(0, 0, 224, 224), [], clearance_m=1.0)
            return ws.add_zone(_zone(rng))

        return add
    if kind == 2:
        options = {
            "iterations": rng.choice([0, -1, 10**12, 100, 2**63]),
            "time_budget_s": rng.choice([None, -1.0, math.nan, 1e-12, 0.05]),
            "alpha": rng.choice([0.5, 2.0, math.nan, -1.0]),
            "rewire_radius_m": rng.choice([None, "auto", "x", -1.0, math.inf]),
            "step_m": rng.choice([None, 0.0, math.nan, 1e300, 5.0]),
        }
        return lambda: up.Planner(rng.choice(PLANNERS), **options)  # type: ignore[arg-type]
    if kind == 3:

        def plan() -> object:
            ws = up.Workspace.from_local(shapely.box(0, 0, 224, 224), [], clearance_m=1.0)
            planner = up.Planner(rng.choice(PLANNERS), iterations=200, seed=0)
            start = (_num(rng, 10, 5), _num(rng, 10, 5))
            goal = (_num(rng, 200, 5), _num(rng, 200, 5))
            return planner.plan(ws, start=start, goal=goal)

        return plan
    if kind == 4:
        lookahead, altitude, radius = (_num(rng, 1.0, 1.0), _num(rng, 30, 10), _num(rng, 2, 1))
        return lambda: up.Replanner(
            MISSION,
            up.Planner("rrt-star", iterations=200),
            lookahead_s=lookahead,
            altitude_m=altitude,
            style=up.RouteStyle(acceptance_radius_m=radius),
        )
    if kind == 5:
        wp = [(_num(rng, 47.398, 0.001), _num(rng, 8.546, 0.001)) for _ in range(3)]
        mission = up.Mission(
            "m", (47.398, 8.546), (47.399, 8.547), altitude_m=_num(rng, 30.0, 10.0)
        )
        return lambda: up.route_items(
            wp, mission, style=up.RouteStyle(acceptance_radius_m=_num(rng, 2.0, 1.0))
        )
    frame = LocalFrame(_num(rng, 47.0, 40.0), _num(rng, 8.0, 170.0), _num(rng, 400, 300))
    pts = np.array([[_num(rng, 0, 1e6), _num(rng, 0, 1e6)] for _ in range(4)])
    return lambda: (frame.to_geo(pts), frame.to_local(pts))


class _Flight:
    """A replanner over the default mission and the zones it holds, in WGS84."""

    def __init__(self) -> None:
        self.planner = up.Planner("rrt-star", iterations=1500, seed=0, time_budget_s=0.3)
        self.replanner = up.Replanner(MISSION, self.planner)
        self.frame = self.replanner.workspace.frame
        self.zones: dict[int, up.GeoCircle | tuple[tuple[float, float], ...]] = {}

    def step(self, rng: random.Random) -> Replan | NoRoute | int | None:
        """A zone change or a replan; a replan's items are checked again independently."""
        home = np.array(self.frame.point_to_local(MISSION.home))
        goal = np.array(self.frame.point_to_local(MISSION.goal))
        if rng.random() < 0.3:
            if self.zones and rng.random() < 0.3:
                zid = rng.choice(list(self.zones))
                self.replanner.remove_zone(zid)
                del self.zones[zid]
                return None
            on = home + rng.random() * (goal - home)
            kind = rng.randrange(4)
            if kind == 0:
                center = tuple(
                    self.frame.to_geo(on + np.array([rng.uniform(-40, 40), rng.uniform(-40, 40)]))
                )
                zone: Any = up.GeoCircle((center[0], center[1]), _num(rng, 15.0, 10.0))
            elif kind == 1:
                ring = np.array(_ring(rng, 30.0)) + on - 100.0
                zone = tuple(tuple(p) for p in self.frame.to_geo(ring))
            elif kind == 2:  # far away, or huge
                zone = up.GeoCircle((_num(rng, -30, 50), _num(rng, 100, 70)), _num(rng, 50, 40))
            else:  # covering the fence
                zone = up.GeoCircle(MISSION.home, rng.choice([5e3, 1e5, 1e154, math.nan]))
            zid = self.replanner.add_zone(zone)
            self.zones[zid] = zone
            return zid
        kind = rng.randrange(5)
        if kind <= 1:
            at = (
                home
                + rng.random() * (goal - home)
                + np.array([rng.uniform(-30, 30), rng.uniform(-30, 30)])
            )
            lat, lon = self.frame.to_geo(at)
        elif kind == 2:  # outside the fence, near or far
            lat, lon = self.frame.to_geo(home + rng.choice([300.0, 3e3, 3e5]) * np.ones(2))
        elif kind == 3:
            lat, lon = rng.choice([(95.0, 8.0), (math.nan, 8.5), (0.0, 0.0), (-47.4, -171.5)])
        else:
            lat, lon = MISSION.home
        airborne = rng.random() < 0.8
        out = self.replanner.replan(
            (float(lat), float(lon)), airborne=airborne, current_seq=rng.choice([None, 0, 1, 50])
        )
        if isinstance(out, Replan):
            # From where the new route starts (the vehicle's position after the look-ahead), or,
            # for a vehicle held in a clearance, from the end of its exit leg (the route's start;
            # the exit leg is checked on its own terms); on the ground, from the take-off.
            lat0, lon0 = self.frame.to_geo(out.path[0])
            check_items(
                out.items,
                fence_items(MISSION),
                zones=list(self.zones.values()),
                clearance_m=MISSION.clearance_m,
                start=(float(lat0), float(lon0)) if airborne and out.exit is None else None,
                current=out.current if airborne else 0,
            )
        return out


def _printable(text: str) -> bool:
    return "\n" not in text and all(c.isprintable() for c in text)


def main() -> int:
    """Run both surfaces and print one table; exit 1 on a traceback, hang or unsafe result."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--inputs", type=int, default=2000)
    ap.add_argument("--limit", type=float, default=20.0, help="seconds per case")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rows = []
    bad = 0
    for surface in ("api", "flight"):
        rng = random.Random(f"{args.seed}-{surface}")
        counts: Counter[str] = Counter()
        flight = _Flight() if surface == "flight" else None
        examples: dict[str, str] = {}
        for i in range(args.inputs):
            try:
                with time_limit(args.limit):
                    if flight is not None:
                        if i % 50 == 0:  # a fresh flight now and then: zones pile up otherwise
                            flight = _Flight()
                        out = flight.step(rng)
                        counts["noroute" if isinstance(out, NoRoute) else "ok"] += 1
                    else:
                        _api_case(rng)()
                        counts["ok"] += 1
            except UavPlannerError as e:
                if surface == "flight" and "safety check failed" in str(e):
                    # Refused by the independent check: this script's, or the replanner's own
                    # ("nothing was sent"): either way the planner made items that are unsafe.
                    counts["unsafe"] += 1
                    examples.setdefault("unsafe", str(e))
                else:
                    counts["clean" if _printable(str(e)) else "raw"] += 1
            except Hung:
                counts["hang"] += 1
            except Exception:  # a bug: the API's failures are typed errors
                counts["traceback"] += 1
                examples.setdefault("traceback", traceback.format_exc(limit=3))
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        bad += counts["traceback"] + counts["hang"] + counts["unsafe"] + counts["raw"]
        rows.append((surface, counts, peak))
        for kind, text in examples.items():
            print(f"{surface} {kind} example:\n{text}", file=sys.stderr)
    print(
        "| surface | inputs | returned | no route | clean errors | tracebacks | hangs | "
        "unsafe | raw | peak MiB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for surface, c, peak in rows:
        print(
            f"| {surface} | {args.inputs} | {c['ok']} | {c['noroute']} | {c['clean']} | "
            f"{c['traceback']} | {c['hang']} | {c['unsafe']} | {c['raw']} | {peak:.0f} |"
        )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
