"""The corpus's planes and VTOLs, routed as ``plan --vehicle file`` routes them.

Every ``.plan`` under ``tests/data/real/plan`` whose ``vehicleType`` is a fixed wing or a VTOL
is routed with the airframe the CLI builds for it (cruise 20 m/s, 30° bank, the file's
firmware's defaults) three times:

- **as is** (the files have no zones): what the landing checks report (glide slopes);
- **zone on a leg**: a 60 m square no-fly zone (10 m clearance) on the middle of the longest leg
  flown in forward flight outside a landing approach: whether the route is found, whether every
  item (the VTOL transitions among them) is kept in place, and whether the routed mission's
  flown track (:func:`~uav_planner.planning.fixed_wing.check_flown`, jumps, transitions,
  climb-out and approaches included) keeps clear: routed for still air and flown in it, and
  routed for a 10 m/s wind (turns sized for it) and flown in that wind from each of four
  directions;
- **zone on the approach**: the same square on the middle of each landing approach: the
  mission must be refused, in one line, naming the NAV_LAND.

    PYTHONPATH=. python benchmarks/fw_corpus.py [--out /tmp/fw_corpus.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from uav_planner.bench.corpus import lost_items
from uav_planner.errors import MissionFileError, PlanningError
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.workspace import Workspace
from uav_planner.io import load_mission
from uav_planner.mission import Mission
from uav_planner.planning.approaches import MissionFlight
from uav_planner.planning.fixed_wing import check_flown
from uav_planner.planning.missions import route_mission
from uav_planner.planning.planners import Planner
from uav_planner.track import legs
from uav_planner.vehicle import Airframe, VehicleKind

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "real" / "plan"
TRANSITIONS = (84, 85, 3000)
"""VTOL_TAKEOFF, VTOL_LAND, DO_VTOL_TRANSITION."""
ZONE_HALF_M = 30.0
CLEARANCE_M = 10.0
WINDS = ((0.0, 0.0), (10.0, 0.0), (0.0, 10.0), (-10.0, 0.0), (0.0, -10.0))


def airframe_of(m: Mission) -> Airframe | None:
    """The airframe ``plan --vehicle file`` builds (None: not a plane or VTOL)."""
    kind = Airframe.for_mav_type(m.info.vehicle_type).kind
    if kind not in (VehicleKind.FIXED_WING, VehicleKind.VTOL):
        return None
    return Airframe.for_mav_type(1, m.info.firmware_type).with_options(kind=kind)


def square(frame: LocalFrame, centre: np.ndarray) -> tuple[tuple[float, float], ...]:
    """A square zone around ``centre`` (metres), in degrees."""
    corners = centre + ZONE_HALF_M * np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], dtype=float)
    return tuple((float(a), float(b)) for a, b in frame.to_geo(corners))


def transitions_kept(before: Mission, after: Mission) -> bool:
    """Whether the user's entries, transitions among them, are all in ``after``, in order."""
    if lost_items(before, after):
        return False
    mine = [int(e.item.command) for e in after.entries if e.label]
    return mine == [int(e.item.command) for e in before.entries]


def flown_breaches(
    m: Mission, af: Airframe, winds: tuple[tuple[float, float], ...]
) -> dict[str, list[str]]:
    """What of ``m``'s flown track leaves the free space, in each of ``winds`` (m/s)."""
    ws = Workspace.from_mission(m)
    home = np.asarray(ws.frame.point_to_local(m.home), dtype=np.float64)
    out = {}
    for wind in winds:
        _, found = check_flown(list(m.items), af, ws, home=home, wind=wind)
        out[f"{wind[0]:+g},{wind[1]:+g}"] = [b.message for b in found]
    return out


