"""The MAVLink link options: connection, signing, timeouts, progress bars."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..io.checks import file_name
from ..options import COMPONENT_ID, NATURAL, POSITIVE, SYSTEM_ID

if TYPE_CHECKING:
    from ..mavlink.client import Vehicle


def progress_bar(args: argparse.Namespace, desc: str) -> Any:
    """A tqdm bar on stderr for large transfers when stderr is a terminal (or ``--progress``)."""
    from tqdm import tqdm

    shown = args.progress or sys.stderr.isatty()
    return tqdm(desc=desc, unit="item", file=sys.stderr, disable=not shown, leave=False)


def transfer_callback(bar: Any) -> Callable[[int, int], None]:
    """A transfer's ``progress(done, total)`` that moves ``bar``."""

    def update(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    return update


def connect_vehicle(args: argparse.Namespace) -> Vehicle:
    """Connect as the link options say; ``--timeout`` starts the overall clock here."""
    import time

    from ..mavlink.discovery import connect

    args.deadline = None if args.timeout is None else time.monotonic() + args.timeout
    return connect(
        args.connection,
        timeout_s=10.0 if args.timeout is None else args.timeout,
        signing_key=passphrase(args),
        step_timeout_s=args.step_timeout,
        retries=args.retries,
        target_system=args.target_system,
        target_component=args.target_component,
        source_system=args.source_system,
        source_component=args.source_component,
    )


def time_left(args: argparse.Namespace) -> float | None:
    """Seconds left of ``--timeout`` (None without it: each transfer by its own deadline)."""
    import time

    return None if args.deadline is None else args.deadline - time.monotonic()


def note_printer(args: argparse.Namespace) -> Callable[[str], None]:
    """Print an upload's notes (fits, warnings, the vehicle's STATUSTEXTs) to stderr, one a line."""

    def note(text: str) -> None:
        print(f"uav-planner {args.command}: note: {text}", file=sys.stderr)

    return note


def link_url(text: str) -> str:
    """An argparse type: a MAVLink connection string (checked, not opened), in pymavlink's form."""
    from ..mavlink.links import normalise_link

    try:
        return normalise_link(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _key(text: str) -> str:
    """An argparse type: a MAVLink 2 signing passphrase (not empty)."""
    if not text:
        raise argparse.ArgumentTypeError("the signing key is empty")
    return text


SIGNING_KEY_ENV = "UAV_PLANNER_SIGNING_KEY"
"""Environment variable a signing passphrase is read from when no option gives one (not in ``ps``)."""
_KEY_FILE_LIMIT = 4096
"""Most bytes read from a signing key file (a passphrase is one line)."""


def _key_file(text: str) -> str:
    """An argparse type: a file whose first line is the signing passphrase; returns the passphrase."""
    from ..errors import MissionFileError
    from ..io.checks import read_bytes, utf8_text

    try:  # a regular file only: a FIFO would block the open or the read forever
        data = read_bytes(Path(text), _KEY_FILE_LIMIT, "signing key file")
    except MissionFileError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    lines = utf8_text(data, "surrogateescape").splitlines()
    if not lines or not lines[0]:
        raise argparse.ArgumentTypeError(
            f"{file_name(text)}: the first line (the passphrase) is empty"
        )
    return lines[0]


def passphrase(args: argparse.Namespace) -> str | None:
    """The signing passphrase: ``--signing-key``, ``--signing-key-file``, or the environment."""
    return args.signing_key or args.signing_key_file or os.environ.get(SIGNING_KEY_ENV) or None


def add_signing_options(p: argparse.ArgumentParser, what: str) -> None:
    """Add ``--signing-key`` and ``--signing-key-file``; ``what`` they do, for the help."""
    keys = p.add_mutually_exclusive_group()
    keys.add_argument(
        "--signing-key",
        type=_key,
        metavar="PASS",
        help=f"{what} with the key SHA-256(PASS), as MAVProxy's `signing setup PASS` "
        f"(visible in ps: prefer --signing-key-file or ${SIGNING_KEY_ENV}) (default: unsigned)",
    )
    keys.add_argument(
        "--signing-key-file",
        type=_key_file,
        metavar="FILE",
        help=f"as --signing-key, with the passphrase on FILE's first line (default: ${SIGNING_KEY_ENV})",
    )


def add_link_options(
    p: argparse.ArgumentParser, url_flag: str = "--connection", *, own_output: bool = True
) -> None:
    """Add the link options: ``url_flag`` (required as ``--connection``), signing, timeouts."""
    required = url_flag == "--connection"
    p.add_argument(
        url_flag,
        dest="connection",
        required=required,
        type=link_url,
        metavar="URL",
        help="connection string: pymavlink's udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
        "tcpin:HOST:PORT, /dev/ttyACM0,57600, or MAVSDK's udp://:14540, tcp://HOST:PORT, "
        "serial:///dev/ttyACM0:57600" + ("" if required else " (default: no upload)"),
    )
    add_signing_options(p, "sign MAVLink 2 messages and require signed answers")
    p.add_argument(
        "--timeout",
        type=POSITIVE,
        metavar="S",
        help="overall bound, seconds: the heartbeat wait and every transfer end within it "
        "(default: 10 s for the heartbeat, then each transfer by its own deadline)",
    )
    p.add_argument(
        "--step-timeout",
        type=POSITIVE,
        default=1.5,
        metavar="S",
        help="seconds each protocol step waits before retrying",
    )
    p.add_argument("--retries", type=NATURAL, default=5, help="retries per protocol step")
    p.add_argument(
        "--target-system",
        type=SYSTEM_ID,
        metavar="ID",
        help="the vehicle's MAVLink system id (default: the only vehicle heard; several is an error)",
    )
    p.add_argument(
        "--target-component",
        type=SYSTEM_ID,
        metavar="ID",
        help="the vehicle's component id (default: its autopilot, else its lowest)",
    )
    p.add_argument(
        "--source-system",
        type=SYSTEM_ID,
        default=255,
        metavar="ID",
        help="our own MAVLink system id, 1-255 (255 is QGroundControl's too)",
    )
    p.add_argument(
        "--source-component",
        type=COMPONENT_ID,
        default=190,
        metavar="ID",
        help="our own MAVLink component id, 0-255 (190: MAV_COMP_ID_MISSIONPLANNER)",
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="show a progress bar even when stderr is not a terminal",
    )
    if own_output:
        p.add_argument("--json", action="store_true", help="print one JSON object")
