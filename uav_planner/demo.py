"""The main job end to end, as ``uav-planner demo`` runs it.

Plan a mission, record, write and plot the route, upload it to a simulated vehicle, fly it there
and check the flight. A fixed wing's whole mission (:func:`run_plane_demo`) is routed for the
plane and flown by the fixed-wing simulator (:mod:`uav_planner.sim.fixedwing`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from .io.checks import file_name
from .options import DEFAULT_PLANNER
from .shipped import shipped_path

if TYPE_CHECKING:
    from .geometry.workspace import Workspace
    from .mavlink.client import FlightLog, Vehicle
    from .mavlink.upload import UploadReport
    from .mission import Mission
    from .sim.vehicle import SimVehicle
    from .vehicle import Airframe

DEFAULT_MISSION = shipped_path("missions", "default.plan")
"""The bundled default mission (package data; the checkout's in a source tree)."""

PLANE_MISSION = shipped_path("missions", "plane", "farmland_plane.plan")
"""The bundled plane mission: ArduPilot, fixed wing, over the farmland site (its zones and
fence), with a take-off, waypoints, a loiter and a return home."""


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
    from .errors import PlanningError
    from .io import load_mission
    from .io.export import write_mission
    from .mavlink.upload import upload_plan
    from .planning.planners import Planner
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

    def upload(vehicle: Vehicle) -> UploadReport:
        return upload_plan(
            vehicle, result, fence_near_route_m=_near_route_m(vehicle, mission), notify=say
        )

    flight = _upload_and_fly(sim, upload, fly=fly, flight_timeout_s=flight_timeout_s, say=say)
    if flight is not None:
        _check(flight, result.workspace, say)


def _near_route_m(vehicle: Vehicle, mission: Mission) -> float | None:
    """The upload's ``fence_near_route_m``: the zones near the route where the fence won't fit.

    The default mission's 68 fence items overflow ArduPilot SITL's fence storage: the zones near
    the route are sent, fitted (``--fence-near-route`` in plan and upload).
    """
    from .items import fence_items

    fits = vehicle.flavour.conventions.storage.fence_room(fence_items(mission)) is None
    return None if fits else DEMO_FENCE_NEAR_ROUTE_M


def _upload_and_fly(
    sim: SimVehicle,
    upload: Callable[[Vehicle], UploadReport],
    *,
    fly: bool,
    flight_timeout_s: float,
    say: Callable[[str], None],
) -> FlightLog | None:
    """Upload to the started ``sim`` with ``upload``, then fly the whole mission.

    Returns the streamed flight (``None`` without ``fly``); ``sim`` is stopped either way.
    """
    import time

    from .mavlink.discovery import connect

    try:
        t0 = time.monotonic()
        with connect(sim.client_url, timeout_s=10) as vehicle:
            sent = upload(vehicle)
            say(
                f"uploaded to a simulated {sent.flavour} vehicle on {sim.client_url}: "
                + ", ".join(f"{n} {k}" for k, n in sent.counts.items())
                + f" items, each verified by download ({time.monotonic() - t0:.2f} s)"
            )
            if not fly:
                return None
            vehicle.arm()
            vehicle.start_mission()
            return vehicle.follow(sent.counts["mission"] - 1, timeout_s=flight_timeout_s)
    finally:
        sim.stop()


def _check(flight: FlightLog, ws: Workspace, say: Callable[[str], None]) -> None:
    """Check the streamed flight against the free space: report it, raise on a breach."""
    from .errors import PlanningError
    from .sim.flight import check_flight

    check = check_flight(flight, ws)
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


def run_plane_demo(
    mission: Mission,
    airframe: Airframe,
    out: str | Path = "demo-out",
    *,
    wind: tuple[float, float] = (0.0, 0.0),
    planner_name: str = DEFAULT_PLANNER,
    seed: int = 0,
    time_scale: float = 40.0,
    flight_timeout_s: float = 60.0,
    fly: bool = True,
    say: Callable[[str], None] = print,
) -> None:
    """Route a fixed wing's whole mission, write it in ``out``, and fly it in the plane simulator.

    ``out`` gets ``route.plan``, ``route.rrd`` and ``route.png`` (both with the track the
    firmware flies). The route's turns are sized for the wind's speed; the simulator
    (:func:`~uav_planner.sim.fixedwing.sim_vehicle`, the airframe's firmware) flies it in that
    wind, and the streamed track is checked against the free space.

    Parameters
    ----------
    mission
        A whole mission (its :attr:`~uav_planner.mission.Mission.entries`).
    airframe
        The plane: speed, bank limit, firmware (ArduPlane or PX4: the simulator's personality).
    out
        The output folder (as :func:`run_demo`).
    wind
        ``(east, north)`` wind the simulator flies in, m/s.
    planner_name, seed, time_scale, flight_timeout_s, fly, say
        As :func:`run_demo`.

    Raises
    ------
    PlanningError
        A leg cannot be routed for the plane, or the simulated flight left the free space.
    MissionError
        The mission has no items, or one is in a zone.
    OptionsError
        The wind is not below the airspeed.
    """
    import math
    import time

    from .errors import MissionError, OptionsError
    from .io.export import write_routed
    from .mavlink.upload import upload_mission
    from .mission import Flavour
    from .planning.missions import route_mission
    from .planning.planners import Planner
    from .sim.fixedwing import sim_vehicle
    from .sim.vehicle import SimConfig
    from .vehicle import Firmware
    from .viz.plot import plot_route
    from .viz.record import record_route

    if not mission.entries:
        raise MissionError(
            mission.name,
            "a plane flies a whole mission's items",
            "give a .plan or .waypoints file with its items, not a start-and-goal request",
        )
    out = Path(out)
    speed = math.hypot(*wind)
    try:
        planned = airframe.with_options(wind_m_s=speed)
    except ValueError as e:
        raise OptionsError(f"the wind: {e}") from None
    started = time.perf_counter()
    route = route_mission(mission, Planner(planner_name, seed=seed), airframe=planned)
    seconds = time.perf_counter() - started
    flavour = Flavour.PX4 if airframe.firmware is Firmware.PX4 else Flavour.ARDUPILOT
    write_routed(out / "route.plan", route.mission, flavour=flavour)
    record_route(route, out / "route.rrd", airframe)
    plot_route(route, out / "route.png", airframe)
    track = route.predicted_track(airframe, wind)
    in_wind = f" in a {speed:g} m/s wind" if speed > 0 else ""
    say(
        f"planned {mission.name!r} for a fixed wing ({airframe.cruise_m_s:g} m/s, "
        f"{airframe.max_bank_deg:g}° bank, {planned.turn_radius_m:.0f} m turn radius{in_wind}, "
        f"{airframe.firmware.guidance}) with {route.planner}: {route.rerouted} of "
        f"{len(route.legs)} legs rerouted in {seconds:.2f} s; its flown track "
        f"{track.length_m:.0f} m"
    )
    say(
        f"wrote {file_name(out / 'route.plan')}, {file_name(out / 'route.rrd')} "
        f"(open: rerun {file_name(out / 'route.rrd')}), {file_name(out / 'route.png')}"
    )
    config = SimConfig(
        flavour=flavour,
        home=(mission.home[0], mission.home[1], mission.home_amsl_m),
        time_scale=time_scale,
        position_rate_hz=50.0,  # 16 m apart at 40× and 20 m/s: chords of the turns hug them
    )
    sim = sim_vehicle("udpin:127.0.0.1:0", config, airframe, wind=wind).start()
    routed = route.mission

    def upload(vehicle: Vehicle) -> UploadReport:
        near = _near_route_m(vehicle, routed)
        return upload_mission(vehicle, routed, fence_near_route_m=near, notify=say)

    flight = _upload_and_fly(sim, upload, fly=fly, flight_timeout_s=flight_timeout_s, say=say)
    if flight is not None and route.workspace is not None:
        _check(flight, route.workspace, say)
    elif flight is not None:
        say(
            f"simulated flight: {len(flight.positions)} streamed positions, items reached "
            f"{list(flight.reached)}; nothing to avoid, nothing to check"
        )
