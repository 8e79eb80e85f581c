"""``uav-planner plan`` and ``bench`` end to end through the CLI entry point."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from uav_planner.bench.runner import CSV_COLUMNS
from uav_planner.cli import main
from uav_planner.io import load_mission
from uav_planner.io.qgc_plan import read_plan_items

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "missions" / "default.plan"


def test_plan_json_and_plan_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "route.plan"
    code = main(["plan", str(DEFAULT), "--planner", "rrt-star", "--out", str(out), "--json"])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {
        "planner",
        "success",
        "path_length_m",
        "raw_path_length_m",
        "smoothness_rad",
        "planning_time_s",
        "iterations",
        "waypoints",
    }
    assert report["success"] and report["path_length_m"] <= report["raw_path_length_m"]
    wp = np.array(report["waypoints"])
    mission_items, fence_items, _ = read_plan_items(out)
    positions = np.array([[i.lat, i.lon] for i in mission_items if i.command == 16])
    assert np.allclose(positions, wp[1:, :2], atol=2e-7)
    assert fence_items, "the .plan carries the geofence"
    # The written file is itself a mission: it reads back with the same geometry.
    assert load_mission(out).no_fly == load_mission(DEFAULT).no_fly


def test_plan_geojson_record_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bench_map = ROOT / "missions" / "bench" / "sparse_1.json"
    args = [
        "plan",
        str(bench_map),
        "--planner",
        "informed-rrt-star",
        "--out",
        str(tmp_path / "r.geojson"),
        "--record",
        str(tmp_path / "r.rrd"),
        "--plot",
        str(tmp_path / "r.png"),
    ]
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().out
    for name in ("r.geojson", "r.rrd", "r.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_plan_failure_and_bad_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dense = ROOT / "missions" / "bench" / "dense_1.json"
    assert (
        main(
            [
                "plan",
                str(dense),
                "--planner",
                "rrt-star",
                "--iterations",
                "20",
                "--out",
                str(tmp_path / "x.plan"),
            ]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert "found no path in 20 iterations" in err and err.count("\n") == 1
    assert not (tmp_path / "x.plan").exists()
    assert (
        main(["plan", str(dense), "--planner", "rrt-star", "--out", str(tmp_path / "x.txt")]) == 1
    )
    assert "use a .plan, .waypoints, .geojson file" in capsys.readouterr().err
    assert main(["plan", str(dense), "--planner", "rrt-star", "--iterations", "0"]) == 1
    assert "iterations" in capsys.readouterr().err


def test_bench_writes_the_paper_tables(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    maps = tmp_path / "maps"
    maps.mkdir()
    for name in ("sparse_1", "medium_2"):
        (maps / f"{name}.json").write_text(
            (ROOT / "missions" / "bench" / f"{name}.json").read_text()
        )
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--maps",
                str(maps),
                "--runs",
                "2",
                "--planners",
                "rrt-star,informed-rrt-star",
                "--out",
                str(out),
                "--no-progress",
                "--no-ompl",
                "--record-dir",
                str(tmp_path / "rec"),
            ]
        )
        == 0
    )
    with (out / "runs.csv").open() as f:
        reader = csv.DictReader(f)
        assert (
            reader.fieldnames is not None and reader.fieldnames[: len(CSV_COLUMNS)] == CSV_COLUMNS
        )
        rows = list(reader)
    assert len(rows) == 2 * 2 * 2
    assert {r["category"] for r in rows} == {"sparse", "medium"}
    assert all(float(r["optimum_length"]) > 0 for r in rows)
    tables = (out / "tables.md").read_text()
    assert "## Per map" in tables and "## Per category" in tables
    assert (out / "sparse_1.png").exists() and (out / "category_medium.png").exists()
    assert sorted(p.name for p in (tmp_path / "rec").iterdir()) == [
        "medium_2_informed-rrt-star.rrd",
        "medium_2_rrt-star.rrd",
        "sparse_1_informed-rrt-star.rrd",
        "sparse_1_rrt-star.rrd",
    ]
    assert main(["bench", "--maps", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "no *.json maps" in capsys.readouterr().err
