"""Every connection form users paste: pymavlink's and MAVSDK's, or a one-line hint."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from uav_planner.cli import main
from uav_planner.errors import LinkError
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.links import normalise_link, parse_link_url, serial_problem


@pytest.mark.parametrize(
    ("url", "pymavlink"),
    [
        ("udpin:127.0.0.1:14550", "udpin:127.0.0.1:14550"),
        ("udpout:127.0.0.1:14550", "udpout:127.0.0.1:14550"),
        ("udp:127.0.0.1:14550", "udp:127.0.0.1:14550"),
        ("tcp:127.0.0.1:5760", "tcp:127.0.0.1:5760"),
        ("tcpin:0.0.0.0:5760", "tcpin:0.0.0.0:5760"),
        ("/dev/ttyACM0", "/dev/ttyACM0"),
        ("/dev/ttyACM0,57600", "/dev/ttyACM0,57600"),
        ("/dev/ttyUSB0:921600", "/dev/ttyUSB0,921600"),
        # MAVSDK's URLs: no host means every interface, as MAVSDK has it.
        ("udp://:14540", "udpin:0.0.0.0:14540"),
        ("udp://127.0.0.1:14540", "udpin:127.0.0.1:14540"),
        ("udpin://0.0.0.0:14540", "udpin:0.0.0.0:14540"),
        ("udpout://127.0.0.1:14580", "udpout:127.0.0.1:14580"),
        ("tcp://127.0.0.1:5760", "tcp:127.0.0.1:5760"),
        ("tcpout://127.0.0.1:5760", "tcp:127.0.0.1:5760"),
        ("tcpin://:5760", "tcpin:0.0.0.0:5760"),
        ("serial:///dev/ttyACM0:57600", "/dev/ttyACM0,57600"),
        ("serial:///dev/ttyACM0", "/dev/ttyACM0"),
    ],
)
def test_every_form_becomes_pymavlinks(url: str, pymavlink: str) -> None:
    assert normalise_link(url) == pymavlink


def test_serial_forms_split_into_device_and_baud() -> None:
    assert parse_link_url("serial:///dev/ttyACM0:57600") == ("/dev/ttyACM0", 57600)
    assert parse_link_url("/dev/ttyS1") == ("/dev/ttyS1", 115200)
    assert parse_link_url("udp://:14540") == ("udpin:0.0.0.0:14540", 115200)


@pytest.mark.parametrize(
    ("url", "hint"),
    [
        ("127.0.0.1:14550", "use udpin:127.0.0.1:14550 to listen"),
        ("localhost:5760", "or udpout:localhost:5760 to send"),
        ("udpin:14550", "e.g. udpin:0.0.0.0:14550"),
        ("udpout://:14550", "expected udpout:HOST:PORT"),
        ("http://127.0.0.1:14550", "unknown link type http://"),
        ("serial_flowcontrol:///dev/ttyACM0:57600", "flow control is not supported"),
        ("serial:///dev/ttyACM0:fast", "(e.g. /dev/ttyACM0,57600)"),
        ("vehicle", "not a connection string: 'vehicle'; use udpin:HOST:PORT"),
    ],
)
def test_a_wrong_form_gets_a_hint(url: str, hint: str) -> None:
    with pytest.raises(ValueError) as e:
        normalise_link(url)
    assert hint in str(e.value) and "\n" not in str(e.value)


def test_a_missing_or_non_serial_device_is_bad_input(tmp_path: Path) -> None:
    assert "no such serial device /nonexistent/ttyACM9" in str(
        serial_problem("/nonexistent/ttyACM9")
    )
    plain = tmp_path / "not-a-port"
    plain.write_text("x")  # pymavlink would read a regular file as a log
    assert "is not a serial device" in str(serial_problem(str(plain)))
    with pytest.raises(LinkError, match="no such serial device") as e:
        connect("serial:///nonexistent/ttyACM9:57600", timeout_s=0.1)
    assert e.value.exit_code == 2


def test_a_pty_is_a_serial_device() -> None:
    master, slave = os.openpty()
    try:
        assert serial_problem(os.ttyname(slave)) is None
    finally:
        os.close(master)
        os.close(slave)


def test_cli_link_errors_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "m.waypoints")
    argv = ["download", "--out", out, "--connection"]
    assert main([*argv, "/dev/nonexistent-ttyACM9,57600", "--timeout", "1"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "no such serial device /dev/nonexistent-ttyACM9" in err[0]
    assert main([*argv, "127.0.0.1:14550"]) == 2
    assert "use udpin:127.0.0.1:14550" in capsys.readouterr().err
    for flag, value, bound in (
        ("--source-system", "0", "[1, 255]"),
        ("--source-system", "256", "[1, 255]"),
        ("--source-component", "-1", "[0, 255]"),
    ):
        assert main([*argv, "udpout:127.0.0.1:14550", flag, value]) == 2
        assert f"argument {flag}: {value} is outside {bound}" in capsys.readouterr().err


def test_sim_does_not_take_the_ground_stations_port() -> None:
    from uav_planner.cli import build_parser
    from uav_planner.cli.demo import SIM_LISTEN

    listen = build_parser().parse_args(["sim"]).listen
    assert listen == SIM_LISTEN and not listen.endswith((":14550", ":14540"))
