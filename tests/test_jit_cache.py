"""numba's cache follows the JIT sources, and a plan compiles each kernel it uses once."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from uav_planner._jit_cache import drop_stale_cache, sources_digest

PACKAGE = Path(__file__).resolve().parents[1] / "uav_planner"


def test_cache_follows_every_jit_source(tmp_path: Path) -> None:
    root = tmp_path / "pkg"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]"))
    engine_cache = root / "planning" / "__pycache__" / "engine._grow-1.py311.nbi"
    engine_cache.parent.mkdir(parents=True)
    engine_cache.write_bytes(b"stale")
    assert drop_stale_cache(root)  # no marker yet: dropped
    assert not engine_cache.exists()
    engine_cache.write_bytes(b"fresh")
    assert not drop_stale_cache(root)  # sources unchanged: kept
    assert engine_cache.exists()
    before = sources_digest(root)
    kernels = root / "geometry" / "kernels.py"
    kernels.write_text(kernels.read_text() + "\n# an edit of the kernels alone\n")
    assert sources_digest(root) != before
    assert drop_stale_cache(root)  # the engine's cache is dropped though engine.py is unchanged
    assert not engine_cache.exists()
    # A file without JIT code does not count.
    (root / "errors.py").write_text((root / "errors.py").read_text() + "\n# docs\n")
    assert sources_digest(root) == sources_digest(root) and not drop_stale_cache(root)


def test_a_plan_compiles_each_kernel_once() -> None:
    # numba compiles a kernel once per signature of its arguments' types, and a constant argument
    # (0, True) is a literal type of its own: a second signature is a second compilation, seconds
    # of a first run. A fresh process, so that no other test's calls count.
    code = (
        "import uav_planner as up\n"
        "from numba.core.registry import CPUDispatcher\n"
        "from uav_planner.geometry import kernels\n"
        "from uav_planner.shipped import shipped_path\n"
        "from uav_planner.geometry import navmesh\n"
        "from uav_planner.planning import engine, neural, samplers, shortest, taut\n"
        "mission = up.load_mission(shipped_path('missions', 'default.plan'))\n"
        "up.Planner('neural-informed-rrt-star', seed=0)\n"
        # The warm-up plan finds no path on its map: it must not compile the exact planner.
        "if shortest._search.signatures:\n"
        "    print('the warm-up compiled the exact planner')\n"
        "for name in ('neural-informed-rrt-star', 'rrt-star', 'shortest'):\n"
        "    up.Planner(name, seed=0).plan(mission)\n"
        "for m in (kernels, navmesh, engine, neural, samplers, shortest, taut):\n"
        "    for k, f in vars(m).items():\n"
        "        if isinstance(f, CPUDispatcher) and len(f.signatures) > 1:\n"
        "            print(m.__name__, k, *f.signatures, sep='\\n  ')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout == ""
