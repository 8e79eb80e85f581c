"""Option values both front ends take: parsers with their ranges, limits and defaults.

The command line (:mod:`uav_planner.cli`) and the MAVProxy module's ``uavplan set``
(:mod:`uav_planner.mavproxy.options`) read the same parsers and the same planning options from
here, so a value one refuses the other refuses too, with the same one-line reason. A parser raises
:class:`argparse.ArgumentTypeError`, which argparse turns into its own one-line error.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .io.checks import MAX_ALTITUDE_M
from .items import DEFAULT_ACCEPTANCE_RADIUS_M, DEFAULT_TURN_RADIUS_M
from .mission import FinalAction, LatLon


def latlon(text: str) -> LatLon:
    """A ``LAT,LON`` in degrees, each in its range."""
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON in degrees, got {text!r}") from None
    if not -90.0 <= lat <= 90.0:
        raise argparse.ArgumentTypeError(f"latitude {lat:g} is out of range [-90, 90]")
    if not -180.0 <= lon <= 180.0:
        raise argparse.ArgumentTypeError(f"longitude {lon:g} is out of range [-180, 180]")
    return lat, lon


def wind(text: str) -> tuple[float, float]:
    """A ``SPEED,DIR`` wind: m/s (≥ 0), and where it blows from, degrees clockwise from north.

    The direction is a weather report's: ``"10,270"`` blows from the west.

    Returns
    -------
    tuple
        ``(east, north)`` velocity of the air mass, m/s: ``"10,270"`` is ``(10, 0)``.
    """
    try:
        speed, bearing = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected SPEED,DIR (m/s, degrees from north it blows from), got {text!r}"
        ) from None
    if not (math.isfinite(speed) and speed >= 0):
        raise argparse.ArgumentTypeError(f"wind speed {speed:g} must be a finite number ≥ 0")
    if not math.isfinite(bearing):
        raise argparse.ArgumentTypeError(f"wind direction {bearing:g} must be a finite number")
    a = math.radians(bearing)
    return (-speed * math.sin(a) + 0.0, -speed * math.cos(a) + 0.0)


def number(
    kind: type[float] | type[int],
    low: float,
    *,
    high: float = math.inf,
    open_low: bool = False,
    open_high: bool = False,
) -> Callable[[str], float]:
    """An argparse type: a finite number of ``kind`` in the range from ``low`` to ``high``."""

    def parse(text: str) -> float:
        try:
            v = kind(text)
        except ValueError:
            expected = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if not (low < v if open_low else low <= v) or not (v < high if open_high else v <= high):
            left = "(" if open_low else "["
            right = ")" if open_high or math.isinf(high) else "]"
            raise argparse.ArgumentTypeError(
                f"{text} is outside {left}{_bound(low)}, {_bound(high)}{right}"
            )
        return v

    return parse


def _bound(v: float) -> str:
    """A range bound as written in an error: integers in full, ``2**63`` as itself."""
    if isinstance(v, int):
        return "2**63" if v == 2**63 else str(v)
    return f"{v:g}"


POSITIVE = number(float, 0.0, open_low=True, open_high=True)
NON_NEGATIVE = number(float, 0.0, open_high=True)
ALTITUDE = number(float, 0.0, high=MAX_ALTITUDE_M)
"""A flight altitude above home, m: the mission readers' cap, so that ``uavplan set`` has it too."""
LOSS = number(float, 0.0, high=1.0, open_high=True)
FRACTION = number(float, 0.0, high=1.0)
OPEN_FRACTION = number(float, 0.0, high=1.0, open_low=True, open_high=True)
COUNT = number(int, 1)
MAX_ITERATIONS = 10_000_000
"""Most ``--iterations`` (a tree of 10⁷ nodes holds about 1 GB; use --time-budget for more)."""
ITERATIONS = number(int, 1, high=MAX_ITERATIONS)
MAX_WORKERS = 64
"""Most ``--workers`` and ``--threads``."""
WORKERS = number(int, 1, high=MAX_WORKERS)
NATURAL = number(int, 0)
SYSTEM_ID = number(int, 1, high=255)
COMPONENT_ID = number(int, 0, high=255)
SEED = number(int, 0, high=2**63, open_high=True)  # numpy and torch seeds fit in 64 bits
# Lower bounds a vehicle can fly to (GNSS puts a waypoint within about a metre): finer values
# only cost memory and time (a 1e-9 m step or spacing is a 190 GiB array).
MIN_STEP_M = 0.1
"""Finest ``--step`` and ``--rewire-radius``, metres."""
MIN_WAYPOINT_SPACING_M = 0.5
"""Finest ``--waypoint-spacing``, metres."""
STEP = number(float, MIN_STEP_M)
SPACING = number(float, MIN_WAYPOINT_SPACING_M)


