"""``uavplan set``: the CLI's option names, parsers and checks (no MAVProxy needed)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from uav_planner.cli import build_parser
from uav_planner.errors import OptionsError
from uav_planner.items import RouteStyle
from uav_planner.mavproxy.options import PlanSettings
from uav_planner.mission import FinalAction


def _plan_option(flag: str) -> argparse.Action:
    """``uav-planner plan``'s option ``flag`` as the command line's parser holds it."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return next(a for a in sub.choices["plan"]._actions if flag in a.option_strings)


def test_defaults_are_the_cli_defaults_and_keys_are_its_option_names() -> None:
    s = PlanSettings()
    assert s.planner == _plan_option("--planner").default
    assert s.turn_radius == _plan_option("--turn-radius").default
    assert s.final_action == _plan_option("--final-action").default
    assert s.set("final-action", "rtl").set("acceptance-radius", "3").style == RouteStyle(
        FinalAction.RTL, 3.0
    )
    for key in PlanSettings.names():
        if key not in ("fallback", "acceptance-radius"):
            assert _plan_option(f"--{key}").option_strings == [f"--{key}"]


def test_values_are_checked_as_the_cli_checks_them() -> None:
    s = PlanSettings().set("clearance", "2.5").set("planner", "rrt-star").set("time-budget", "0.2")
    assert (s.clearance, s.planner, s.time_budget) == (2.5, "rrt-star", 0.2)
    assert s.set("time-budget", "none").time_budget is None
    assert s.set("fallback", "rtl").fallback_action.value == "rtl"
    assert "clearance=2.5" in s.show()
    for key, value, why in [
        ("clearance", "-1", "outside"),
        ("turn-radius", "nan", "finite"),
        ("planner", "astar", "invalid choice"),
        ("final-action", "hover", "invalid choice"),
        ("fallback", "land", "invalid choice"),
        ("acceptance-radius", "0", "outside"),
        ("speed", "3", "unknown setting"),
    ]:
        with pytest.raises(OptionsError, match=why):
            s.set(key, value)


def test_altitude_has_the_readers_cap(capsys: pytest.CaptureFixture[str]) -> None:
    from uav_planner.cli import main
    from uav_planner.io.checks import MAX_ALTITUDE_M

    assert PlanSettings().set("altitude", str(MAX_ALTITUDE_M)).altitude == MAX_ALTITUDE_M
    with pytest.raises(OptionsError, match=r"altitude: 50000 is outside \[0, 10000\]"):
        PlanSettings().set("altitude", "50000")
    mission = Path(__file__).resolve().parents[1] / "missions/bench/sparse_1.json"
    assert main(["plan", str(mission), "--altitude", "50000"]) == 2
    assert "50000 is outside [0, 10000]" in capsys.readouterr().err
