"""Plan a mission among UAS geographical zones, the flight window following the route.

The zones that apply depend on how long the flight takes, and that depends on the route, which
depends on the zones. Unless the duration is given, the first estimate comes from the straight
line (:func:`~.rules.flight_for`); when the planned route takes longer, the zones are weighed
again for the longer window and, if more of them apply, the mission is planned again. A longer
window can only add zones, so this ends, at the latest once every zone applies.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

from ..mission import Mission
from .model import UasZone
from .rules import AirspaceReport, Flight, assess, estimate_duration_s

if TYPE_CHECKING:
    from ..planning.result import PlanResult


def plan_in_airspace(
    plan: Callable[[Mission], PlanResult],
    zones: Sequence[UasZone],
    mission: Mission,
    flight: Flight,
    *,
    duration_given: bool,
) -> tuple[PlanResult, AirspaceReport]:
    """Plan ``mission`` with the zones that apply to ``flight`` as no-fly zones.

    Parameters
    ----------
    plan
        Plans a mission, e.g. ``lambda m: planner.plan(m)``.
    zones
        The zones read.
    mission
        The mission without them.
    flight
        The flight (its duration a first estimate unless ``duration_given``).
    duration_given
        Whether the duration was given; otherwise it follows the planned route.

    Returns
    -------
    tuple
        The plan of the last mission planned, and the report whose applied zones it avoids.

    Raises
    ------
    MissionError
        The home or goal lies in an applied zone.
    """
    report = assess(zones, mission, flight)
    while True:
        result = plan(report.mission())
        if duration_given or not result.success:
            return result, report
        needed = estimate_duration_s(result.smoothed.length_m, flight.altitude_m)
        if needed <= report.flight.duration_s:
            return result, report
        longer = assess(zones, mission, replace(report.flight, duration_s=needed))
        grew = longer.applied_ids() != report.applied_ids()
        report = longer
        if not grew:
            return result, report
