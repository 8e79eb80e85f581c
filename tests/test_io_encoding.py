"""Text encodings: a UTF-8 byte-order mark is read past, every other encoding is one clean line.

Windows editors start UTF-8 files with a BOM (``EF BB BF``) and end lines with CRLF; such a copy
of a mission, zone or ``.waypoints`` file reads as the original does. UTF-16, UTF-32 and Latin-1
files are refused as :mod:`uav_planner.io.checks` words it: ``byte N: not UTF-8 text``.
"""

from __future__ import annotations

import codecs
import json
from pathlib import Path
from typing import Any

import pytest

from uav_planner.cli import build_parser, main
from uav_planner.errors import MissionFileError
from uav_planner.io import load_mission
from uav_planner.io.qgc_plan import read_plan_items
from uav_planner.io.wpl import read_wpl, wpl_text, write_wpl
from uav_planner.io.zones import load_zones
from uav_planner.mission import Flavour

ROOT = Path(__file__).resolve().parents[1]
PLAN = ROOT / "missions" / "default.plan"
LOCAL = ROOT / "missions" / "bench" / "medium_1.json"
ZONES = sorted((ROOT / "tests" / "data" / "zones").iterdir())
SITE_ZONES = ROOT / "missions" / "zones" / "industrial_park.geojson"
"""Zones of which some apply to ``PLAN``."""
AT = "2026-06-01T10:00:00Z"
"""A fixed take-off time, so that two zone reports are alike."""


def _copy(src: Path, folder: Path, *, bom: bool = True, crlf: bool = False) -> Path:
    """A copy of ``src`` in ``folder``; as a Windows editor saves it: a BOM first, maybe CRLF."""
    data = src.read_bytes()
    if crlf:
        data = data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")
    folder.mkdir(exist_ok=True)
    out = folder / src.name
    out.write_bytes(codecs.BOM_UTF8 + data if bom else data)
    return out


@pytest.mark.parametrize("crlf", [False, True], ids=["bom", "bom-crlf"])
def test_a_bom_copy_loads_as_the_original(tmp_path: Path, crlf: bool) -> None:
    for src in (PLAN, LOCAL):
        assert load_mission(_copy(src, tmp_path / "win", crlf=crlf)) == load_mission(src)
    for src in ZONES:
        assert load_zones(_copy(src, tmp_path / "win", crlf=crlf)) == load_zones(src)
    wpl = tmp_path / "route.waypoints"
    write_wpl(wpl, read_plan_items(PLAN, flavour=Flavour.ARDUPILOT, check_mission=False)[0])
    copy = _copy(wpl, tmp_path / "win", crlf=crlf)
    assert wpl_text(read_wpl(copy)) == wpl_text(read_wpl(wpl)) == wpl.read_text()


def test_validate_reads_bom_files_as_the_originals(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def validate(folder: Path, *, bom: bool) -> Any:
        plan, local, zones = (_copy(f, folder, bom=bom) for f in (PLAN, LOCAL, SITE_ZONES))
        argv = ["validate", str(plan), str(local), "--zones", str(zones), "--at", AT, "--json"]
        assert main(argv) == 0
        out, err = capsys.readouterr()
        assert err == ""
        return json.loads(out.replace(str(folder), "DIR"))

    plain = validate(tmp_path / "plain", bom=False)
    assert plain["valid"] == 2
    assert any(z["applied"] for z in plain["missions"][0]["zones"])
    assert validate(tmp_path / "win", bom=True) == plain


def test_a_bom_in_the_signing_key_file_is_not_part_of_the_passphrase(tmp_path: Path) -> None:
    key = tmp_path / "key"
    key.write_bytes(codecs.BOM_UTF8 + b"s\xc3\xa9same\r\n")
    argv = ["upload", "r.waypoints", "--connection", "udpout:127.0.0.1:9"]
    args = build_parser().parse_args([*argv, "--signing-key-file", str(key)])
    assert args.signing_key_file == "sésame"


WIDE = ["utf-16", "utf-16-le", "utf-16-be", "utf-32", "utf-32-be"]
"""UTF-16 and UTF-32, with a BOM (Python's plain names) and without: ASCII text in them decodes as
UTF-8, NULs between the letters."""


@pytest.mark.parametrize("encoding", [*WIDE, "latin-1"])
def test_a_plan_in_another_encoding_is_one_clean_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], encoding: str
) -> None:
    plan = tmp_path / "site.plan"
    plan.write_bytes(PLAN.read_text(encoding="utf-8").replace("Zurich", "Zürich").encode(encoding))
    with pytest.raises(MissionFileError, match=r": byte \d+: not UTF-8 text \(save the file as"):
        load_mission(plan)
    assert main(["validate", str(plan)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"uav-planner validate: error: {plan}: byte ")
    assert line.endswith(": not UTF-8 text (save the file as UTF-8)")


@pytest.mark.parametrize("encoding", WIDE)
def test_waypoints_and_zones_in_utf16_or_utf32_are_refused(tmp_path: Path, encoding: str) -> None:
    wpl = tmp_path / "route.waypoints"
    wpl.write_bytes(
        wpl_text(read_plan_items(PLAN, flavour=Flavour.PX4, check_mission=False)[0]).encode(
            encoding
        )
    )
    with pytest.raises(MissionFileError, match="not UTF-8 text"):
        read_wpl(wpl)
    zone = tmp_path / "zones.json"
    zone.write_bytes(ZONES[0].read_text(encoding="utf-8").encode(encoding))
    with pytest.raises(MissionFileError, match="not UTF-8 text"):
        load_zones(zone)
