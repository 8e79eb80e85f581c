"""numba's cache is dropped when any JIT source changes, and kept while none does."""

from __future__ import annotations

import shutil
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
