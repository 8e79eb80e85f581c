"""``demo``, ``bench`` and ``sim``: the main job end to end, the benchmark, a simulated vehicle."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from ..demo import DEFAULT_MISSION, PLANE_MISSION, run_demo, run_plane_demo
from ..io.checks import file_name
from ..io.outputs import check_folder, check_outputs
from ..mission import DEFAULT_FLAVOUR, Flavour
from ..options import (
    COUNT,
    FRACTION,
    ITERATIONS,
    LOSS,
    NON_NEGATIVE,
    PLANNING,
    POSITIVE,
    SEED,
    latlon,
)
from .common import (
    WEIGHTS_HELP,
    Commands,
    add_vehicle_options,
    add_wind_option,
    airframe_of,
    command,
)
from .link import add_signing_options, link_url, passphrase


def _cmd_demo(args: argparse.Namespace) -> int:
    from ..errors import OptionsError
    from ..io import read_mission

    out = Path(args.out)
    mission_path = args.mission or (PLANE_MISSION if args.vehicle == "plane" else DEFAULT_MISSION)
    check_folder("--out", args.out, "route.plan")
    check_outputs(
        {"--mission": str(mission_path)},
        {f"--out's {name}": str(out / name) for name in ("route.plan", "route.rrd", "route.png")},
    )
    mission = read_mission(mission_path)
    flavour = Flavour(args.flavour) if args.flavour else None
    firmware = flavour.autopilot if flavour is not None else mission.info.firmware_type
    airframe = airframe_of(args, mission.info.vehicle_type, firmware)
    common = dict(
        planner_name=args.planner,
        seed=args.seed,
        time_scale=args.time_scale,
        flight_timeout_s=args.flight_timeout,
        fly=not args.no_fly,
    )
    if airframe is not None:
        run_plane_demo(mission, airframe, out, wind=args.wind or (0.0, 0.0), **common)
        return 0
    given = [f for f, on in (("--wind", args.wind), ("--flavour", flavour)) if on is not None]
    if given:
        raise OptionsError(
            f"{', '.join(given)}: for a plane only; give --vehicle plane, or a plane's mission"
        )
    run_demo(mission_path, out, **common)
    return 0


def _ompl_installed() -> bool:
    import importlib.util

    return importlib.util.find_spec("ompl") is not None


def _cmd_bench(args: argparse.Namespace) -> int:
    from ..bench.runner import DEFAULT_MAPS, BenchConfig, category_table, run_bench, write_outputs

    check_folder("--out", args.out, "runs.csv")
    check_folder("--record-dir", args.record_dir, "x.rrd")
    config = BenchConfig(
        maps_dir=Path(args.maps) if args.maps else DEFAULT_MAPS,
        out_dir=Path(args.out),
        planners=args.planners.split(",") if args.planners else None,
        runs=args.runs,
        iterations=args.iterations,
        time_budget_s=args.time_budget,
        ompl=_ompl_installed() if args.ompl is None else args.ompl,
        progress=not args.no_progress,
        record_dir=Path(args.record_dir) if args.record_dir else None,
        weights=Path(args.weights) if args.weights else None,
    )
    result = run_bench(config)
    write_outputs(config.out_dir, result)
    print(category_table(result.rows), end="")
    print(
        f"wrote {file_name(config.out_dir / 'runs.csv')}, tables.md and {len(result.maps)} "
        "map figures"
    )
    return 0


# -- MAVLink: upload, download, sim ----------------------------------------------------------


def _cmd_sim(args: argparse.Namespace) -> int:
    from ..mavlink.wire import signing_key
    from ..sim.faults import Faults
    from ..sim.fixedwing import sim_vehicle
    from ..sim.vehicle import SimConfig

    faults = Faults(
        drop_in=args.loss, drop_out=args.loss, duplicate=args.duplicate, delay_s=args.delay
    )
    config = SimConfig(
        flavour=Flavour(args.flavour),
        faults=faults,
        seed=args.seed,
        signing_key=signing_key(key) if (key := passphrase(args)) else None,
        speed_m_s=args.speed,
        time_scale=args.time_scale,
    )
    if args.home is not None:
        config = replace(config, home=(*args.home, 0.0))
    airframe = airframe_of(args, firmware_type=config.flavour.autopilot)
    if airframe is None and args.wind is not None:
        from ..errors import OptionsError

        raise OptionsError("--wind: for a plane only; give --vehicle plane")
    vehicle = sim_vehicle(args.listen, config, airframe, wind=args.wind or (0.0, 0.0))
    what = "" if airframe is None else f" fixed-wing ({airframe.firmware.guidance})"
    print(
        f"simulated {args.flavour}{what} vehicle on {args.listen}; connect with "
        f"{vehicle.client_url}",
        flush=True,
    )
    try:
        vehicle.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.stop()
    return 0


def add_demo(sub: Commands) -> None:
    """Add ``demo``."""
    text = "the main job end to end on the bundled default mission"
    p = command(sub, "demo", text, _cmd_demo)
    p.add_argument(
        "--mission",
        help="the mission to fly (default: the bundled default.plan; with --vehicle plane, the "
        "bundled plane/farmland_plane.plan)",
    )
    PLANNING["--planner"].add_to(p)
    p.add_argument("--seed", type=SEED, default=0, help="random seed")
    p.add_argument("--out", default="demo-out", help="output folder")
    p.add_argument(
        "--time-scale",
        type=POSITIVE,
        default=40.0,
        help="simulated seconds per wall-clock second",
    )
    p.add_argument(
        "--flight-timeout", type=POSITIVE, default=60.0, help="longest simulated flight, s"
    )
    p.add_argument("--no-fly", action="store_true", help="stop after the upload")
    p.add_argument(
        "--vehicle",
        choices=("file", "multicopter", "plane"),
        default="file",
        help="the vehicle, as the mission's vehicleType says, or given: a plane's whole mission "
        "is routed for it and flown by the fixed-wing simulator",
    )
    add_vehicle_options(p, vehicle=False)
    p.add_argument(
        "--flavour",
        choices=[f.value for f in Flavour],
        help="a plane's autopilot (ArduPlane or PX4: its guidance and the simulator's "
        "personality) (default: the mission's firmwareType)",
    )
    add_wind_option(p)


def add_bench(sub: Commands) -> None:
    """Add ``bench``."""
    text = "the paper's benchmark over every planner and map"
    p = command(sub, "bench", text, _cmd_bench)
    # The bench modules are imported only when bench runs, not for every command's parser.
    p.add_argument(
        "--maps", help="folder of local-map JSON files (default: the 15 bundled benchmark maps)"
    )
    p.add_argument("--runs", type=COUNT, default=10, help="runs per planner per map")
    p.add_argument("--planners", help="comma-separated planner names (default: all)")
    p.add_argument("--iterations", type=ITERATIONS, default=1000, help="iterations per run")
    p.add_argument(
        "--time-budget",
        type=POSITIVE,
        help="also run every planner on this wall-clock budget per run, s (default: no such runs)",
    )
    p.add_argument(
        "--ompl",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="add OMPL's RRTstar, InformedRRTstar, BITstar (default: when the bench extra is installed)",
    )
    p.add_argument("--out", default="bench-out", help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--record-dir",
        help="write a rerun recording of run 0 per planner per map here (default: none)",
    )
    p.add_argument("--weights", help=WEIGHTS_HELP)


SIM_LISTEN = "udpin:127.0.0.1:14560"
"""Where ``uav-planner sim`` listens by default: not 14550, which a running QGroundControl holds
(it is where PX4 and ArduPilot SITL send to the ground station), nor MAVSDK's 14540."""


