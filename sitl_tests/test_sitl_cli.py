"""``uav-planner upload``, ``download`` and ``sim`` against the simulated vehicle."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from sitl_helpers import ROOT, MakeSim, held_as_sent, straight_route

from uav_planner.cli import main
from uav_planner.io import load_mission
from uav_planner.io.export import write_mission
from uav_planner.io.qgc_plan import read_plan_items
from uav_planner.io.wpl import read_wpl, write_wpl
from uav_planner.items import RouteStyle, fence_items, rally_items
from uav_planner.mavlink.discovery import connect
from uav_planner.mavlink.upload import upload_plan
from uav_planner.mavlink.wire import signing_key
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.planning.planners import Planner
from uav_planner.vocabulary import MissionType


def test_upload_and_download_waypoints(
    make_sim: MakeSim, sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = make_sim()
    items = straight_route(sparse_mission, 60, Flavour.ARDUPILOT)
    src, out = tmp_path / "route.waypoints", tmp_path / "back.waypoints"
    write_wpl(src, items)
    assert (
        main(["upload", str(src), "--connection", sim.client_url, "--timeout", "3", "--json"]) == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert report["uploads"] == [{"type": "mission", "items": 63, "verified": True}]
    assert report["flavour"] == "ardupilot" and report["system"] == 1
    assert held_as_sent(sim.items(0), items, Flavour.ARDUPILOT)
    argv = ["download", "--connection", sim.client_url, "--out", str(out), "--timeout", "3"]
    assert main([*argv, "--progress"]) == 0
    captured = capsys.readouterr()
    assert "downloaded 63 mission items from system 1" in captured.out
    assert "download mission" in captured.err  # the progress bar, asked for
    assert held_as_sent(read_wpl(out), items, Flavour.ARDUPILOT)


def test_upload_a_fence_file_with_signing(
    make_sim: MakeSim, sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = make_sim(signing_key=signing_key("secret"))
    fence = fence_items(sparse_mission)
    src = tmp_path / "fence.waypoints"
    write_wpl(src, fence)
    argv = ["upload", str(src), "--connection", sim.client_url, "--signing-key"]
    assert main([*argv, "secret", "--timeout", "3"]) == 0
    assert (
        f"uploaded {len(fence)} fence items to system 1 (ardupilot), verified"
        in capsys.readouterr().out
    )
    assert held_as_sent(sim.items(MissionType.FENCE), fence, Flavour.ARDUPILOT)
    assert main([*argv, "wrong", "--timeout", "1"]) == 1
    err = capsys.readouterr().err.strip()
    assert (
        err.startswith("uav-planner upload: error: connect(")
        and "SIGNING" in err
        and "\n" not in err
    )


def test_refusal_is_one_line_naming_the_result(
    make_sim: MakeSim, sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = make_sim(capacity=(5, 5, 5))
    src = tmp_path / "route.waypoints"
    write_wpl(src, straight_route(sparse_mission, 10, Flavour.ARDUPILOT))
    assert main(["upload", str(src), "--connection", sim.client_url, "--timeout", "3"]) == 1
    err = capsys.readouterr().err.strip()
    assert err == (
        "uav-planner upload: error: upload(mission) failed: MAV_MISSION_NO_SPACE: "
        "the vehicle refused the count of 13 items (MAV_MISSION_NO_SPACE) "
        "(the vehicle said: Only 5 items are supported); "
        "its previous mission is unchanged"
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["upload", "missing.waypoints", "--connection", "udpout:127.0.0.1:9"], "no such file"),
        (
            ["upload", "route.kml", "--connection", "udpout:127.0.0.1:9"],
            "route.kml: not a mission file",
        ),
        (
            ["download", "--connection", "udpout:127.0.0.1:9", "--out", "x.kml"],
            "written as .plan (mission, fence and rally) or .waypoints",
        ),
    ],
)
def test_bad_input_exits_2(
    argv: list[str],
    message: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "route.kml").write_text("<kml/>")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_no_vehicle_exits_1_with_timeout(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import socket

    src = tmp_path / "r.waypoints"
    write_wpl(src, [MissionItem(16, 6, 473977420, 85455940, 30.0)])
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
        quiet.bind(("127.0.0.1", 0))
        url = f"udpout:127.0.0.1:{quiet.getsockname()[1]}"
        assert main(["upload", str(src), "--connection", url, "--timeout", "0.3"]) == 1
    assert "TIMEOUT: no vehicle heartbeat in 0.3 s" in capsys.readouterr().err


def test_sim_command_serves_a_ground_station(sparse_mission: Mission, tmp_path: Path) -> None:
    command = [sys.executable, "-m", "uav_planner", "sim", "--listen", "udpin:127.0.0.1:0"]
    command += ["--flavour", "px4", "--loss", "0.1", "--duration", "8"]
    with subprocess.Popen(command, stdout=subprocess.PIPE, text=True, cwd=ROOT) as proc:
        try:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            assert line.startswith(
                "simulated px4 vehicle on udpin:127.0.0.1:0; connect with udpout:127.0.0.1:"
            )
            url = line.rsplit(" ", 1)[1].strip()
            src = tmp_path / "r.waypoints"
            write_wpl(src, straight_route(sparse_mission, 8, Flavour.PX4))
            argv = [
                "upload",
                str(src),
                "--connection",
                url,
                "--timeout",
                "5",
                "--step-timeout",
                "0.1",
            ]
            assert main(argv) == 0
        finally:
            proc.terminate()
            proc.wait(timeout=5)


def test_upload_plan_file_checks_its_route(
    make_sim: MakeSim, sparse_mission: Mission, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A planned .plan's mission, fence and rally items go up together.

    A route edited to cross a no-fly zone never leaves.
    """
    mission = replace(sparse_mission, rally=((*sparse_mission.home, 20.0),))
    result = Planner("rrt-star", iterations=3000, seed=0).plan(mission)
    src = write_mission(tmp_path / "site.plan", result, style=RouteStyle(flavour=Flavour.ARDUPILOT))
    sim = make_sim()
    argv = [
        "upload",
        str(src),
        "--fence",
        "--connection",
        sim.client_url,
        "--timeout",
        "3",
        "--json",
    ]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert [u["type"] for u in report["uploads"]] == ["mission", "fence", "rally"]
    assert held_as_sent(sim.items(MissionType.FENCE), fence_items(mission), Flavour.ARDUPILOT)
    assert held_as_sent(sim.items(MissionType.RALLY), rally_items(mission), Flavour.ARDUPILOT)
    # Now the same file with the route cut straight from home to the goal, through a zone.
    doc = json.loads(src.read_text())
    items = doc["mission"]["items"]
    doc["mission"]["items"] = [items[0], items[-1]]
    bad = tmp_path / "edited.plan"
    bad.write_text(json.dumps(doc))
    sim2 = make_sim()
    assert (
        main(["upload", str(bad), "--fence", "--connection", sim2.client_url, "--timeout", "3"])
        != 0
    )
    assert "leaves the free space" in capsys.readouterr().err
    assert sim2.items(0) == [] and sim2.items(1) == []


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4])
def test_download_a_plan_holds_mission_fence_and_rally(
    flavour: Flavour, make_sim: MakeSim, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = load_mission(ROOT / "missions" / "harbour.plan")
    result = Planner("rrt-star", seed=0).plan(mission)
    back = tmp_path / "back.plan"
    sim = make_sim(flavour=flavour, home=(*mission.home, mission.home_amsl_m))
    with connect(sim.client_url, timeout_s=3, target_system=1) as vehicle:
        upload_plan(vehicle, result)
    link = ["--connection", sim.client_url, "--timeout", "5"]
    assert main(["download", "--out", str(back), *link, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    held = [sim.items(t) for t in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)]
    assert report["downloads"] == [
        {"type": name, "items": len(its)}
        for name, its in zip(("mission", "fence", "rally"), held, strict=True)
    ]
    mission_items, fence, rally = read_plan_items(back, flavour=flavour)
    # The file holds what the vehicle answered; it stores those items as the file has them.
    for file_items, its in zip((mission_items, fence, rally), held, strict=True):
        assert held_as_sent(its, file_items, flavour)
    again = load_mission(back)  # the same zones and rally points, to the items' 1e-7°
    for a, b in ((again.fence, mission.fence), (again.no_fly, mission.no_fly)):
        assert len(a) == len(b)
        assert all(np.allclose(x, y, atol=1.5e-7) for x, y in zip(a, b, strict=True))
    assert np.allclose(again.rally, mission.rally, atol=1.5e-7)


@pytest.mark.parametrize(
    ("flavour", "held", "why"),
    [
        (Flavour.PX4, ("fence", "rally"), "start: start (0.0000000, 0.0000000) is outside"),
        (Flavour.ARDUPILOT, ("mission", "rally"), "nothing bounds the area"),
    ],
)
def test_a_download_that_would_not_read_back_writes_nothing(
    flavour: Flavour,
    held: tuple[str, ...],
    why: str,
    make_sim: MakeSim,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    mission = load_mission(ROOT / "missions" / "harbour.plan")
    result = Planner("rrt-star", seed=0).plan(mission)
    sim = make_sim(flavour=flavour, home=(*mission.home, mission.home_amsl_m))
    with connect(sim.client_url, timeout_s=3, target_system=1) as vehicle:
        upload_plan(vehicle, result)
        if "mission" not in held:
            vehicle.clear(MissionType.MISSION)
        if "fence" not in held:
            vehicle.clear(MissionType.FENCE)
    back = tmp_path / "back.plan"
    link = ["--connection", sim.client_url, "--timeout", "5"]
    assert main(["download", "--out", str(back), *link]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot read back" in err[0] and why in err[0], err
    assert not back.exists() and not list(tmp_path.iterdir())


def test_upload_and_plan_upload_print_one_shape(
    make_sim: MakeSim, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``upload --json`` and the ``upload`` part of ``plan --upload --json`` have the same keys."""
    sim = make_sim()
    link = ["--connection", sim.client_url, "--timeout", "5", "--fence-near-route", "150", "--json"]
    plan = ROOT / "missions" / "default.plan"
    out = tmp_path / "r.plan"
    assert (
        main(["plan", str(plan), "--planner", "rrt-star", "--out", str(out), "--upload", *link[1:]])
        == 0
    )
    planned = json.loads(capsys.readouterr().out)["upload"]
    assert main(["upload", str(out), "--fence", *link]) == 0
    uploaded = json.loads(capsys.readouterr().out)
    assert (
        set(planned)
        == set(uploaded)
        == {"connection", "system", "flavour", "uploads", "notes", "seconds"}
    )
    assert [u["type"] for u in planned["uploads"]] == [u["type"] for u in uploaded["uploads"]]
    assert (
        set(planned["uploads"][0]) == set(uploaded["uploads"][0]) == {"type", "items", "verified"}
    )
