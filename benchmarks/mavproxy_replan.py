"""In-flight replanning through a stock MAVProxy: latency, and a sweep of random zone insertions.

    python benchmarks/mavproxy_replan.py [--insertions 50] [--inside-every 5] [--flavour ardupilot]
        [--missions default,harbour,farmland] [--seed 0]

For each bundled mission (default, harbour, farmland): a simulated vehicle of the flavour at the
mission's home (in this process), and a stock MAVProxy, headless, with ``module load
uav_planner.mavproxy``: ``fence load`` of the mission's fence (cut to what the vehicle stores),
``uavplan goal / plan / upload``, ``replan on``, arm, start. While it flies, zones are added
across the route ahead (``uavplan zone add``: circles of 5–25 m radius, or rectangles of 8–36 m
sides, turned at random, centred on the route at least 1.5 s of flight ahead; every fifth is
instead a circle of 5–15 m dropped beside the vehicle, half its clearance over it), and each is
removed again once its replan is in (a removal is a zone change too). At the goal the vehicle
is sent back to the start, until every insertion is done.

Counted per mission:

- outcomes of the insertions: replanned (a verified upload), no route (the console's one-line
  reason; the vehicle is told to loiter and is restarted once the zone is gone), error;
- for the zones dropped on the vehicle: how many times it got into the clearance, or deeper into
  it, after the verified upload (by more than 5 cm: the sampling), and how soon it was out;
- breaches: insertions ahead whose streamed track, from the command to the zone's removal, enters
  the inserted zone's clearance, and any position over the whole flight that enters the clearance
  of a fence zone (checked exactly by the route checker on the legs between positions);
- latency: from typing the command to the console line of the verified upload, median and worst
  of the first 20 insertions, and of every zone change.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from shapely.geometry import Point, Polygon

from uav_planner.autopilots import storage
from uav_planner.geometry.fence_fit import fit_fence
from uav_planner.geometry.workspace import Workspace
from uav_planner.geometry.zones import Zone
from uav_planner.io import load_mission
from uav_planner.io.wpl import write_wpl
from uav_planner.items import fence_items
from uav_planner.mavproxy.headless import Session, Stream
from uav_planner.mission import Flavour, GeoCircle, Mission
from uav_planner.planning.planners import Planner
from uav_planner.shipped import shipped_path
from uav_planner.sim.vehicle import SimConfig, SimVehicle

MISSIONS = ("default", "harbour", "farmland")
_OUTCOME = (
    r"uavplan: (replanned and uploaded .* ([\d.]+) s from the zone change \(planning ([\d.]+) s\)"
    r"|no route: .*|error: .*)"
)


@dataclass
class Tally:
    """What one mission's sweep counted."""

    mission: str
    outcomes: dict[str, int] = field(default_factory=lambda: {"replanned": 0, "no route": 0})
    errors: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    breaches: int = 0
    fence_breaches: int = 0
    insert_latency: list[float] = field(default_factory=list)
    all_latency: list[float] = field(default_factory=list)
    planning: list[float] = field(default_factory=list)
    legs: int = 0
    exits: int = 0
    deeper: int = 0
    deepest: float = 0.0
    """Most metres a vehicle got into (deeper into) a dropped zone's clearance after the upload."""
    left: list[float] = field(default_factory=list)
    """Seconds from a verified upload to out of the clearance, for zones dropped on the vehicle."""


def _route_ahead(sim: SimVehicle, ws: Workspace, here: np.ndarray) -> tuple[np.ndarray, float]:
    """The vehicle's stored route (local metres) and how far along it the vehicle is."""
    track = np.array([(it.lat, it.lon) for it in sim.items() if it.has_position])
    route = ws.frame.to_local(track)
    seg = np.diff(route, axis=0)
    lengths = np.hypot(*seg.T)
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    best, at = np.inf, 0.0
    for i, (a, d, n) in enumerate(zip(route[:-1], seg, lengths, strict=True)):
        t = 0.0 if n == 0 else float(np.clip((here - a) @ d / n**2, 0.0, 1.0))
        dist = float(np.hypot(*(a + t * d - here)))
        if dist < best:
            best, at = dist, cum[i] + t * n
    return np.column_stack([route, cum]), at