def add_sim(sub: Commands) -> None:
    """Add ``sim``."""
    text = "run a simulated MAVLink autopilot to test ground stations against"
    p = command(sub, "sim", text, _cmd_sim)
    p.add_argument(
        "--listen",
        default=SIM_LISTEN,
        type=link_url,
        metavar="URL",
        help="where the vehicle listens (tcpin:HOST:PORT for TCP)",
    )
    p.add_argument(
        "--flavour",
        choices=[f.value for f in Flavour],
        default=DEFAULT_FLAVOUR.value,
        help="the autopilot it behaves as (its personality)",
    )
    p.add_argument(
        "--loss", type=LOSS, default=0.0, metavar="F", help="fraction of packets lost each way"
    )
    p.add_argument(
        "--duplicate",
        type=FRACTION,
        default=0.0,
        metavar="F",
        help="fraction of packets delivered twice",
    )
    p.add_argument(
        "--delay",
        type=NON_NEGATIVE,
        default=0.0,
        metavar="S",
        help="latency added to every packet, seconds",
    )
    p.add_argument("--seed", type=SEED, default=0, help="seed of the fault injection")
    add_signing_options(p, "require MAVLink 2 signing")
    p.add_argument(
        "--speed", type=POSITIVE, default=10.0, metavar="M/S", help="a multicopter's flight speed"
    )
    add_vehicle_options(p, mission=False)
    add_wind_option(p)
    p.add_argument(
        "--home",
        type=latlon,
        metavar="LAT,LON",
        help="where the vehicle stands, degrees, at 0 m AMSL (default: PX4 SITL's home, "
        "Zurich, at 488 m)",
    )
    p.add_argument(
        "--time-scale",
        type=POSITIVE,
        default=1.0,
        metavar="X",
        help="simulated seconds per wall-clock second",
    )
    p.add_argument(
        "--duration",
        type=POSITIVE,
        metavar="S",
        help="stop after this many seconds (default: run until interrupted)",
    )
