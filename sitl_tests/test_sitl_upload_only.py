"""``uav-planner upload FILE.plan --only mission,fence,rally``: any part alone, as QGC can."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from sitl_helpers import MakeSim, held_as_sent

from uav_planner.cli import main
from uav_planner.io.export import write_mission
from uav_planner.io.wpl import write_wpl
from uav_planner.items import RouteStyle, fence_items, rally_items
from uav_planner.mission import Flavour, Mission
from uav_planner.planning.planners import Planner
from uav_planner.vocabulary import MissionType


@pytest.fixture
def plans(sparse_mission: Mission, tmp_path: Path) -> tuple[Mission, Path, Path]:
    """A planned .plan with a rally point, and the same with its route cut through a zone."""
    mission = replace(sparse_mission, rally=((*sparse_mission.home, 20.0),))
    result = Planner("rrt-star", iterations=3000, seed=0).plan(mission)
    good = write_mission(
        tmp_path / "site.plan", result, style=RouteStyle(flavour=Flavour.ARDUPILOT)
    )
    doc = json.loads(good.read_text())
    items = doc["mission"]["items"]
    doc["mission"]["items"] = [items[0], items[-1]]  # home to goal straight, through a zone
    bad = tmp_path / "edited.plan"
    bad.write_text(json.dumps(doc))
    return mission, good, bad


def _upload(path: Path, url: str, *extra: str) -> int:
    return main(["upload", str(path), *extra, "--connection", url, "--timeout", "3", "--json"])


@pytest.mark.parametrize("flavour", [Flavour.ARDUPILOT, Flavour.PX4])
def test_only_the_fence_goes_up_and_the_mission_stays(
    flavour: Flavour,
    make_sim: MakeSim,
    plans: tuple[Mission, Path, Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    mission, good, bad = plans
    sim = make_sim(flavour=flavour)
    assert _upload(good, sim.client_url, "--only", "mission") == 0
    first = json.loads(capsys.readouterr().out)
    assert [u["type"] for u in first["uploads"]] == ["mission"]
    held = sim.items(MissionType.MISSION)
    assert held and sim.items(MissionType.FENCE) == [] and sim.items(MissionType.RALLY) == []
    # The edited plan's own route crosses a zone: its mission is refused, its fence is not.
    assert _upload(bad, sim.client_url) != 0
    assert "leaves the free space" in capsys.readouterr().err
    assert _upload(bad, sim.client_url, "--only", "fence") == 0
    report = json.loads(capsys.readouterr().out)
    assert [u["type"] for u in report["uploads"]] == ["fence"]
    assert report["uploads"][0]["items"] == len(fence_items(mission))
    assert held_as_sent(sim.items(MissionType.FENCE), fence_items(mission), flavour)
    assert sim.items(MissionType.MISSION) == held  # the mission is as it was
    assert sim.items(MissionType.RALLY) == []


def test_only_the_rally_points_go_up(
    make_sim: MakeSim, plans: tuple[Mission, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    mission, good, bad = plans
    sim = make_sim()
    assert _upload(good, sim.client_url, "--only", "fence,mission") == 0  # sent mission first
    sent = json.loads(capsys.readouterr().out)
    assert [u["type"] for u in sent["uploads"]] == ["mission", "fence"]
    held = [sim.items(MissionType.MISSION), sim.items(MissionType.FENCE)]
    assert _upload(bad, sim.client_url, "--only", "rally") == 0
    report = json.loads(capsys.readouterr().out)
    assert [u["type"] for u in report["uploads"]] == ["rally"]
    assert held_as_sent(sim.items(MissionType.RALLY), rally_items(mission), sim.config.flavour)
    assert [sim.items(MissionType.MISSION), sim.items(MissionType.FENCE)] == held


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--only", "fence", "--fence-near-route", "50"], "add mission to --only"),
        (["--only", "fences"], "expected any of mission,fence,rally"),
        (["--only", "fence", "--fence"], "not allowed with argument"),
    ],
)
def test_bad_only_exits_2(
    extra: list[str],
    message: str,
    plans: tuple[Mission, Path, Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, good, _ = plans
    assert main(["upload", str(good), *extra, "--connection", "udpin:127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_waypoints_file_sends_only_its_own_kind(
    plans: tuple[Mission, Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission, _, _ = plans
    fence = tmp_path / "fence.waypoints"
    write_wpl(fence, fence_items(mission))
    argv = ["upload", str(fence), "--only", "mission", "--connection", "udpin:127.0.0.1:9"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "holds fence items only" in err and err.count("\n") == 1
