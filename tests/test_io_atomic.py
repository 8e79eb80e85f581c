"""Atomic writes: flushed, renamed into place, the expected mode, nothing left behind."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from uav_planner.io import atomic

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def umask_027() -> Iterator[None]:
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_a_new_file_gets_the_umask_default(tmp_path: Path, umask_027: None) -> None:
    out = tmp_path / "new.plan"
    atomic.write_text(out, "x")
    assert _mode(out) == 0o640  # 0666 & ~027, not mkstemp's 0600


def test_an_overwritten_file_keeps_its_mode(tmp_path: Path, umask_027: None) -> None:
    out = tmp_path / "old.plan"
    out.write_text("old")
    out.chmod(0o604)
    atomic.write_bytes(out, b"new")
    assert out.read_bytes() == b"new" and _mode(out) == 0o604


def test_data_and_folder_are_flushed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    synced: list[int] = []
    real = os.fsync

    def record(fd: int) -> None:
        synced.append(fd)
        real(fd)

    monkeypatch.setattr(os, "fsync", record)
    atomic.write_bytes(tmp_path / "a.bin", b"data")
    assert len(synced) == 2  # the file before the rename, the folder after


def test_a_failed_write_leaves_the_target_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "a.plan"
    out.write_text("old")

    def refuse(src: object, dst: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="disk full"):
        atomic.write_text(out, "new")
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.plan"]
    with pytest.raises(KeyboardInterrupt), atomic.replacing(out):
        raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.plan"]


def test_temporary_files_have_a_recognisable_name(tmp_path: Path) -> None:
    tmp = atomic.temporary(tmp_path / "route.rrd")
    assert tmp.parent == tmp_path and tmp.name.startswith(".route.rrd.tmp-")
    long = atomic.temporary(tmp_path / ("n" * 250 + ".plan"))  # still within 255 bytes
    assert len(long.name) <= 255 and atomic.TEMP_MARK in long.name


def test_a_symlink_is_written_through(tmp_path: Path) -> None:
    real = tmp_path / "real.plan"
    real.write_text("old")
    link = tmp_path / "link.plan"
    link.symlink_to(real)
    atomic.write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_unwritable_says_why(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    assert atomic.unwritable(tmp_path / "ok" / "a.plan") is None
    assert atomic.unwritable(tmp_path) == "is a folder"
    assert atomic.unwritable(tmp_path / "file" / "a.plan") == f"{tmp_path / 'file'} is not a folder"
    assert "256 bytes long" in str(atomic.unwritable(tmp_path / ("x" * 256)))


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_without_permission(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    assert atomic.unwritable(locked / "a.plan") == f"no permission to write in {locked}"


SLOW_WRITER = """
import sys, time
from pathlib import Path
from uav_planner.io.atomic import replacing
with replacing(Path(sys.argv[1])) as tmp, open(tmp, "wb") as f:
    for _ in range(10_000):
        f.write(b"x" * 1024)
        f.flush()
        print("writing", flush=True)
        time.sleep(0.01)
"""


def test_kill_9_mid_write_leaves_the_old_file_whole(tmp_path: Path) -> None:
    out = tmp_path / "a.plan"
    out.write_bytes(b"whole")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with subprocess.Popen(
        [sys.executable, "-c", SLOW_WRITER, str(out)], stdout=subprocess.PIPE, env=env
    ) as proc:
        assert proc.stdout is not None and proc.stdout.readline() == b"writing\n"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert out.read_bytes() == b"whole"
    leftovers = [p.name for p in tmp_path.iterdir() if p != out]
    assert len(leftovers) == 1 and leftovers[0].startswith(".a.plan.tmp-")


def test_kill_9_mid_recording_leaves_no_partial_rrd(tmp_path: Path) -> None:
    out = tmp_path / "r.rrd"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    mission = ROOT / "missions" / "default.plan"
    argv = [sys.executable, "-m", "uav_planner", "plan", str(mission), "--planner", "rrt-star"]
    argv += ["--iterations", "10000000", "--time-budget", "3", "--record", str(out)]
    with subprocess.Popen(argv, env=env, stderr=subprocess.DEVNULL) as proc:
        deadline = time.monotonic() + 90
        # Recording is under way once a file appears (the temporary; on the old code, r.rrd).
        while not any(tmp_path.iterdir()) and proc.poll() is None:
            assert time.monotonic() < deadline, "no recording started"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        code = proc.wait(timeout=10)
    if code == -signal.SIGKILL:
        assert not out.exists(), "a killed recording left a partial .rrd"
        names = [p.name for p in tmp_path.iterdir()]
        assert len(names) <= 1 and all(n.startswith(".r.rrd.tmp-") for n in names), names
    else:  # it finished before the signal: then the recording is whole
        assert code == 0 and out.stat().st_size > 0