def _zone_command(
    rng: np.random.Generator, ws: Workspace, route: np.ndarray, at: float, ahead_min: float
) -> tuple[str, GeoCircle | tuple[tuple[float, float], ...]] | None:
    """A random zone across the route ahead, as a console command, or None if none fits."""
    size = float(rng.uniform(5.0, 25.0))
    lo, hi = at + ahead_min + size, route[-1, 2] - size - ws.clearance_m - 15.0
    if hi <= lo:
        return None
    s = float(rng.uniform(lo, hi))
    c = np.array([np.interp(s, route[:, 2], route[:, k]) for k in range(2)])
    if rng.random() < 0.6:
        lat, lon = ws.frame.to_geo(c[None])[0]
        zone = GeoCircle((float(lat), float(lon)), size)
        return f"uavplan zone add circle {lat:.8f} {lon:.8f} {size:.2f}", zone
    half = rng.uniform(4.0, 18.0, size=2)
    turn = rng.uniform(0, np.pi)
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half @ rot.T + c
    ring = tuple((float(a), float(b)) for a, b in ws.frame.to_geo(corners))
    return "uavplan zone add polygon " + " ".join(f"{a:.8f},{b:.8f}" for a, b in ring), ring


def _beside(
    rng: np.random.Generator, ws: Workspace, route: np.ndarray, at: float
) -> tuple[str, GeoCircle]:
    """A circle beside the vehicle whose clearance holds it (the vehicle halfway into it)."""
    size = float(rng.uniform(5.0, 15.0))
    s = np.array([at, at + 1.0])
    a, b = (np.array([np.interp(v, route[:, 2], route[:, k]) for k in range(2)]) for v in s)
    heading = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)
    side = np.array([-heading[1], heading[0]]) * rng.choice([-1.0, 1.0])
    c = a + side * (size + ws.clearance_m / 2)
    lat, lon = ws.frame.to_geo(c[None])[0]
    zone = GeoCircle((float(lat), float(lon)), size)
    return f"uavplan zone add circle {lat:.8f} {lon:.8f} {size:.2f}", zone


def _local_zone(ws: Workspace, zone: GeoCircle | tuple[tuple[float, float], ...]) -> Zone:
    if isinstance(zone, GeoCircle):
        return (ws.frame.point_to_local(zone.center), zone.radius_m)
    return Polygon(ws.frame.to_local(np.asarray(zone)))


def _fly_to(mp: Session, goal: tuple[float, float]) -> None:
    mp.send(f"uavplan goal {goal[0]:.8f} {goal[1]:.8f}")
    mp.send("uavplan plan")
    mp.expect(r"uavplan: route .* m from home", 60)
    mp.send("uavplan upload")
    mp.expect(r"uavplan: uploaded \d+ items, verified", 20)
    mp.send("arm throttle")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 10)
    mp.send("long MISSION_START")
    mp.expect(r"MISSION_START: ACCEPTED", 10)


