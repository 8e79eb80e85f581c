"""Exit codes: bad input exits 2 with one line on stderr, whichever sub-command and option."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uav_planner.cli import main

ROOT = Path(__file__).resolve().parents[1]
MAP = str(ROOT / "missions" / "bench" / "sparse_1.json")
LINK = ["--connection", "udpout:127.0.0.1:14550"]

# (argv, a fragment of the one-line message); none of these gets as far as planning or a link.
BAD_OPTIONS = [
    (["plan", MAP, "--alpha", "2"], "argument --alpha: 2 is outside [0, 1]"),
    (["plan", MAP, "--alpha", "nan"], "argument --alpha: expected a finite number, got 'nan'"),
    (["plan", MAP, "--turn-radius", "-1"], "argument --turn-radius: -1 is outside [0, inf)"),
    (["plan", MAP, "--time-budget", "0"], "argument --time-budget: 0 is outside (0, inf)"),
    (["plan", MAP, "--iterations", "0"], "argument --iterations: 0 is outside [1, 10000000]"),
    (["plan", MAP, "--iterations", "1.5"], "argument --iterations: expected an integer"),
    (["plan", MAP, "--step", "0"], "argument --step: 0 is outside [0.1, inf)"),
    (["plan", MAP, "--rewire-radius", "x"], "argument --rewire-radius: expected a number"),
    (["plan", MAP, "--rewire-radius", "-2"], "-2 is outside [0.1, inf), or 'auto'"),
    (["plan", MAP, "--seed", "-1"], "argument --seed: -1 is outside [0, 2**63)"),
    (["plan", MAP, "--clearance", "-1"], "argument --clearance: -1 is outside [0, inf)"),
    (["plan", MAP, "--altitude", "inf"], "argument --altitude: expected a finite number"),
    (["plan", MAP, "--waypoint-spacing", "0"], "argument --waypoint-spacing: 0 is outside"),
    (["plan", MAP, "--out", "x.kml"], "argument --out: x.kml: use a .plan, .waypoints, .geojson"),
    (["plan", MAP, "--out", "x.txt"], "argument --out: x.txt: use a .plan, .waypoints, .geojson"),
    (["plan", MAP, "--record", "x.png"], "argument --record: x.png: use a .rrd file"),
    (["plan", MAP, "--plot", "x.pdf"], "argument --plot: x.pdf: use a .png file"),
    (["plan", MAP, "--planner", "nope"], "argument --planner: invalid choice: 'nope'"),
    (["plan", MAP, "--goal", "47.4"], "argument --goal: expected LAT,LON in degrees"),
    (["plan", MAP, "--goal", "95,8.5"], "argument --goal: latitude 95 is out of range"),
    (["plan", MAP, "--goal", "47,200"], "argument --goal: longitude 200 is out of range"),
    (["plan", MAP, "--flavour", "apm"], "argument --flavour: invalid choice: 'apm'"),
    (["plan", MAP, "--upload", "udpout:127.0.0.1"], "expected udpout:HOST:PORT"),
    (["plan", MAP, "--upload", "tcp:127.0.0.1:0"], "argument --upload: port 0 is outside"),
    (["plan", MAP, "--timeout", "0"], "argument --timeout: 0 is outside (0, inf)"),
    (["plan", MAP, "--step-timeout", "-1"], "argument --step-timeout: -1 is outside"),
    (["plan", MAP, "--retries", "-1"], "argument --retries: -1 is outside [0, inf)"),
    (["plan", MAP, "--signing-key", ""], "argument --signing-key: the signing key is empty"),
    (["plan"], "the following arguments are required: mission"),
    (["validate", MAP, "--goal", "x,y"], "argument --goal: expected LAT,LON in degrees"),
    (["demo", "--time-scale", "0"], "argument --time-scale: 0 is outside (0, inf)"),
    (["demo", "--flight-timeout", "-5"], "argument --flight-timeout: -5 is outside"),
    (["demo", "--seed", "x"], "argument --seed: expected an integer, got 'x'"),
    (["bench", "--runs", "0"], "argument --runs: 0 is outside [1, inf)"),
    (["bench", "--iterations", "-3"], "argument --iterations: -3 is outside [1, 10000000]"),
    (["bench", "--time-budget", "0"], "argument --time-budget: 0 is outside (0, inf)"),
    (["upload", "x.plan", *LINK, "--retries", "x"], "argument --retries: expected an integer"),
    (["upload", "x.plan", "--connection", "udpin:127.0.0.1:70000"], "port 70000 is outside"),
    (["upload", "x.plan", "--connection", "/dev/ttyACM0,fast"], "bad baud rate 'fast'"),
    (["upload", "x.plan"], "the following arguments are required: --connection"),
    (["download", "--out", "x.waypoints", *LINK, "--type", "all"], "argument --type: invalid"),
    (["download", "--out", "x.waypoints", *LINK, "--timeout", "0"], "argument --timeout: 0"),
    (["sim", "--loss", "1"], "argument --loss: 1 is outside [0, 1)"),
    (["sim", "--loss", "-0.1"], "argument --loss: -0.1 is outside [0, 1)"),
    (["sim", "--duplicate", "1.5"], "argument --duplicate: 1.5 is outside [0, 1]"),
    (["sim", "--delay", "-1"], "argument --delay: -1 is outside [0, inf)"),
    (["sim", "--speed", "0"], "argument --speed: 0 is outside (0, inf)"),
    (["sim", "--time-scale", "0"], "argument --time-scale: 0 is outside (0, inf)"),
    (["sim", "--duration", "0"], "argument --duration: 0 is outside (0, inf)"),
    (["sim", "--seed", "-1"], "argument --seed: -1 is outside [0, 2**63)"),
    (["sim", "--listen", "udpin:127.0.0.1:99999"], "argument --listen: port 99999 is outside"),
    (["sim", "--listen", "tcpin:127.0.0.1:x"], "expected tcpin:HOST:PORT"),
    (["dataset", "--maps", "0", "--out", "d"], "argument --maps: 0 is outside [1, inf)"),
    (["dataset", "--maps", "2", "--out", "d", "--workers", "0"], "argument --workers: 0"),
    (["dataset", "--maps", "2", "--out", "d", "--pairs-per-map", "0"], "--pairs-per-map: 0"),
    (["dataset", "--maps", "2", "--out", "d", "--clearance-px", "-1"], "--clearance-px: -1"),
    (["train", "--data", "d", "--out", "m.pt", "--epochs", "0"], "argument --epochs: 0"),
    (["train", "--data", "d", "--out", "m.pt", "--lr", "0"], "argument --lr: 0 is outside"),
    (["train", "--data", "d", "--out", "m.pt", "--val-fraction", "1"], "(0, 1)"),
    (["train", "--data", "d", "--out", "m.pt", "--batch-size", "0"], "--batch-size: 0"),
    (["train", "--data", "d", "--out", "m.pt", "--threads", "0"], "argument --threads: 0"),
    (["train", "--data", "d", "--out", "m.pt", "--max-minutes", "0"], "--max-minutes: 0"),
    (["train", "--data", "d", "--out", "m.pt", "--bce-weight", "-1"], "--bce-weight: -1"),
    (["train", "--data", "d", "--out", "m.pt", "--precision", "fp16"], "invalid choice: 'fp16'"),
    (["nope"], "argument COMMAND: invalid choice: 'nope'"),
]


def _one_error_line(capsys: pytest.CaptureFixture[str], command: str) -> str:
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"uav-planner{command}: error: "), lines[0]
    return lines[0]


@pytest.mark.parametrize(("argv", "message"), BAD_OPTIONS, ids=lambda v: " ".join(v)[-60:])
def test_a_bad_option_exits_2_with_one_line(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    command = "" if argv == ["nope"] else f" {argv[0]}"
    assert message in _one_error_line(capsys, command)


def test_bad_files_exit_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    survey = tmp_path / "survey.plan"
    doc = json.loads((ROOT / "missions" / "default.plan").read_text())
    scan = {"type": "ComplexItem", "complexItemType": "StructureScan", "version": 3}
    doc["mission"]["items"].insert(1, scan)
    survey.write_text(json.dumps(doc))
    in_qgc = "survey.plan: mission.items[1]: a structure scan (StructureScan): QGroundControl"
    kml = tmp_path / "x.kml"
    kml.write_text('<?xml version="1.0"?><kml><Placemark/></kml>\n')
    cases = [
        (["validate", str(survey)], in_qgc),
        (["upload", str(survey), *LINK], in_qgc),
        (["plan", str(survey), "--planner", "rrt-star"], in_qgc),
        (
            ["plan", MAP, "--planner", "neural-rrt-star", "--weights", str(tmp_path / "w.pt")],
            "w.pt: no such weights file",
        ),
        (["validate", str(tmp_path / "nope.plan")], "no such file"),
        (["bench", "--maps", str(tmp_path), "--out", str(tmp_path / "b")], "no *.json maps"),
        (["upload", str(kml), *LINK], "x.kml: not a mission file: not JSON and not QGC WPL"),
        (["download", "--out", str(tmp_path / "x.kml"), *LINK], "written as .plan (mission"),
        (["download", "--out", str(tmp_path / "x.plan"), "--type", "fence", *LINK], "--type is"),
        (["train", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "m.pt")], "none"),
        # An output that cannot be written: the route is planned, then nothing is written.
        (["plan", MAP, "--planner", "rrt-star", "--out", "/dev/null/x.plan"], "/dev/null"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in _one_error_line(capsys, f" {argv[0]}"), argv


def test_help_and_version_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "--help"]) == 0
    assert "usage: uav-planner plan" in capsys.readouterr().out
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("uav-planner ")