def rewire_radius(text: str) -> float | str:
    """``--rewire-radius``: metres, at least :data:`MIN_STEP_M`, or ``'auto'``."""
    if text == "auto":
        return text
    try:
        return STEP(text)
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"{e}, or 'auto'") from None


MAX_DURATION_MIN = 7 * 24 * 60
"""Longest ``--duration-min`` (a week)."""
DURATION_MIN = number(float, 0.0, high=MAX_DURATION_MIN, open_low=True)
"""A flight duration, minutes: above 0, at most :data:`MAX_DURATION_MIN`."""


DEFAULT_PLANNER = "neural-informed-rrt-star"
"""The planner when none is named (``--planner``, ``uavplan set planner``)."""


def _planners() -> list[str]:
    from .planning.planners import list_planners  # the registry fills as planning loads

    return list_planners()


@dataclass(frozen=True)
class Option:
    """One planning option both front ends take: its flag, parser, default, choices and help.

    Attributes
    ----------
    flag
        The command line's spelling, ``--turn-radius``; ``uavplan set`` takes it without dashes.
    help
        One line for ``--help``.
    type
        The parser of its text (``None``: the text as it is).
    default
        Its value when none is given (``None``: the mission file's, or none).
    choices
        The values it takes, where it is a choice (a function: read when asked).
    metavar
        The placeholder in the usage line.
    """

    flag: str
    help: str
    type: Callable[[str], Any] | None = None
    default: Any = None
    choices: Callable[[], Sequence[str]] | None = None
    metavar: str | None = None

    def add_to(self, parser: argparse.ArgumentParser) -> None:
        """Add this option to a command's parser."""
        extra: dict[str, Any] = {} if self.type is None else {"type": self.type}
        parser.add_argument(
            self.flag,
            default=self.default,
            choices=None if self.choices is None else list(self.choices()),
            metavar=self.metavar,
            help=self.help,
            **extra,
        )

    def parse(self, text: str) -> Any:
        """The value of ``text``, checked as the command line checks it; ``none`` for none.

        Raises
        ------
        argparse.ArgumentTypeError
            The parser's one-line reason.
        ValueError
            Not one of the choices.
        """
        if text == "none" and self.default is None:
            return None
        value = self.type(text) if self.type is not None else text
        if self.choices is not None and value not in self.choices():
            raise ValueError(f"invalid choice {text!r} (choose from {', '.join(self.choices())})")
        return value


PLANNING: dict[str, Option] = {
    o.flag: o
    for o in (
        Option("--planner", "the planner", default=DEFAULT_PLANNER, choices=_planners),
        Option(
            "--time-budget",
            "wall-clock budget, s, of the whole plan from the mission read: workspace, raster, "
            "inference, the search, then smoothing and the route check; a budget the set-up "
            "spends is refused (default: none, --iterations bounds it)",
            type=POSITIVE,
        ),
        Option(
            "--clearance",
            "clearance from zones and fence, m (default: the file's)",
            type=NON_NEGATIVE,
        ),
        Option("--altitude", "altitude above home, m (default: the file's)", type=ALTITUDE),
        Option(
            "--turn-radius",
            "corner radius of the smoothed path, m",
            type=NON_NEGATIVE,
            default=DEFAULT_TURN_RADIUS_M,
        ),
        Option(
            "--acceptance-radius",
            "the autopilot's waypoint acceptance radius (PX4 NAV_ACC_RAD, ArduPilot "
            "WPNAV_RADIUS), m: no leg shorter, corners cut within it kept free, sent as param2",
            type=POSITIVE,
            default=DEFAULT_ACCEPTANCE_RADIUS_M,
            metavar="M",
        ),
        Option(
            "--final-action",
            "what the vehicle does at the goal",
            default=FinalAction.LAND.value,
            choices=lambda: [a.value for a in FinalAction],
        ),
    )
}
"""The planning options of ``uav-planner plan`` that ``uavplan set`` takes too, by flag."""