def _insert(
    mp: Session,
    tally: Tally,
    command: str,
    ws: Workspace,
    zone: Zone,
    stream: Stream,
    *,
    inside: bool = False,
) -> None:
    """One insertion and its removal; counts the outcome and checks the flight meanwhile."""
    sent = mp.send(command)
    _, m = mp.expect(r"uavplan: zone (\d+): ", 5)
    zid = m.group(1)
    t, out = mp.expect(_OUTCOME, 15)
    text = out.group(1)
    if text.startswith("replanned"):
        tally.outcomes["replanned"] += 1
        latency = t - sent
        tally.all_latency.append(latency)
        tally.insert_latency.append(latency)
        tally.planning.append(float(out.group(3)))
    elif text.startswith("no route"):
        tally.outcomes["no route"] += 1
        tally.reasons.append(text)
    else:
        tally.errors.append(text)
    time.sleep(0.6)  # fly on around the zone
    gone = mp.send(f"uavplan zone remove {zid}")
    wid = ws.add_zone(zone)
    try:
        if inside:
            _exit(tally, ws, ws.zones[wid], stream, t, gone)
        else:
            # From the command on: the zone is ahead by 1.5 s of flight or more, so no excuse.
            track = ws.frame.to_local(stream.track(since=sent, until=gone))
            if len(track) > 1 and ws.path_violations(track):
                tally.breaches += 1
    finally:
        ws.remove_zone(wid)
    t2, out2 = mp.expect(_OUTCOME, 15)
    if out2.group(1).startswith("replanned"):
        tally.all_latency.append(t2 - gone)
        tally.planning.append(float(out2.group(3)))
    if text.startswith("no route"):
        mp.send("long MISSION_START")  # the vehicle held on; the zone is gone, go on


def _exit(
    tally: Tally, ws: Workspace, zone: Polygon, stream: Stream, verified: float, gone: float
) -> None:
    """How a vehicle left the clearance of a zone dropped on it, from the verified upload on."""
    fixes = [(t, lat, lon) for t, lat, lon, _ in list(stream.fixes) if verified <= t <= gone]
    if not fixes:
        return
    xy = ws.frame.to_local(np.array([(lat, lon) for _, lat, lon in fixes]))
    depth = ws.clearance_m - np.array([zone.distance(Point(p)) for p in xy])
    tally.exits += 1
    # Positive depth is inside the clearance: what counts is getting (deeper) into it.
    excess = max(float(np.max(depth)), 0.0) - max(float(depth[0]), 0.0)
    tally.deepest = max(tally.deepest, excess)
    if excess > 0.05:
        tally.deeper += 1
    out = np.flatnonzero(depth <= 0)
    if len(out):
        tally.left.append(fixes[int(out[0])][0] - verified)


def sweep(name: str, flavour: Flavour, insertions: int, args: argparse.Namespace) -> Tally:
    """The sweep on one bundled mission."""
    full = load_mission(shipped_path("missions", f"{name}.plan"))
    route = Planner("rrt-star", seed=0).plan(full).waypoints()[:, :2]
    room = storage(flavour).fence_room
    mission = fit_fence(full, route, near_m=150.0, room=lambda m: room(fence_items(m))).mission
    rng = np.random.default_rng(args.seed)
    tally = Tally(name)
    config = SimConfig(
        flavour=flavour,
        home=(full.home[0], full.home[1], full.home_amsl_m),
        speed_m_s=args.speed,
        time_scale=args.time_scale,
        position_rate_hz=20.0,
    )
    with tempfile.TemporaryDirectory() as tmp, SimVehicle("tcpin:127.0.0.1:0", config) as sim:
        fence_file = Path(tmp) / "fence.waypoints"
        write_wpl(fence_file, fence_items(mission))
        with Session(sim.client_url, Path(tmp)) as mp:
            stream = Stream(mp.out_port)
            try:
                _run(mp, sim, stream, mission, fence_file, rng, tally, insertions, args)
                ws = Workspace.from_mission(mission)
                tally.fence_breaches = len(ws.path_violations(ws.frame.to_local(stream.track())))
            finally:
                stream.close()
    return tally