def one(path: Path, planner: Planner) -> dict[str, Any] | None:
    """The three runs of one file (None: not a plane or VTOL, or a file the readers refuse)."""
    try:
        m = load_mission(path, check=False)
    except MissionFileError:  # a file the readers refuse (reported by real_corpus.py)
        return None
    af = airframe_of(m)
    if af is None:
        return None
    frame = LocalFrame(*m.frame_origin)
    flight = MissionFlight.for_mission(m, af, frame)
    row: dict[str, Any] = {
        "file": path.name,
        "vehicle_type": m.info.vehicle_type,
        "firmware": af.firmware.value,
        "kind": af.kind.value,
        "items": len(m.entries),
        "transitions": sum(int(e.item.command) in TRANSITIONS for e in m.entries),
    }
    r = route_mission(m, planner, airframe=af)
    row["slope_reports"] = [w for w in r.warnings if "NAV_LAND" in w]
    # The longest forward-flight leg outside a landing approach whose middle is clear of items.
    points = frame.to_local(
        np.array([[e.item.lat, e.item.lon] for e in m.entries if e.item.has_position] + [m.home])
    )
    best = None
    for leg in legs(m):
        key = leg.via if leg.kind != "leg" else leg.end
        if key is None or leg.end in flight.approach_of:
            continue
        if not flight.fixed_wing_to[key]:
            continue
        a, b = (np.asarray(frame.point_to_local(p), dtype=np.float64) for p in (leg.a, leg.b))
        n = float(np.hypot(*(b - a)))
        mid = (a + b) / 2
        room = float(np.hypot(*(points - mid).T).min()) > 1.5 * ZONE_HALF_M + CLEARANCE_M
        if room and (best is None or n > best[0]):
            best = (n, mid)
    row["zone_leg"] = None
    if best is not None:
        zoned = replace(m, no_fly=(square(frame, best[1]),), clearance_m=CLEARANCE_M)
        row["zone_leg"] = {"leg_m": round(best[0], 1)}
        for name, plane in (("still", af), ("wind", af.with_options(wind_m_s=10.0))):
            t0 = time.perf_counter()
            try:
                routed = route_mission(zoned, planner, airframe=plane)
            except PlanningError as e:
                row["zone_leg"][name] = {"routed": False, "why": str(e)}
                continue
            found = flown_breaches(
                routed.mission, plane, WINDS[1:] if name == "wind" else WINDS[:1]
            )
            row["zone_leg"][name] = {
                "routed": True,
                "rerouted": sum(leg.status == "rerouted" for leg in routed.legs),
                "kept_in_place": transitions_kept(zoned, routed.mission),
                "breaches": sum(len(v) for v in found.values()),
                "where": [b for v in found.values() for b in v],
                "time_s": round(time.perf_counter() - t0, 2),
            }
    refused: list[dict[str, Any]] = []
    for ap in flight.approaches:
        mid = (ap.segment.a + ap.segment.b) / 2
        zoned = replace(m, no_fly=(square(frame, mid),), clearance_m=CLEARANCE_M)
        try:
            route_mission(zoned, planner, airframe=af)
            refused.append({"land": ap.segment.seq, "refused": False})
        except PlanningError as e:
            msg = str(e)
            named = f"item {ap.segment.seq} (NAV_LAND)" in msg or "landing approach" in msg
            refused.append({"land": ap.segment.seq, "refused": named, "message": msg})
    row["approaches"] = refused
    return row


def main(argv: list[str] | None = None) -> int:
    """Run every file, print a line each and the summary."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, help="write the rows as JSON")
    args = p.parse_args(argv)
    planner = Planner("shortest")
    rows = [row for f in sorted(CORPUS.glob("*.plan")) if (row := one(f, planner)) is not None]
    aps = [a for r in rows for a in r["approaches"]]
    vtol = [r for r in rows if r["kind"] == "vtol"]
    summary: dict[str, Any] = {
        "files": len(rows),
        "planes": len(rows) - len(vtol),
        "vtols": len(vtol),
        "transition_items": sum(r["transitions"] for r in rows),
        "slope_reports": sum(len(r["slope_reports"]) for r in rows),
        "zone_on_leg": sum(r["zone_leg"] is not None for r in rows),
        "approaches": len(aps),
        "approaches_refused": sum(a["refused"] for a in aps),
    }
    for name in ("still", "wind"):
        runs = [r["zone_leg"][name] for r in rows if r["zone_leg"] is not None]
        ok = [z for z in runs if z["routed"]]
        summary[name] = {
            "routed": len(ok),
            "refused": len(runs) - len(ok),
            "kept_in_place": sum(z["kept_in_place"] for z in ok),
            "vtol_kept_in_place": sum(
                1 for r in vtol if r["zone_leg"] and r["zone_leg"][name].get("kept_in_place")
            ),
            "breaches": sum(z["breaches"] for z in ok),
            "median_time_s": float(np.median([z["time_s"] for z in ok])) if ok else None,
        }
    for r in rows:
        z = r["zone_leg"] or {}
        cells = []
        for name in ("still", "wind"):
            run = z.get(name)
            cells.append(
                "-"
                if run is None
                else f"{name}:refused"
                if not run["routed"]
                else f"{name}:ok kept={run['kept_in_place']} breaches={run['breaches']}"
            )
        print(
            f"{r['file'][:48]:48} {r['kind']:10} {r['firmware']:9} tr={r['transitions']} "
            f"slope={len(r['slope_reports'])} {' '.join(cells)} "
            f"approach refused={sum(a['refused'] for a in r['approaches'])}/{len(r['approaches'])}"
        )
    print(json.dumps(summary))
    if args.out:
        args.out.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
