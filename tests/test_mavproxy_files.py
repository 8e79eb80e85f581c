"""MAVProxy's point-list fence and rally files, read as pymavlink loads them."""

from __future__ import annotations

from pathlib import Path

import pytest
from pymavlink import mavwp

from uav_planner.errors import MissionFileError
from uav_planner.io.mavproxy_files import (
    is_point_fence,
    is_rally_list,
    read_point_fence,
    read_rally_list,
)
from uav_planner.vocabulary import Command, Frame, MissionType

OTHER = Path(__file__).parent / "data" / "real" / "other"
REJECTED = "mission-uploader__fence.txt"  # comma-separated rows: no MAVProxy format
FENCES = sorted(p for p in OTHER.glob("*fence*.txt") if p.name != REJECTED)
RALLIES = sorted(OTHER.glob("*-rally.txt"))


def test_the_corpus_has_them() -> None:
    assert len(FENCES) == 8 and len(RALLIES) == 3


@pytest.mark.parametrize("path", FENCES, ids=lambda p: p.name)
def test_point_fence_as_pymavlink_loads_it(path: Path) -> None:
    text = path.read_text()
    assert is_point_fence(text) and not is_rally_list(text)
    items = read_point_fence(path)
    loader = mavwp.MissionItemProtocol_Fence()
    loader.load(str(path))
    theirs = [loader.item(k) for k in range(loader.count())]
    assert [it.command for it in items] == [w.command for w in theirs]
    assert items[0].command == Command.NAV_FENCE_RETURN_POINT
    n = len(items) - 1
    assert n >= 3
    assert all(it.param1 == n == w.param1 for it, w in zip(items[1:], theirs[1:], strict=True))
    for it, w in zip(items, theirs, strict=True):
        # pymavlink truncates degrees·1e7, this reader rounds: at most 1 apart.
        assert abs(it.x - w.x) <= 1 and abs(it.y - w.y) <= 1
        assert (it.frame, it.mission_type) == (Frame.GLOBAL, MissionType.FENCE)
    first = text.split()[:2]
    assert (items[0].lat, items[0].lon) == pytest.approx((float(first[0]), float(first[1])))


@pytest.mark.parametrize("path", RALLIES, ids=lambda p: p.name)
def test_rally_list_as_pymavlink_loads_it(path: Path) -> None:
    text = path.read_text()
    assert is_rally_list(text) and not is_point_fence(text)
    items = read_rally_list(path)
    loader = mavwp.MissionItemProtocol_Rally()
    loader.load(str(path))
    assert len(items) == loader.count() >= 1
    for k, it in enumerate(items):
        w = loader.item(k)
        assert (it.command, it.frame) == (Command.NAV_RALLY_POINT, w.frame)
        assert abs(it.x - w.x) <= 1 and abs(it.y - w.y) <= 1
        # The file's altitude in metres (pymavlink scales it by 1000).
        assert it.z == float(text.splitlines()[k].split()[3])
        assert it.mission_type == MissionType.RALLY


def test_open_ring_and_comments(tmp_path: Path) -> None:
    path = tmp_path / "f.txt"
    path.write_text(
        "# return point\n-35.36 149.16\n\n-35.35 149.15\n-35.35 149.17\n-35.37 149.17\n"
    )
    items = read_point_fence(path)
    assert [it.param1 for it in items[1:]] == [3.0, 3.0, 3.0]
    assert (items[3].lat, items[3].lon) == (-35.37, 149.17)


@pytest.mark.parametrize(
    ("text", "reader", "match"),
    [
        ("-35.36 149.16\n-35.35 149.15 3\n", read_point_fence, "line 2: expected 'lat lon'"),
        ("-35.36 149.16\n-35.35 x\n", read_point_fence, "line 2: lat and lon must be numbers"),
        ("-35.36 149.16\n-35.35 149.15\n-35.36 149.15\n", read_point_fence, "has 2 fence vert"),
        ("-35.36 149.16\n95 149.15\n1 1\n2 2\n", read_point_fence, "line 2: latitude 95"),
        ("RALLY 1 2 3 4 5\n", read_rally_list, "line 1: expected 'RALLY lat lon"),
        ("RALLY 1 2 x 4 5 6\n", read_rally_list, "line 1: values must be numbers"),
        ("RALLY 1 2 200000 4 5 6\n", read_rally_list, "line 1 alt: is 200000"),
    ],
)
def test_bad_lines_are_named(tmp_path: Path, text: str, reader: object, match: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(MissionFileError, match=match) as e:
        reader(path)  # type: ignore[operator]
    assert "\n" not in str(e.value)
