"""WPL files as real users have them: every one read, missions round-tripped, variants named."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from uav_planner.errors import MissionFileError
from uav_planner.io.wpl import field_spans, read_wpl, read_wpl_file
from uav_planner.io.wpl_mission import read_wpl_mission, write_wpl_mission
from uav_planner.mission import DEFAULT_CLEARANCE_M, Entry, Mission, MissionItem
from uav_planner.track import insert_entries, jump_target
from uav_planner.vocabulary import Command, Frame, MissionType

REAL = Path(__file__).parent / "data" / "real"
WPL = sorted((REAL / "wpl").iterdir())

NO_HOME = {
    "BPLA_fire_smoke_human-in-the-forest__mission.txt": "holds no items",  # QGC WPL 120, empty
    "GroundStation__sample.txt": "holds no items",  # header only
    "Platform__test.waypoints": "gives no position",
    "ardupilot__copter_takeoff.txt": "gives no position",
}
"""Mission files read, whose items fly from wherever the vehicle is: no leg to route."""


def _same(a: MissionItem, b: MissionItem) -> bool:
    fa = (a.command, a.frame, a.x, a.y, a.z, a.param1, a.param2, a.param3, a.param4)
    fb = (b.command, b.frame, b.x, b.y, b.z, b.param1, b.param2, b.param3, b.param4)
    close = all(u == v or (math.isnan(u) and math.isnan(v)) for u, v in zip(fa, fb, strict=True))
    return close and a.autocontinue == b.autocontinue and a.mission_type == b.mission_type


def _fields(text: str) -> list[str]:
    return [text[a:b] for a, b in field_spans(text)]


@pytest.mark.parametrize("path", WPL, ids=lambda p: p.name)
def test_every_real_file_is_read(path: Path) -> None:
    wf = read_wpl_file(path)  # every one: Mission Planner, MAVProxy or QGC loads each
    if wf.mission_type != MissionType.MISSION:
        kind = "fence" if wf.mission_type == MissionType.FENCE else "rally"
        assert all(it.mission_type == wf.mission_type for it in read_wpl(path))
        with pytest.raises(MissionFileError, match=f"is a {kind}") as e:
            read_wpl_mission(path)
        assert "\n" not in str(e.value)
        return
    if path.name in NO_HOME:
        empty = read_wpl_mission(path)
        assert any(NO_HOME[path.name] in note for note in empty.info.notes)
        assert not any(e.item.has_position for e in empty.entries)
        return
    mission = read_wpl_mission(path)
    rows = wf.rows[1:] if wf.home else wf.rows
    assert [e.label for e in mission.entries] == [f"item {r.seq} (line {r.line})" for r in rows]
    assert mission.info.format == "wpl" and mission.info.firmware_type == 3
    assert mission.clearance_m == DEFAULT_CLEARANCE_M and mission.clearance_source == "default"
    assert (mission.info.home_row is not None) == wf.home
    assert all(not e.item.has_position or e.item.frame in (5, 6, 11) for e in mission.entries)


def _missions() -> list[Path]:
    out = []
    for p in WPL:
        if p.name in NO_HOME:
            continue
        if read_wpl_file(p).mission_type == MissionType.MISSION:
            out.append(p)
    return out


@pytest.mark.parametrize("path", _missions(), ids=lambda p: p.name)
def test_real_missions_round_trip(tmp_path: Path, path: Path) -> None:
    mission = read_wpl_mission(path)
    out = tmp_path / "out.waypoints"
    write_wpl_mission(out, mission)
    back = read_wpl_mission(out)
    assert back.home == mission.home and back.home_amsl_m == mission.home_amsl_m
    assert len(back.entries) == len(mission.entries)
    for a, b in zip(mission.entries, back.entries, strict=True):
        assert _same(a.item, b.item), (a.label, b.label)
    # Kept rows are the file's own text: only seq, current and a jump's target change.
    written = out.read_text().splitlines()[2:]
    for entry, row in zip(mission.entries, written, strict=True):
        if entry.raw is None:
            continue
        skip = {0, 1, 4} if entry.item.command == Command.DO_JUMP else {0, 1}
        raw, new = _fields(entry.raw), _fields(row)
        assert [f for k, f in enumerate(raw) if k not in skip] == [
            f for k, f in enumerate(new) if k not in skip
        ]


def test_mavproxy_jump_lands_on_the_same_item_after_an_insert(tmp_path: Path) -> None:
    mission = read_wpl_mission(REAL / "wpl" / "MAVProxy__cmac-foamy-mission-cw.txt")
    jumps = [i for i, e in enumerate(mission.entries) if e.item.command == Command.DO_JUMP]
    assert jumps
    k = jumps[0]
    # Row "6 0 0 177 2 ...": seq 2 is the second row after home, entry 1.
    assert mission.entries[k].item.param1 == 1.0
    target = mission.entries[1]
    wp = MissionItem(Command.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT_INT, target.item.x + 100,
                     target.item.y + 100, 50.0)  # fmt: skip
    entries = insert_entries(mission.entries, {1: [Entry(wp)]})
    grown = Mission(**{**mission.__dict__, "entries": entries})
    out = tmp_path / "grown.waypoints"
    write_wpl_mission(out, grown)
    back = read_wpl_mission(out)
    jump = back.entries[k + 1]
    assert jump.item.command == Command.DO_JUMP
    landed = jump_target(jump, len(back.entries))
    assert landed == 2 and _same(back.entries[landed].item, target.item)
    assert _fields(out.read_text().splitlines()[k + 3])[4] == "3"  # seq of the target now
    assert _same(back.entries[1].item, wp)


def _write(tmp_path: Path, text: str, name: str = "m.waypoints") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


HOME = "0\t1\t0\t16\t0\t0\t0\t0\t-35.3632621\t149.1652374\t584.0\t1\n"
ROWS = (
    "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t20\t1\n"
    "2\t0\t3\t16\t0\t0\t0\t0\t-35.3620\t149.1650\t30\t1\n"
    "3\t0\t3\t16\t0\t0\t0\tnan\t-35.3610\t149.1660\t40\t1\n"
    "4\t0\t0\t177\t2\t3\t0\t0\t0\t0\t0\t1\n"
    "5\t0\t0\t20\t0\t0\t0\t0\t0\t0\t0\t1\n"
)


def test_home_row_sets_home_and_jumps_become_indices(tmp_path: Path) -> None:
    m = read_wpl_mission(_write(tmp_path, "QGC WPL 110\n" + HOME + ROWS))
    assert m.home == (-35.3632621, 149.1652374) and m.home_amsl_m == 584.0
    assert m.info.home_row == HOME.rstrip("\n") and m.info.notes == ()
    assert [e.item.command for e in m.entries] == [22, 16, 16, 177, 20]
    assert m.entries[3].item.param1 == 1.0  # seq 2 -> entry 1
    assert m.goal == (-35.3610, 149.1660) and m.altitude_m == 40.0
    assert m.entries[1].item.frame == Frame.GLOBAL_RELATIVE_ALT_INT
    assert math.isnan(m.entries[2].item.param4)


def test_written_file_is_the_input_when_nothing_changed(tmp_path: Path) -> None:
    src = _write(tmp_path, "QGC WPL 110\n" + HOME + ROWS)
    out = tmp_path / "out.waypoints"
    write_wpl_mission(out, read_wpl_mission(src))
    assert out.read_text() == src.read_text()


def test_numbered_from_one_without_home(tmp_path: Path) -> None:
    m = read_wpl_mission(_write(tmp_path, "QGC WPL 110\n" + ROWS))
    assert m.info.home_row is None
    assert m.home == (-35.3620, 149.1650) and m.home_amsl_m == 0.0
    assert any("no home row" in n and "line 3" in n for n in m.info.notes)
    assert m.entries[3].item.param1 == 1.0  # seq 2 is the second row: entry 1
    out = tmp_path / "out.waypoints"
    write_wpl_mission(out, m)
    back = read_wpl_mission(out)
    assert back.info.home_row is not None and back.home == m.home
    assert all(_same(a.item, b.item) for a, b in zip(m.entries, back.entries, strict=True))


def test_duplicated_numbers_are_read_in_file_order_with_a_note(tmp_path: Path) -> None:
    dup = ROWS.replace("3\t0\t3\t16", "2\t0\t3\t16", 1)
    m = read_wpl_mission(_write(tmp_path, "QGC WPL 110\n" + HOME + dup))
    assert [e.label for e in m.entries] == [
        f"item {s} (line {n})" for s, n in zip((1, 2, 2, 4, 5), range(3, 8), strict=True)
    ]
    assert [e.item.command for e in m.entries] == [22, 16, 16, 177, 20]
    assert any("line 5: numbered 2 where 3 follows" in n for n in m.info.notes)


def test_crlf_comments_spaces_and_nan_read_as_the_plain_file(tmp_path: Path) -> None:
    plain = read_wpl_mission(_write(tmp_path, "QGC WPL 110\n" + HOME + ROWS, "a.waypoints"))
    rows = ROWS.replace("\tnan\t", "\tNan\t").replace("\t", "   ", 3)
    text = "# saved by hand\n\nQGC WPL 110\r\n" + HOME + "# the take-off\n" + rows
    text = text.replace("\n", "\r\n").replace("\r\r\n", "\r\n")
    text = text.replace("20\t1\r\n", "20\t1  # climb\r\n", 1)
    odd = read_wpl_mission(_write(tmp_path, text, "b.waypoints"))
    assert len(odd.entries) == len(plain.entries)
    assert all(_same(a.item, b.item) for a, b in zip(plain.entries, odd.entries, strict=True))
    assert odd.home == plain.home


def test_mission_planner_home_row_without_position(tmp_path: Path) -> None:
    text = "QGC WPL 110\n0\t1\t0\t0\t0\t0\t0\t0\t0\t0\t0\t1\n" + ROWS
    m = read_wpl_mission(_write(tmp_path, text))
    assert m.info.home_row is not None and len(m.entries) == 5
    assert m.home == (-35.3620, 149.1650)
    assert any("home row has no position" in n for n in m.info.notes)


def test_fence_with_home_row(tmp_path: Path) -> None:
    fence = "".join(
        f"{k}\t0\t3\t5001\t4\t0\t0\t0\t{lat}\t{lon}\t0\t1\n"
        for k, (lat, lon) in enumerate(
            [(-35.361, 149.164), (-35.361, 149.167), (-35.364, 149.167), (-35.364, 149.164)], 1
        )
    )
    path = _write(tmp_path, "QGC WPL 110\n" + HOME + fence)
    items = read_wpl(path)
    assert [it.command for it in items] == [5001] * 4
    assert all(it.mission_type == MissionType.FENCE for it in items)
    with pytest.raises(MissionFileError, match=r"is a fence file.*--no-fly"):
        read_wpl_mission(path)


def test_home_circle_is_a_fence_item(tmp_path: Path) -> None:
    path = _write(tmp_path, "QGC WPL 110\n" + HOME + "1\t0\t0\t5005\t150\t0\t0\t0\t0\t0\t0\t1\n")
    wf = read_wpl_file(path)
    assert wf.mission_type == MissionType.FENCE and wf.home
    assert [it.command for it in wf.items] == [5005]
    with pytest.raises(MissionFileError, match="is a fence file"):
        read_wpl_mission(path)


def test_wpl_100_layout(tmp_path: Path) -> None:
    items = read_wpl(REAL / "wpl" / "qgc__waypoints.txt")
    assert [it.command for it in items] == [16, 16, 16]
    assert (items[0].lat, items[0].lon, items[0].z) == (47.3783, 8.54949, 552.026)
    assert items[0].param1 == 0.15 and items[0].param3 == 0.15


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        (HOME + "1\t0\t0\t177\t9\t1\t0\t0\t0\t0\t0\t1\n", r"line 3: a DO_JUMP to item 9"),
        (HOME + "1\t0\t0\t177\t0\t1\t0\t0\t0\t0\t0\t1\n", r"line 3: a DO_JUMP to item 0"),
        (HOME + "1\t0\t3\t16\t0\t0\t0\t0\t95\t8\t30\t1\n", r"line 3: latitude 95"),
        (HOME + "1\t0\t3\t16\t0\t0\t0\t0\t47\t8\t30\n", r"line 3: expected 12 columns, got 11"),
    ],
)
def test_bad_missions_are_one_line(tmp_path: Path, rows: str, match: str) -> None:
    with pytest.raises(MissionFileError, match=match) as e:
        read_wpl_mission(_write(tmp_path, "QGC WPL 110\n" + rows))
    assert "\n" not in str(e.value)


def test_writer_refuses_a_jump_outside(tmp_path: Path) -> None:
    m = read_wpl_mission(_write(tmp_path, "QGC WPL 110\n" + HOME + ROWS))
    jump = m.entries[3]
    bad = Entry(MissionItem(Command.DO_JUMP, 0, param1=7.0), label=jump.label, raw=jump.raw)
    broken = Mission(**{**m.__dict__, "entries": (*m.entries[:3], bad, *m.entries[4:])})
    out = tmp_path / "out.waypoints"
    with pytest.raises(MissionFileError, match=r"\(line 6\): a DO_JUMP to entry 7"):
        write_wpl_mission(out, broken)
    assert not out.exists()
