"""The settings of ``uavplan set KEY VALUE``: the CLI's option names, parsers and checks.

Each key is an option of ``uav-planner plan`` without its dashes, parsed and range-checked by that
option's own parser (:data:`uav_planner.options.PLANNING`, which the command line reads too), so
the console takes exactly what the command line takes. ``fallback`` is the module's own: what the vehicle is told when no route exists.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, fields, replace
from typing import Any

from ..errors import OptionsError
from ..items import DEFAULT_ACCEPTANCE_RADIUS_M, RouteStyle
from ..mission import DEFAULT_ALTITUDE_M, FinalAction
from ..options import PLANNING

DEFAULT_CLEARANCE_M = 5.0
"""Clearance when none is set: the fence module holds no clearance, and the CLI's default is the
mission file's (5 m in the bundled missions), metres."""

DEFAULT_TIME_BUDGET_S = 0.4
"""Wall-clock budget of one plan when none is set, seconds: an in-flight replan must be planned
(with a second try without the model on half the budget), sent and read back within a second
even on a busy machine (the CLI's default is none)."""

_FALLBACKS = (FinalAction.LOITER.value, FinalAction.RTL.value)


@dataclass(frozen=True)
class PlanSettings:
    """What ``uavplan plan`` and in-flight replanning use (metres, seconds).

    Attributes
    ----------
    planner
        Recipe name (``--planner``).
    clearance
        Clearance from zones and the fence's edge (``--clearance``).
    altitude
        Flight altitude above home (``--altitude``).
    turn_radius
        Corner radius of the smoothed route (``--turn-radius``).
    time_budget
        Wall-clock budget of one plan, or ``None`` (``--time-budget``; default
        :data:`DEFAULT_TIME_BUDGET_S`).
    acceptance_radius
        Waypoint acceptance radius (``--acceptance-radius``).
    final_action
        ``land``, ``rtl`` or ``loiter`` at the goal (``--final-action``).
    fallback
        ``loiter`` or ``rtl`` when no route exists in flight.
    """

    planner: str = PLANNING["--planner"].default
    clearance: float = DEFAULT_CLEARANCE_M
    altitude: float = DEFAULT_ALTITUDE_M
    turn_radius: float = PLANNING["--turn-radius"].default
    time_budget: float | None = DEFAULT_TIME_BUDGET_S
    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS_M
    final_action: str = PLANNING["--final-action"].default
    fallback: str = FinalAction.LOITER.value

    @staticmethod
    def names() -> list[str]:
        """The keys ``uavplan set`` takes, as the CLI spells the options (``turn-radius``)."""
        return [f.name.replace("_", "-") for f in fields(PlanSettings)]

    def set(self, key: str, text: str) -> PlanSettings:
        """These settings with ``key`` set from ``text``, checked as the CLI checks it.

        Raises
        ------
        OptionsError
            An unknown key, or a value the CLI would refuse (one line, naming both).
        """
        name = key.replace("-", "_")
        if name not in {f.name for f in fields(PlanSettings)}:
            raise OptionsError(f"unknown setting {key!r}; one of {', '.join(self.names())}")
        try:
            value = _parse(key, text)
        except (argparse.ArgumentTypeError, ValueError) as e:
            raise OptionsError(f"{key}: {e}") from None
        return replace(self, **{name: value})

    def show(self) -> str:
        """One line: every setting as ``key=value``."""
        return " ".join(f"{k}={getattr(self, k.replace('-', '_'))}" for k in self.names())

    @property
    def final(self) -> FinalAction:
        """:attr:`final_action` as the enum."""
        return FinalAction(self.final_action)

    @property
    def style(self) -> RouteStyle:
        """The items' style: :attr:`final` and :attr:`acceptance_radius` (metres)."""
        return RouteStyle(self.final, self.acceptance_radius)

    @property
    def fallback_action(self) -> FinalAction:
        """:attr:`fallback` as the enum."""
        return FinalAction(self.fallback)


def _parse(key: str, text: str) -> Any:
    if key == "fallback":
        if text not in _FALLBACKS:
            raise ValueError(f"invalid choice {text!r} (choose from {', '.join(_FALLBACKS)})")
        return text
    return PLANNING[f"--{key}"].parse(text)
