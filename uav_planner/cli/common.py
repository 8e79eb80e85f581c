"""What every command group shares: the parser classes, file-name types, zone and no-fly options."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from ..io.checks import file_name
from ..options import DURATION_MIN, NON_NEGATIVE, POSITIVE, wind

if TYPE_CHECKING:
    from datetime import datetime

    from ..airspace import AirspaceReport, Flight, UasZone
    from ..mission import Mission
    from ..vehicle import Airframe


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr, as the package's own errors are."""

    def error(self, message: str) -> NoReturn:
        """Exit 2 with ``message`` on one line."""
        self.exit(2, f"{self.prog}: error: {file_name(message)}\n")


class DefaultsFormatter(argparse.HelpFormatter):
    """Ends each option's help with its default; options without one explain it in words."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            not action.option_strings
            or "%(default)" in text
            or "(default:" in text  # said in words
            or default is None
            or default is False
            or default is argparse.SUPPRESS
        ):
            return text
        return f"{text} (default: %(default)s)"


Commands = argparse._SubParsersAction  # the type of ``add_subparsers()``


def command(
    sub: Commands, name: str, text: str, func: Callable[[argparse.Namespace], int]
) -> argparse.ArgumentParser:
    """Add sub-command ``name`` running ``func``, its help ``text``; return its parser."""
    p: argparse.ArgumentParser = sub.add_parser(
        name, help=text, description=text, formatter_class=DefaultsFormatter
    )
    p.set_defaults(func=func)
    return p


WEIGHTS_HELP = (
    "heatmap model: an .onnx file from `uav-planner export-model`, or a weights file from "
    "`uav-planner train` (default: the shipped model)"
)


def file_type(*suffixes: str) -> Callable[[str], str]:
    """An argparse type: a file name ending in one of ``suffixes`` (any case)."""

    def parse(text: str) -> str:
        if Path(text).suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: use a {', '.join(suffixes)} file")
        return text

    return parse


def add_no_fly_option(p: argparse.ArgumentParser) -> None:
    """Add ``--no-fly FILE`` (repeatable)."""
    p.add_argument(
        "--no-fly",
        action="append",
        metavar="FILE",
        help="more no-fly zones (and a fence) from a .plan, GeoJSON, WPL fence or MAVProxy "
        "fence file; may be repeated (default: the mission file's own zones only)",
    )


def _instant(text: str) -> datetime:
    """An argparse type: an ISO-8601 date-time; without an offset it is UTC.

    Its year lies in :data:`~uav_planner.airspace.rules.FLIGHT_YEARS`, the last one excluded so
    that the longest ``--duration-min`` ends inside them.
    """
    from datetime import UTC, datetime

    from ..airspace.rules import FLIGHT_YEARS

    try:
        t = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an ISO-8601 date-time such as 2026-12-19T10:00Z, got {text!r}"
        ) from None
    t = t if t.tzinfo is not None else t.replace(tzinfo=UTC)
    first, last = FLIGHT_YEARS
    try:
        year = t.astimezone(UTC).year
    except OverflowError:  # 0001-01-01T00:00+01:00 is in year 0 in UTC
        year = first - 1
    if not first <= year < last:
        raise argparse.ArgumentTypeError(
            f"expected a date-time in the years {first} to {last - 1}, got {text!r}"
        )
    return t


def _identifiers(text: str) -> list[str]:
    """An argparse type: comma-separated zone identifiers."""
    ids = [part.strip() for part in text.split(",") if part.strip()]
    if not ids:
        raise argparse.ArgumentTypeError(f"expected zone identifiers ID,ID,…, got {text!r}")
    return ids


def add_zone_options(p: argparse.ArgumentParser) -> None:
    """Add the airspace options: ``--zones``, ``--at``, ``--duration-min`` and the rest."""
    from ..airspace.rules import CRUISE_SPEED_M_S, DEFAULT_VERTICAL_MARGIN_M

    g = p.add_argument_group("airspace (UAS geographical zones, ED-318 / ED-269)")
    g.add_argument(
        "--zones",
        action="append",
        metavar="FILE",
        help="zones to weigh (ED-318 GeoJSON or ED-269 JSON); repeat for more files; the ones "
        "that apply become no-fly zones (default: none)",
    )
    g.add_argument(
        "--at",
        type=_instant,
        metavar="ISO-8601",
        help="take-off time; without an offset, UTC (default: now)",
    )
    g.add_argument(
        "--duration-min",
        type=DURATION_MIN,
        metavar="M",
        help=f"flight duration, minutes (default: estimated from the route at {CRUISE_SPEED_M_S:g} "
        "m/s, the climb and the descent)",
    )
    g.add_argument(
        "--vertical-margin",
        type=NON_NEGATIVE,
        default=DEFAULT_VERTICAL_MARGIN_M,
        metavar="M",
        help="the flight band is the altitude ± this, m",
    )
    g.add_argument(
        "--authorised",
        action="extend",
        type=_identifiers,
        metavar="ID,…",
        help="REQ_AUTHORIZATION zones the flight is authorised for; repeat for more "
        "(default: none)",
    )
    g.add_argument(
        "--accept-conditional",
        action="store_true",
        help="the flight meets the conditions of CONDITIONAL zones",
    )


def add_fence_near_route(p: argparse.ArgumentParser) -> None:
    """Add ``--fence-near-route M``."""
    p.add_argument(
        "--fence-near-route",
        type=NON_NEGATIVE,
        metavar="M",
        help="send only the no-fly zones within M metres of the route, merged and simplified "
        "outward (M tightened if need be) to fit the vehicle's fence storage (default: the "
        "whole fence)",
    )


def read_zones(args: argparse.Namespace) -> tuple[UasZone, ...]:
    """Every zone of the ``--zones`` files; the airspace options need at least one file."""
    from ..io.zones import ZoneBudget, load_zones

    if not args.zones:
        given = [
            flag
            for flag, value in (
                ("--at", args.at),
                ("--duration-min", args.duration_min),
                ("--authorised", args.authorised),
                ("--accept-conditional", args.accept_conditional),
            )
            if value
        ]
        if given:
            from ..errors import OptionsError

            raise OptionsError(f"{', '.join(given)} weigh zones: give them with --zones FILE")
        return ()
    budget = ZoneBudget(Path(args.zones[0]))  # the limits hold for all the files together
    return tuple(z for path in args.zones for z in load_zones(path, budget))


def flight_of(
    args: argparse.Namespace, mission: Mission, *, estimate_s: float | None = None
) -> Flight:
    """The flight the airspace options describe, for ``mission``.

    Without ``--duration-min`` it lasts ``estimate_s`` seconds where given, else as long as
    :func:`~uav_planner.airspace.flight_for` estimates from home to the goal.
    """
    from ..airspace import flight_for

    return flight_for(
        mission,
        start=args.at,
        duration_s=estimate_s if args.duration_min is None else 60.0 * args.duration_min,
        margin_m=args.vertical_margin,
        authorised=args.authorised or (),
        accept_conditional=args.accept_conditional,
    )


def add_report(summary: dict[str, Any], report: AirspaceReport | None) -> None:
    """Add the zone report to a command's JSON: ``zones`` and ``airspace`` (window, band, notes)."""
    if report is not None:
        facts = report.to_dict()
        summary["zones"] = facts.pop("zones")
        summary["airspace"] = facts


