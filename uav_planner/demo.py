"""The main job end to end, as ``uav-planner demo`` runs it.

Plan a mission, record, write and plot the route, upload it to a simulated vehicle, fly it there
and check the flight.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .io.checks import file_name
from .options import DEFAULT_PLANNER
from .shipped import shipped_path

DEFAULT_MISSION = shipped_path("missions", "default.plan")
"""The bundled default mission (package data; the checkout's in a source tree)."""


DEMO_FENCE_NEAR_ROUTE_M = 150.0
"""The demo sends the zones within this many metres of the route when the whole fence would not
fit the simulated vehicle, metres."""


def run_demo(
    mission_path: str | Path = DEFAULT_MISSION,
    out: str | Path = "demo-out",
    *,
    planner_name: str = DEFAULT_PLANNER,
    seed: int = 0,
    time_scale: float = 40.0,
    flight_timeout_s: float = 60.0,
    fly: bool = True,
    say: Callable[[str], None] = print,
) -> None:
    """Plan ``mission_path``, write it in ``out``, upload it to a simulated vehicle and fly it.

    ``out`` gets ``route.plan``, ``route.rrd`` and ``route.png``; the flight is checked against
    the free space.

    Parameters
    ----------
    mission_path
        The mission to fly.
    out
        The output folder (its three files are replaced; check them first with
        :func:`~uav_planner.io.outputs.check_outputs`).
    planner_name, seed
        The planner and its seed.
    time_scale
        Simulated seconds per wall-clock second.
    flight_timeout_s
        Longest simulated flight, seconds.
    fly
        Arm and fly the mission after the upload (else stop there).
    say
        Where each line of the report goes.

    Raises
    ------
    PlanningError
        No path was found, or the simulated flight left the free space.
    """
    import time

    from .errors import PlanningError
    from .io import load_mission
    from .io.export import write_mission
    from .items import fence_items
    from .mavlink.discovery import connect
    from .mavlink.upload import upload_plan
    from .planning.planners import Planner
    from .sim.flight import check_flight
    from .sim.vehicle import SimConfig, SimVehicle
    from .viz.plot import plot_plan
    from .viz.record import RerunRecorder

    out = Path(out)
    mission = load_mission(mission_path)
    planner = Planner(planner_name, seed=seed)
    with RerunRecorder(out / "route.rrd", planner.name) as recorder:
        result = planner.plan(mission, observer=recorder)
    if not result.success:
        recorder.discard()
        raise PlanningError(f"{planner.name} found no path for {file_name(mission_path)}")
    recorder.finish(result)
    write_mission(out / "route.plan", result)
    plot_plan(result, out / "route.png")
    say(
        f"planned {mission.name!r} with {planner.name}: {result.smoothed.length_m:.1f} m "
        f"(raw {result.raw.length_m:.1f} m, straight line "
        f"{result.query.straight_m:.1f} m) in "
        f"{1000 * result.planning_time_s:.1f} ms, {len(result.smoothed_path)} waypoints"
    )
    say(
        f"wrote {file_name(out / 'route.plan')}, {file_name(out / 'route.rrd')} "
        f"(open: rerun {file_name(out / 'route.rrd')}), {file_name(out / 'route.png')}"
    )
    config = SimConfig(
        home=(mission.home[0], mission.home[1], mission.home_amsl_m),
        speed_m_s=15.0,
        climb_m_s=5.0,
        time_scale=time_scale,
        position_rate_hz=20.0,
    )
    sim = SimVehicle("udpin:127.0.0.1:0", config).start()
    try:
        t0 = time.monotonic()
        with connect(sim.client_url, timeout_s=10) as vehicle:
            # The default mission's 68 fence items overflow ArduPilot SITL's fence storage:
            # send the zones near the route, fitted (--fence-near-route in plan and upload).
            fits = vehicle.flavour.conventions.storage.fence_room(fence_items(mission)) is None
            sent = upload_plan(
                vehicle,
                result,
                fence_near_route_m=None if fits else DEMO_FENCE_NEAR_ROUTE_M,
                notify=say,
            )
            say(
                f"uploaded to a simulated {sent.flavour} vehicle on {sim.client_url}: "
                + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
                + f" items, each verified by download ({time.monotonic() - t0:.2f} s)"
            )
            if not fly:
                return
            vehicle.arm()
            vehicle.start_mission()
            flight = vehicle.follow(sent.counts["mission"] - 1, timeout_s=flight_timeout_s)
    finally:
        sim.stop()
    check = check_flight(flight, result.workspace)
    say(
        f"simulated flight: {len(check.track)} streamed positions over {check.flown_m:.0f} m, "
        f"items reached {list(check.reached)}; "
        + (
            "every leg inside the fence and clear of every no-fly zone"
            if check.ok
            else f"{len(check.violations)} legs OUTSIDE free space (legs {list(check.violations)})"
        )
    )
    if not check.ok:
        raise PlanningError(
            f"the simulated flight left the free space on {len(check.violations)} legs"
        )