def _run(
    mp: Session,
    sim: SimVehicle,
    stream: Stream,
    mission: Mission,
    fence_file: Path,
    rng: np.random.Generator,
    tally: Tally,
    insertions: int,
    args: argparse.Namespace,
) -> None:
    mp.expect(r"online system 1|Detected vehicle", 30)
    mp.send(f"fence load {fence_file}")
    mp.expect(r"MISSION_ACK: TYPE_FENCE: ACCEPTED", 15)
    mp.send("module load uav_planner.mavproxy")
    mp.expect(r"uavplan: fence from the vehicle", 60)
    if args.planner:
        mp.send(f"uavplan set planner {args.planner}")
    while not stream.fixes:
        time.sleep(0.1)
    time.sleep(1.2)
    mp.send("uavplan replan on")
    ends = [mission.goal, mission.home]
    ws = Workspace.from_mission(mission)
    ahead_min = 1.5 * args.speed * args.time_scale
    done = 0
    while done < insertions:
        _fly_to(mp, ends[tally.legs % 2])
        tally.legs += 1
        while done < insertions:
            time.sleep(0.1)
            if not sim.items() or not stream.fixes or stream.fixes[-1][3] < 5.0:
                if tally.legs and stream.fixes and stream.fixes[-1][3] < 0.2 and not sim.armed:
                    break  # landed at the end of the leg
                continue
            here = ws.frame.to_local(stream.track()[-1:])[0]
            route, at = _route_ahead(sim, ws, here)
            inside = args.inside_every > 0 and done % args.inside_every == args.inside_every - 1
            if inside and stream.fixes[-1][3] < 0.9 * mission.altitude_m:
                continue  # at cruise height: in the climb the sim's diagonal exit is slow
            made = (
                _beside(rng, ws, route, at)
                if inside
                else _zone_command(rng, ws, route, at, ahead_min)
            )
            if made is None:
                continue
            _insert(mp, tally, made[0], ws, _local_zone(ws, made[1]), stream, inside=inside)
            done += 1
        while done < insertions and (stream.fixes[-1][3] > 0.2 or sim.armed):
            time.sleep(0.2)
        time.sleep(1.2)  # a fix on the ground, so that the next plan starts here


def main() -> None:
    """Run the sweep on every bundled mission and print the counts."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--insertions", type=int, default=50, help="zone insertions per mission")
    p.add_argument("--flavour", choices=[f.value for f in Flavour], default="ardupilot")
    p.add_argument("--planner", help="uavplan set planner (default: the module's)")
    p.add_argument("--speed", type=float, default=15.0, help="sim speed, m/s")
    p.add_argument("--time-scale", type=float, default=2.0, help="sim seconds per wall second")
    p.add_argument(
        "--inside-every",
        type=int,
        default=5,
        help="every Nth insertion drops a circle beside the vehicle, its clearance over it (0: none)",
    )
    p.add_argument("--missions", default=",".join(MISSIONS), help="bundled missions to sweep")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    flavour = Flavour(args.flavour)
    every: list[float] = []
    for name in args.missions.split(","):
        t = sweep(name, flavour, args.insertions, args)
        first = t.insert_latency[:20]
        every += t.all_latency
        print(
            f"{name} ({flavour.value}): {args.insertions} insertions over {t.legs} legs: "
            f"{t.outcomes['replanned']} replanned, {t.outcomes['no route']} no route, "
            f"{len(t.errors)} errors; breaches {t.breaches} (inserted zones), "
            f"{t.fence_breaches} (fence zones); latency of the first 20 insertions: median "
            f"{statistics.median(first):.3f} s, worst {max(first):.3f} s; of all "
            f"{len(t.all_latency)} zone changes: median {statistics.median(t.all_latency):.3f} s, "
            f"worst {max(t.all_latency):.3f} s (planning: median "
            f"{statistics.median(t.planning):.3f} s, worst {max(t.planning):.3f} s)",
            flush=True,
        )
        if t.exits:
            print(
                f"  zones dropped on the vehicle: {t.exits}; deeper after the upload: {t.deeper} "
                f"(at most {t.deepest:.2f} m); "
                f"out of the clearance in {len(t.left)}, median "
                f"{statistics.median(t.left) if t.left else float('nan'):.3f} s, worst "
                f"{max(t.left) if t.left else float('nan'):.3f} s after the verified upload"
            )
        for line in t.reasons + t.errors:
            print(f"  {line}")
    print(
        f"all missions: {len(every)} replans, latency median {statistics.median(every):.3f} s, "
        f"worst {max(every):.3f} s"
    )


if __name__ == "__main__":
    main()
