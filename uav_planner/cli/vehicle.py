"""``upload``, ``download`` and ``clear``: a vehicle's mission, geofence and rally points."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..io.checks import file_name
from ..io.outputs import check_outputs
from ..uploads import UPLOAD_PARTS, sets_from_file
from ..vocabulary import MissionType
from .common import Commands, add_fence_near_route, command
from .link import (
    add_link_options,
    connect_vehicle,
    note_printer,
    progress_bar,
    time_left,
    transfer_callback,
)


def _cmd_upload(args: argparse.Namespace) -> int:
    import time

    from ..mavlink.upload import upload_checked

    sets_for = sets_from_file(
        args.file, args.only, fence=args.fence, fence_near_route_m=args.fence_near_route
    )
    started = time.monotonic()
    with connect_vehicle(args) as vehicle:
        sets, notes = sets_for(vehicle.flavour)
        with progress_bar(args, "upload") as bar:
            sent = upload_checked(
                vehicle,
                sets,
                notes,
                verify=not args.no_verify,
                progress=transfer_callback(bar),
                timeout_s=time_left(args),
                notify=note_printer(args),
            )
    report = sent.to_dict(args.connection, seconds=time.monotonic() - started)
    if args.json:
        print(json.dumps(report))
    else:
        done = ", ".join(f"{u['items']} {u['type']} items" for u in report["uploads"])
        check = "" if args.no_verify else ", verified"
        print(f"uploaded {done} to system {report['system']} ({report['flavour']}){check}")
    return 0


def _cmd_download(args: argparse.Namespace) -> int:
    from ..errors import MissionFileError
    from ..io.wpl import write_wpl

    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in (".plan", ".waypoints", ".txt"):
        raise MissionFileError(
            out,
            "",
            "downloads are written as .plan (mission, fence and rally) or .waypoints "
            "(QGC WPL 110, one mission type) files",
        )
    if suffix == ".plan" and args.type is not None:
        raise MissionFileError(
            out, "", "a .plan holds the mission, fence and rally points: --type is for .waypoints"
        )
    check_outputs({}, {"--out": args.out})
    kind = "plan" if suffix == ".plan" else args.type or "mission"
    with connect_vehicle(args) as vehicle, progress_bar(args, f"download {kind}") as bar:
        if suffix == ".plan":
            from ..io.export import write_held
            from ..mavlink.download import download_held

            held, items, counts = download_held(
                vehicle, progress=transfer_callback(bar), timeout_s=time_left(args)
            )
            write_held(out, held, items, vehicle.flavour)
        else:
            items = vehicle.download(
                MissionType[kind.upper()],
                progress=transfer_callback(bar),
                timeout_s=time_left(args),
            )
            write_wpl(out, items)
            counts = {kind: len(items)}
        system, flavour = vehicle.target[0], vehicle.flavour.value
    if args.json:
        print(
            json.dumps(
                {
                    "connection": args.connection,
                    "system": system,
                    "flavour": flavour,
                    "downloads": [{"type": k, "items": n} for k, n in counts.items()],
                    "out": str(out),
                }
            )
        )
    else:
        done = ", ".join(f"{n} {k}" for k, n in counts.items())
        print(f"downloaded {done} items from system {system} ({flavour}) to {file_name(out)}")
    return 0


def _cmd_clear(args: argparse.Namespace) -> int:
    kinds = ("mission", "fence", "rally") if args.type == "all" else (args.type,)
    with connect_vehicle(args) as vehicle:
        # One MISSION_CLEAR_ALL per list, not one of type ALL: not every autopilot takes ALL.
        for kind in kinds:
            vehicle.clear(MissionType[kind.upper()], timeout_s=time_left(args))
        system, flavour = vehicle.target[0], vehicle.flavour.value
    if args.json:
        doc = {"connection": args.connection, "system": system, "flavour": flavour}
        print(json.dumps({**doc, "cleared": list(kinds)}))
    else:
        print(f"cleared the {', '.join(kinds)} of system {system} ({flavour})")
    return 0


def add_upload(sub: Commands) -> None:
    """Add ``upload``."""
    text = "upload a mission (and geofence) to a vehicle and verify it"
    p = command(sub, "upload", text, _cmd_upload)
    p.add_argument("file", help="a .plan or .waypoints (QGC WPL 110) file")
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--fence", action="store_true", help="also upload the .plan's geofence and rally points"
    )
    which.add_argument(
        "--only",
        type=_upload_parts,
        metavar="PARTS",
        help="upload only these parts of a .plan, in this order: any of mission,fence,rally "
        "(comma-separated); a mission not sent is not checked against the fence "
        "(default: mission; with --fence all three)",
    )
    p.add_argument(
        "--no-verify", action="store_true", help="do not read the items back to compare them"
    )
    add_fence_near_route(p)
    add_link_options(p)


def _upload_parts(text: str) -> tuple[str, ...]:
    """``--only``'s parts, each once, in the order of :data:`UPLOAD_PARTS`."""
    names = {n.strip() for n in text.split(",")}
    unknown = sorted(names - set(UPLOAD_PARTS))
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"expected any of {','.join(UPLOAD_PARTS)} separated by commas, got {text!r}"
        )
    return tuple(n for n in UPLOAD_PARTS if n in names)


def add_download(sub: Commands) -> None:
    """Add ``download``."""
    text = "read a vehicle's mission, geofence or rally points"
    p = command(sub, "download", text, _cmd_download)
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="FILE.plan: mission, fence and rally points as one QGroundControl plan; "
        "FILE.waypoints: one of them as QGC WPL 110",
    )
    p.add_argument(
        "--type",
        choices=("mission", "fence", "rally"),
        help="what a .waypoints file gets (default: mission)",
    )
    add_link_options(p)


def add_clear(sub: Commands) -> None:
    """Add ``clear``."""
    text = "clear a vehicle's mission, geofence or rally points (MISSION_CLEAR_ALL)"
    p = command(sub, "clear", text, _cmd_clear)
    p.add_argument(
        "--type",
        choices=("mission", "fence", "rally", "all"),
        default="mission",
        help="what to clear",
    )
    add_link_options(p)
