"""QGC WPL 110 files: round trips, pymavlink's loader, and clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavwp

from uav_planner.errors import MissionFileError
from uav_planner.io.wpl import read_wpl, wpl_text, write_wpl
from uav_planner.items import RouteStyle, fence_items, route_items
from uav_planner.mission import Flavour, Mission, MissionItem
from uav_planner.vocabulary import Command, MissionType


@pytest.fixture
def route(tmp_path: Path) -> list[MissionItem]:
    rng = np.random.default_rng(3)
    wp = np.c_[47.39 + rng.random(40) * 0.01, 8.54 + rng.random(40) * 0.01]
    mission = Mission(
        name="m", home=tuple(wp[0]), goal=tuple(wp[-1]), altitude_m=31.7, home_amsl_m=488.25
    )
    return route_items(wp, mission, style=RouteStyle(flavour=Flavour.ARDUPILOT))


def _assert_same_items(
    sent: list[MissionItem], back: list[MissionItem], *, z_m: float, param: float
) -> None:
    """The items read back equal those written: fields exactly, z and parameters to a tolerance."""
    assert len(back) == len(sent)
    for a, b in zip(sent, back, strict=True):
        assert (a.command, a.frame, a.x, a.y, a.autocontinue, a.mission_type) == (
            b.command,
            b.frame,
            b.x,
            b.y,
            b.autocontinue,
            b.mission_type,
        )
        assert b.z == pytest.approx(a.z, abs=z_m)
        for p, q in zip(
            (a.param1, a.param2, a.param3, a.param4),
            (b.param1, b.param2, b.param3, b.param4),
            strict=True,
        ):
            assert (math.isnan(p) and math.isnan(q)) or q == pytest.approx(p, abs=param)


def test_round_trip_is_exact(tmp_path: Path, route: list[MissionItem]) -> None:
    path = tmp_path / "r.waypoints"
    write_wpl(path, route)
    _assert_same_items(route, read_wpl(path), z_m=1e-6, param=1e-8)


def test_pymavlink_loader_reads_our_file(tmp_path: Path, route: list[MissionItem]) -> None:
    path = tmp_path / "r.waypoints"
    write_wpl(path, route)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(route)
    for k, it in enumerate(route):
        w = loader.wp(k)
        assert (w.command, w.frame) == (it.command, it.frame)
        assert abs(w.x - it.lat) <= 1e-7 and abs(w.y - it.lon) <= 1e-7


def test_fence_file_is_a_fence_for_pymavlink(tmp_path: Path) -> None:
    ring = ((47.3970, 8.5440), (47.3970, 8.5470), (47.3990, 8.5470))
    m = Mission(name="f", home=(47.398, 8.546), goal=(47.398, 8.546), fence=(ring,))
    path = tmp_path / "f.waypoints"
    write_wpl(path, fence_items(m))
    assert [it.mission_type for it in read_wpl(path)] == [MissionType.FENCE] * 3
    loader = mavwp.MissionItemProtocol_Fence()
    assert loader.load(str(path)) == 3
    assert loader.item(0).command == Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION


def test_text_layout() -> None:
    text = wpl_text([MissionItem(16, 6, 473977420, 85455940, 30.0, param4=math.nan)])
    header, row = text.splitlines()
    assert header == "QGC WPL 110"
    assert row.split("\t") == [
        "0",
        "1",
        "6",
        "16",
        "0",
        "0",
        "0",
        "nan",
        "47.397742",
        "8.545594",
        "30",
        "1",
    ]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "expected the header"),
        ("QGC WPL 130\n", "expected the header"),
        ("QGC WPL 110\n0\t0\t3\t16\n", "expected 12 columns"),
        ("QGC WPL 110\n0,0,3,16,0,0,0,0,47,8,30,1\n", "expected 12 columns, got 1"),
        ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\tx\t8\t30\t1\n", "must be numbers"),
        ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\tnan\t8\t30\t1\n", "not a finite number"),
        (
            "QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\t47\t8\t30\t1\n1\t0\t0\t5001\t3\t0\t0\t0\t47\t8\t0\t1\n",
            "mixes fence",
        ),
    ],
)
def test_bad_files_name_the_line(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.waypoints"
    path.write_text(text)
    with pytest.raises(MissionFileError, match=match) as e:
        read_wpl(path)
    assert str(path) in str(e.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match="no such file"):
        read_wpl(tmp_path / "none.waypoints")


def _param() -> st.SearchStrategy[float]:
    return st.floats(-1e5, 1e5) | st.just(math.nan)


items = st.builds(
    MissionItem,
    command=st.integers(0, 65535),
    frame=st.sampled_from([0, 2, 3, 5, 6, 10, 11]),
    x=st.integers(-900_000_000, 900_000_000),
    y=st.integers(-1_800_000_000, 1_800_000_000),
    z=st.floats(-1e3, 1e4),
    param1=_param(),
    param2=_param(),
    param3=_param(),
    param4=_param(),
    autocontinue=st.booleans(),
)


@settings(max_examples=100)
@given(route=st.lists(items, min_size=1, max_size=20))
def test_any_items_read_back_as_written(
    tmp_path_factory: pytest.TempPathFactory, route: list[MissionItem]
) -> None:
    path = tmp_path_factory.mktemp("wpl") / "r.waypoints"
    write_wpl(path, route)
    _assert_same_items(
        route, read_wpl(path, mission_type=MissionType.MISSION), z_m=5e-7, param=5e-9
    )
