"""``uav-planner bench`` end to end through the CLI entry point."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from uav_planner.bench.runner import CSV_COLUMNS
from uav_planner.cli import main

ROOT = Path(__file__).resolve().parents[1]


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
    printed, wrote = capsys.readouterr().out.split("wrote ")
    # What bench prints is the per-category table of tables.md, one line per category × planner.
    assert printed.startswith("| category | planner |") and printed in tables
    assert len(printed.splitlines()) == 2 + 2 * 2
    assert wrote.startswith(f"{out}/runs.csv, tables.md and 2 map figures")
    assert (out / "sparse_1.png").exists() and (out / "category_medium.png").exists()
    assert sorted(p.name for p in (tmp_path / "rec").iterdir()) == [
        "medium_2_informed-rrt-star.rrd",
        "medium_2_rrt-star.rrd",
        "sparse_1_informed-rrt-star.rrd",
        "sparse_1_rrt-star.rrd",
    ]
    assert main(["bench", "--maps", str(tmp_path / "none"), "--out", str(out)]) == 2
    assert "no *.json maps" in capsys.readouterr().err