def add_vehicle_options(
    p: argparse.ArgumentParser, *, mission: bool = True, vehicle: bool = True
) -> None:
    """``--vehicle`` and a fixed wing's airspeed and bank.

    With ``mission``, ``--vehicle`` shapes a whole mission's rerouted legs and may be ``file``
    (the file's ``vehicleType``); without, it picks the simulator's flight (no ``file``).
    ``vehicle=False`` leaves ``--vehicle`` to the caller.
    """
    if vehicle and mission:
        p.add_argument(
            "--vehicle",
            choices=("multicopter", "plane", "file"),
            default="file",
            help="shape rerouted legs for a multicopter, for a fixed wing (Dubins routes checked "
            "on the track the firmware flies), or as the file's vehicleType says, a multicopter's where it has none, such as a "
            ".waypoints file (default: file)",
        )
    elif vehicle:
        p.add_argument(
            "--vehicle",
            choices=("multicopter", "plane"),
            default="multicopter",
            help="fly as a multicopter (straight legs) or as a fixed wing (constant airspeed, "
            "bank-limited turns, the firmware's turn anticipation and loiters: ArduPlane's or "
            "PX4's, by --flavour)",
        )
    p.add_argument(
        "--cruise-speed",
        type=POSITIVE,
        metavar="M_S",
        default=20.0,
        help="a fixed wing's cruise airspeed, m/s (default: %(default)s)",
    )
    p.add_argument(
        "--max-bank",
        type=POSITIVE,
        metavar="DEG",
        default=30.0,
        help="a fixed wing's largest bank angle, degrees; the turn radius is "
        "V²/(g·tan φ) (default: %(default)s)",
    )


def add_wind_option(p: argparse.ArgumentParser) -> None:
    """``--wind SPEED,DIR``: the wind a simulated fixed wing flies in."""
    p.add_argument(
        "--wind",
        type=wind,
        metavar="SPEED,DIR",
        help="wind a fixed wing flies in: m/s, and the direction it blows from, degrees "
        "clockwise from north (default: still air)",
    )


def airframe_of(
    args: argparse.Namespace, vehicle_type: int | None = None, firmware_type: int | None = None
) -> Airframe | None:
    """A fixed wing's airframe for ``--vehicle plane`` (or ``file`` with a plane's file).

    Parameters
    ----------
    args
        ``--vehicle``, ``--cruise-speed`` and ``--max-bank``.
    vehicle_type
        The file's MAV_TYPE (``--vehicle file``).
    firmware_type
        MAV_AUTOPILOT whose guidance the plane flies (12 PX4, else ArduPlane).

    Returns
    -------
    Airframe or None
        ``None`` for a multicopter (or a file of one).

    Raises
    ------
    OptionsError
        ``--cruise-speed`` or ``--max-bank`` out of range.
    """
    from ..errors import OptionsError
    from ..vehicle import Airframe, VehicleKind

    if args.vehicle == "multicopter":
        return None
    kind = VehicleKind.FIXED_WING
    if args.vehicle == "file":
        kind = Airframe.for_mav_type(vehicle_type).kind
        if kind not in (VehicleKind.FIXED_WING, VehicleKind.VTOL):
            return None
    base = Airframe.for_mav_type(1, firmware_type)
    try:
        return base.with_options(
            kind=kind, cruise_m_s=args.cruise_speed, max_bank_deg=args.max_bank
        )
    except ValueError as e:
        raise OptionsError(f"--cruise-speed/--max-bank: {e}") from None
