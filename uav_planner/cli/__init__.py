"""The ``uav-planner`` command line: a thin layer over the Python API.

Every sub-command is a ``_cmd_<name>(args) -> int`` function and an ``_add_<name>(sub)`` parser
registered in :func:`build_parser`; the parser range-checks every option. Every failure prints one
line on stderr, never a traceback, and exits 2 for bad input, 1 for a runtime failure (see
:func:`main`).
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import UavPlannerError
from ..io.checks import file_name
from .common import DefaultsFormatter, Parser
from .demo import add_bench, add_demo, add_sim
from .learning import add_dataset, add_export_model, add_train
from .plan import add_plan, add_validate
from .survey import add_survey
from .vehicle import add_clear, add_download, add_upload


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command; a bad option is one line on stderr, exit 2."""
    parser = Parser(
        prog="uav-planner",
        description="Plan safe UAV routes around no-fly zones and send them to an autopilot.",
        formatter_class=DefaultsFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (
        add_validate,
        add_plan,
        add_survey,
        add_demo,
        add_bench,
        add_upload,
        add_download,
        add_clear,
        add_sim,
        add_dataset,
        add_train,
        add_export_model,
    ):
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code.

    0: done. 1: a runtime failure (no path found, a MAVLink transfer refused or timed out, a
    simulated flight that left free space). 2: bad input (an option out of range, a mission,
    weights or dataset file that cannot be used, a file that cannot be read or written).
    130: interrupted. Every failure is one line on stderr, never a traceback.
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help, --version, or a bad option (already reported)
        return int(e.code or 0)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING)
    try:
        return int(args.func(args))
    except UavPlannerError as e:  # escaped again: a message may quote what a file holds
        print(f"uav-planner {args.command}: error: {file_name(str(e))}", file=sys.stderr)
        return e.exit_code
    except OSError as e:
        print(f"uav-planner {args.command}: error: {file_name(str(e))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"uav-planner {args.command}: interrupted", file=sys.stderr)
        return 130
