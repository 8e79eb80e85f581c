"""The package's layering (DESIGN.md), each check in a fresh interpreter.

``io/`` and ``planning/`` never import ``mavlink/``, the core never imports MAVProxy, and the
MAVLink vocabulary does not import pymavlink's ``mavutil``. Each check imports in a fresh interpreter, so that nothing this test
session imported counts. Without torch (the ``train`` extra) everything but training imports and
runs, and the commands that need torch say so in one line.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import uav_planner as up
from uav_planner.heatmap.registry import Weights

ROOT = Path(__file__).resolve().parents[1]

NO_TORCH = "import sys; sys.modules['torch'] = None; "
"""Python code that makes every later ``import torch`` raise ImportError, as when it is missing."""


def _modules_after(imports: str) -> set[str]:
    code = f"import sys\nimport {imports}\nprint('\\n'.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_io_and_planning_do_not_import_mavlink() -> None:
    loaded = _modules_after(
        "uav_planner.io, uav_planner.planning.planners, uav_planner.planning.replan"
    )
    assert "uav_planner.planning.replan" in loaded
    assert sorted(m for m in loaded if m.startswith("uav_planner.mavlink")) == []


def test_the_core_does_not_import_mavproxy() -> None:
    # Only `module load uav_planner.mavproxy` (inside MAVProxy) imports the adapter.
    loaded = _modules_after("uav_planner, uav_planner.cli")
    assert sorted(m for m in loaded if m.startswith(("MAVProxy", "uav_planner.mavproxy"))) == []


def test_vocabulary_does_not_import_mavutil() -> None:
    # The dialect module is imported directly: planning and file I/O need no mavutil.
    loaded = _modules_after("uav_planner.vocabulary")
    assert "pymavlink.dialects.v20.common" in loaded and "pymavlink.mavutil" not in loaded


def test_client_names_load_on_first_use() -> None:
    from uav_planner.mavlink import client, discovery

    assert up.connect is discovery.connect and up.Vehicle is client.Vehicle


def test_everything_but_training_imports_without_torch() -> None:
    code = NO_TORCH + (
        "import uav_planner, uav_planner.cli, uav_planner.planning.planners, "
        "uav_planner.planning.replan, uav_planner.learning.dataset, uav_planner.heatmap.infer, "
        "uav_planner.viz.record, uav_planner.viz.plot, uav_planner.bench.runner"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    # The block works: a module that needs torch fails to import under it.
    run = subprocess.run(
        [sys.executable, "-c", NO_TORCH + "import uav_planner.learning.train"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 1 and "ModuleNotFoundError" in run.stderr


@pytest.mark.parametrize(
    ("argv", "first"),
    [
        (["train", "--data", "data/train", "--out", "w.pt"], "uav-planner train: error: training"),
        (
            ["export-model", str(Weights.DEFAULT.path), "--out", "w.onnx"],
            "uav-planner export-model: error: exporting a weights file",
        ),
        (
            [
                "plan",
                str(ROOT / "missions/bench/dense_1.json"),
                "--weights",
                str(Weights.DEFAULT.path),
            ],
            f"uav-planner plan: error: {Weights.DEFAULT.path}: a weights file (not .onnx)",
        ),
    ],
    ids=["train", "export-model", "plan-weights-pt"],
)
def test_a_command_that_needs_torch_says_so_in_one_line(
    argv: list[str], first: str, tmp_path: Path
) -> None:
    code = NO_TORCH + f"from uav_planner.cli import main; sys.exit(main({argv!r}))"
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2, run.stderr
    assert run.stderr.splitlines() == [f"{first} needs torch: pip install 'uav-planner[train]'"]
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written
