"""The wheel: built from the checkout, installed outside it, `uav-planner demo` and `bench` run.

The wheel is built offline (``--no-build-isolation --no-index``) from a copy of the package's
sources, so the checkout gets no ``build/`` or ``*.egg-info``, and installed with ``--no-deps`` into
a folder of its own: its dependencies are the running venv's, nothing is downloaded. The commands
run from an empty folder with only that folder on ``PYTHONPATH``, so neither the checkout nor the
venv's editable install of it can supply ``uav_planner`` (checked: ``uav_planner.__file__``).
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from uav_planner.io import load_mission

ROOT = Path(__file__).resolve().parents[1]

SOURCES = ("pyproject.toml", "README.md", "uav_planner", "missions", "models")
"""What the wheel is built from (pyproject.toml's packages, package-dir and readme)."""


def _can_build_wheels() -> bool:
    """Whether this interpreter can build a wheel without a network.

    That takes pip, and setuptools with ``bdist_wheel`` (built in from setuptools 70.1; before that
    the ``wheel`` package). Read from the installed metadata: importing setuptools here would
    replace the stdlib's distutils.
    """

    def version(name: str) -> tuple[int, ...] | None:
        try:
            return tuple(int(p) for p in metadata.version(name).split(".")[:2] if p.isdigit())
        except metadata.PackageNotFoundError:
            return None

    setuptools = version("setuptools")
    if version("pip") is None or setuptools is None:
        return False
    return setuptools >= (70, 1) or version("wheel") is not None


def _run(args: list[str], cwd: Path, env: dict[str, str], timeout_s: float) -> str:
    """Run ``args``; return stdout, fail the test with both streams on a non-zero exit."""
    run = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s, check=False
    )
    assert run.returncode == 0, f"{args[:3]} exited {run.returncode}:\n{run.stdout}\n{run.stderr}"
    return run.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """Build the wheel and install it into a folder: (that folder, the environment to run in)."""
    if not _can_build_wheels():
        pytest.skip("cannot build a wheel offline here: needs pip and setuptools>=70.1 (or wheel)")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(ROOT / name, src / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input", "-q"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env |= {"PYTHONNOUSERSITE": "1", "PIP_NO_INDEX": "1", "MPLBACKEND": "Agg"}
    wheel = ["wheel", "--no-deps", "--no-build-isolation", "--no-index", "-w", str(tmp / "dist")]
    _run([*pip, *wheel, str(src)], tmp, env, 300)
    (whl,) = (tmp / "dist").glob("uav_planner-*.whl")
    site = tmp / "site"
    _run(
        [*pip, "install", "--no-deps", "--no-index", "--target", str(site), str(whl)], tmp, env, 300
    )
    return site, env | {"PYTHONPATH": str(site)}


def test_the_installed_copy_runs_with_its_own_data(installed: tuple[Path, dict[str, str]]) -> None:
    site, env = installed
    empty = site.parent / "where"
    empty.mkdir()
    code = (
        "import uav_planner, uav_planner.cli, uav_planner.demo as c, uav_planner.bench.runner as r, "
        "uav_planner.heatmap.registry as w; "
        "print(uav_planner.__file__, c.DEFAULT_MISSION, r.DEFAULT_MAPS, w.Weights.DEFAULT.path, "
        "w.Weights.DEFAULT.onnx_path, sep='\\n')"
    )
    paths = [Path(p) for p in _run([sys.executable, "-c", code], empty, env, 120).splitlines()]
    assert len(paths) == 5
    for path in paths:
        assert path.exists() and path.is_relative_to(site), path
        assert not path.resolve().is_relative_to(ROOT.resolve()), path

    script = str(site / "bin" / "uav-planner")
    out = _run([script, "demo"], empty, env, 300)
    assert "Traceback" not in out
    written = {p.name for p in (empty / "demo-out").iterdir() if p.stat().st_size > 0}
    assert {"route.plan", "route.rrd", "route.png"} <= written
    route, default = load_mission(empty / "demo-out" / "route.plan"), load_mission(paths[1])
    assert route.goal == pytest.approx(default.goal, abs=1e-7) and len(route.no_fly) > 0

    _run([script, "bench", "--runs", "1", "--planners", "rrt-star", "--no-ompl"], empty, env, 300)
    with (empty / "bench-out" / "runs.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["map"] for r in rows) == sorted(p.stem for p in paths[2].glob("*.json"))
    assert len(rows) == 15 and {r["planner"] for r in rows} == {"rrt-star"}


def test_planning_needs_no_torch(installed: tuple[Path, dict[str, str]]) -> None:
    # torch (about 750 MB) is the train extra's: `pip install uav-planner` plans without it.
    site, _ = installed
    (meta,) = site.glob("uav_planner-*.dist-info/METADATA")
    requires = [
        line.removeprefix("Requires-Dist:").strip()
        for line in meta.read_text().splitlines()
        if line.startswith("Requires-Dist:")
    ]
    torch = [r for r in requires if r.startswith("torch")]
    assert torch and all(r.endswith('extra == "train"') for r in torch), torch
    assert any(r.startswith("onnxruntime") and "extra" not in r for r in requires), requires
