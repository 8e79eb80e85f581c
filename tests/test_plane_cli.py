"""The plane's options of ``demo`` and ``sim``: the wind, and what only a plane can take."""

from __future__ import annotations

import argparse

import pytest

from uav_planner.cli import main
from uav_planner.cli.common import airframe_of
from uav_planner.options import wind
from uav_planner.vehicle import Firmware, VehicleKind


@pytest.mark.parametrize(
    ("text", "east_north"),
    [("10,270", (10.0, 0.0)), ("10,0", (0.0, -10.0)), ("4,135", (-2.828, 2.828)), ("0,0", (0, 0))],
)
def test_wind_is_speed_and_the_direction_it_blows_from(
    text: str, east_north: tuple[float, float]
) -> None:
    assert wind(text) == pytest.approx(east_north, abs=1e-3)


@pytest.mark.parametrize("bad", ["10", "10,", "-1,90", "nan,0", "10,inf", "a,b"])
def test_a_bad_wind_is_refused(bad: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=r"SPEED,DIR|wind"):
        wind(bad)


def test_the_airframe_follows_the_vehicle_and_the_firmware() -> None:
    plane = argparse.Namespace(vehicle="plane", cruise_speed=25.0, max_bank=35.0)
    af = airframe_of(plane, None, 12)
    assert af is not None and af.kind is VehicleKind.FIXED_WING
    assert (af.firmware, af.cruise_m_s, af.max_bank_deg) == (Firmware.PX4, 25.0, 35.0)
    from_file = argparse.Namespace(vehicle="file", cruise_speed=20.0, max_bank=30.0)
    vtol = airframe_of(from_file, 22, 3)
    assert vtol is not None and vtol.kind is VehicleKind.VTOL
    assert vtol.firmware is Firmware.ARDUPLANE
    assert airframe_of(from_file, 2, 3) is None  # a quadrotor's file
    assert airframe_of(argparse.Namespace(vehicle="multicopter"), 1, 3) is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["demo", "--wind", "5,90", "--no-fly"], "--wind: for a plane only"),
        (["demo", "--flavour", "px4", "--no-fly"], "--flavour: for a plane only"),
        (["demo", "--vehicle", "plane", "--wind", "25,0"], "the wind: wind must be in"),
        (["demo", "--vehicle", "plane", "--max-bank", "95"], "--cruise-speed/--max-bank"),
        (["sim", "--wind", "5,90", "--duration", "1"], "--wind: for a plane only"),
    ],
)
def test_plane_options_without_a_plane_exit_2_on_one_line(
    argv: list[str], message: str, tmp_path: object, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "--out", str(tmp_path)] if argv[0] == "demo" else argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
