"""Surveys around zones: camera formulas, coverage and safety on seeded maps, QGC's options."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from shapely.geometry import Polygon

from uav_planner import CameraCalc, MissionError, SurveyOptions, survey
from uav_planner.bench.surveymaps import BENCH_CAMERA, SurveyMap, survey_map
from uav_planner.geometry.frames import LocalFrame
from uav_planner.geometry.safety import check_items
from uav_planner.geometry.workspace import Workspace
from uav_planner.mission import GeoCircle, LatLon, MissionItem, Ring
from uav_planner.planning.cell_order import orient, two_opt
from uav_planner.planning.sweep import decompose
from uav_planner.vocabulary import Command

CLEARANCE_M = 5.0

# 13.2 × 8.8 mm sensor, 5472 × 3648 px, 8.8 mm lens (a 1" camera): at 100 m the footprint is
# 100·13.2/8.8 = 150 m across and 100·8.8/8.8 = 100 m along, GSD 100·13.2·100/(5472·8.8) cm/px.


def _one_inch(**kw: Any) -> CameraCalc:
    return CameraCalc.from_sensor(
        sensor_width_mm=13.2,
        sensor_height_mm=8.8,
        image_width_px=5472,
        image_height_px=3648,
        focal_length_mm=8.8,
        **kw,
    )


def test_camera_from_sensor_matches_hand_computed_values() -> None:
    cam = _one_inch(side_overlap_pct=70, frontal_overlap_pct=80, distance_to_surface_m=100)
    assert cam.gsd_cm_px == pytest.approx(132000 / (5472 * 8.8))
    assert cam.footprint_side_m == pytest.approx(150.0)
    assert cam.footprint_frontal_m == pytest.approx(100.0)
    assert cam.spacing_m == pytest.approx(45.0)
    assert cam.trigger_distance_m == pytest.approx(20.0)
    portrait = _one_inch(
        side_overlap_pct=70,
        frontal_overlap_pct=80,
        distance_to_surface_m=100,
        landscape=False,
    )
    assert portrait.footprint_side_m == pytest.approx(100.0)
    assert portrait.footprint_frontal_m == pytest.approx(150.0)


def test_camera_from_gsd_gives_the_distance() -> None:
    cam = _one_inch(side_overlap_pct=0, frontal_overlap_pct=0, gsd_cm_px=132000 / (5472 * 8.8))
    assert cam.distance_to_surface_m == pytest.approx(100.0)
    assert cam.spacing_m == pytest.approx(150.0)


def test_camera_from_qgc_reproduces_a_saved_custom_camera() -> None:
    # sky_mission__survey.plan's CameraCalc, as QGC saved it.
    doc = {
        "AdjustedFootprintFrontal": 18.857593688362922,
        "AdjustedFootprintSide": 25.16,
        "CameraName": "Custom Camera",
        "DistanceMode": 1,
        "DistanceToSurface": 60,
        "FocalLength": 6,
        "FrontalOverlap": 60,
        "ImageDensity": 1.5507889546351086,
        "ImageHeight": 3040,
        "ImageWidth": 4056,
        "Landscape": True,
        "SensorHeight": 4.55,
        "SensorWidth": 6.29,
        "SideOverlap": 60,
        "ValueSetIsDistance": True,
    }
    cam = CameraCalc.from_qgc(doc)
    assert cam.spacing_m == pytest.approx(doc["AdjustedFootprintSide"], rel=1e-12)
    assert cam.trigger_distance_m == pytest.approx(doc["AdjustedFootprintFrontal"], rel=1e-12)
    assert cam.gsd_cm_px == pytest.approx(doc["ImageDensity"], rel=1e-12)
    manual = CameraCalc.from_qgc(
        {"AdjustedFootprintSide": 5, "AdjustedFootprintFrontal": 250, "DistanceToSurface": 50}
    )
    assert (manual.spacing_m, manual.trigger_distance_m, manual.footprint_side_m) == (5, 250, 5)


@pytest.mark.parametrize(
    "bad",
    [
        {"side_overlap_pct": 100, "frontal_overlap_pct": 0, "distance_to_surface_m": 50},
        {"side_overlap_pct": 10, "frontal_overlap_pct": 0},
        {"side_overlap_pct": 10, "frontal_overlap_pct": 0, "distance_to_surface_m": -1},
    ],
)
def test_camera_refuses_bad_values(bad: dict[str, float]) -> None:
    with pytest.raises(MissionError):
        _one_inch(**bad)


def _unsafe_legs(
    area: list[LatLon], zones: Sequence[Ring | GeoCircle], items: Sequence[MissionItem]
) -> int:
    """Legs of the items' path that leave the free space of a workspace built apart."""
    frame = LocalFrame(*area[0])
    pts = np.asarray([[i.lat, i.lon] for i in items if i.command == Command.NAV_WAYPOINT])
    local = [
        (frame.point_to_local(z.center), z.radius_m)
        if isinstance(z, GeoCircle)
        else Polygon(frame.to_local(np.asarray(z)))
        for z in zones
    ]
    fence = Polygon(frame.to_local(np.asarray(area))).buffer(500.0)
    ws = Workspace.from_local(fence, local, clearance_m=CLEARANCE_M, frame=frame)
    return len(ws.path_violations(frame.to_local(pts)))


MAPS = [
    (7, 0.3, 12, False, True),
    (8, 0.5, 20, True, False),
    (9, 1.0, 20, False, False),
    (10, 0.2, 30, True, True),
]


@pytest.mark.parametrize(("seed", "km2", "zones", "strip", "convex"), MAPS)
def test_seeded_maps_are_covered_and_safe(
    seed: int, km2: float, zones: int, strip: bool, convex: bool
) -> None:
    m: SurveyMap = survey_map(seed, size_km2=km2, zones=zones, strip=strip, convex=convex)
    area, geo_zones = m.geo()
    r = survey(area, BENCH_CAMERA, geo_zones, clearance_m=CLEARANCE_M)
    assert m.zone_count == zones
    assert r.coverage >= 0.99
    assert r.spacing_coverage >= 0.95  # QGC's outer lines may lie up to a spacing inside
    assert _unsafe_legs(area, geo_zones, r.items) == 0
    check_items(list(r.items), [], zones=geo_zones, clearance_m=CLEARANCE_M)
    assert r.free_area_m2 < m.area.area
    assert r.photo_count > 0 and len(r.photos) >= r.photo_count * 0.9
    # The flight time: the length at 5 m/s and the 1 s stops where a cut corner would breach.
    stops = [i for i in r.items if i.command == Command.NAV_WAYPOINT and i.param1 > 0]
    assert all(i.param1 == 1.0 for i in stops)
    assert r.flight_time_s == pytest.approx(r.length_m / 5.0 + len(stops))


def _square(side_m: float) -> list[tuple[float, float]]:
    frame = LocalFrame(47.0, 8.0)
    xy = np.array([[0, 0], [side_m, 0], [side_m, side_m], [0, side_m]], dtype=float)
    return [(float(a), float(b)) for a, b in frame.to_geo(xy)]


def test_a_mast_inside_a_transect_end_shortens_the_turnaround() -> None:
    # A square with a mast just beyond the middle of the area's east edge: the turnarounds of
    # the transects ending there would enter its clearance, and must stop short of it.
    area = _square(300.0)
    frame = LocalFrame(*area[0])
    mast = GeoCircle(tuple(frame.to_geo(np.array([306.0, 150.0]))), 2.0)
    opts = SurveyOptions(angle_deg=90.0, turnaround_m=20.0)
    r = survey(area, CameraCalc.manual(20.0, 10.0, 50.0), [mast], options=opts)
    assert _unsafe_legs(area, [mast], r.items) == 0
    east = r.path[:, 0].max()
    assert east == pytest.approx(300.0 + 20.0, abs=0.1)  # the other turnarounds are whole


def _local(area: list[LatLon], xy: tuple[float, float]) -> LatLon:
    lat, lon = LocalFrame(*area[0]).to_geo(np.asarray(xy, dtype=float))
    return float(lat), float(lon)


def test_a_mast_is_flown_around_and_a_wide_building_splits_the_sweep() -> None:
    area = _square(600.0)
    cam = CameraCalc.manual(25.0, 20.0, 50.0)
    opts = SurveyOptions(angle_deg=0.0)
    plain = survey(area, cam, options=opts)
    mast = GeoCircle(_local(area, (301.0, 300.0)), 3.0)  # on the line at x = 300
    around = survey(area, cam, [mast], options=opts)
    assert around.cell_count == 1  # the transect it cuts goes around it
    assert around.transect_count == plain.transect_count + 1
    frame = LocalFrame(*area[0])
    ring = frame.to_geo(np.array([[150.0, 250], [450, 250], [450, 350], [150, 350]]))
    building = tuple((float(a), float(b)) for a, b in ring)
    split = survey(area, cam, [building], options=opts)
    assert split.cell_count >= 3  # below, beside (left and right) and above it
    for r, zones in ((around, [mast]), (split, [building])):
        assert _unsafe_legs(area, zones, r.items) == 0
        # With the real camera's footprints (a manual camera's cover only the spacing).
        assert survey(area, BENCH_CAMERA, zones).coverage >= 0.99


def test_options_hover_refly_and_alternate() -> None:
    area = _square(200.0)
    cam = CameraCalc.manual(25.0, 20.0, 40.0)
    plain = survey(area, cam, options=SurveyOptions(angle_deg=0.0))
    hover = survey(area, cam, options=SurveyOptions(angle_deg=0.0, hover_and_capture=True))
    captures = [i for i in hover.items if i.command == Command.IMAGE_START_CAPTURE]
    held = [i for i in hover.items if i.command == Command.NAV_WAYPOINT and i.param1 > 0]
    assert len(captures) == len(held) == hover.photo_count > plain.transect_count
    assert not any(i.command == Command.DO_SET_CAM_TRIGG_DIST for i in hover.items)
    refly = survey(area, cam, options=SurveyOptions(angle_deg=0.0, refly_90=True))
    # The second pass at 90°: as many transects, ± one (QGC's plane is not square in ENU).
    assert abs(refly.transect_count - 2 * plain.transect_count) <= 1
    alt = survey(area, cam, options=SurveyOptions(angle_deg=0.0, fly_alternate=True))
    east = alt.path[np.isin(np.arange(len(alt.path)), np.arange(1, len(alt.path), 4)), 0]
    assert abs(east[1] - east[0]) == pytest.approx(50.0, rel=0.01)  # every other line
    no_turn = survey(area, cam, options=SurveyOptions(angle_deg=0.0, trigger_in_turnaround=False))
    stops = [i for i in no_turn.items if i.command == Command.DO_SET_CAM_TRIGG_DIST]
    assert len(stops) == 2 * no_turn.transect_count  # on at each entry, off at each exit


def test_chosen_angle_is_along_a_long_narrow_area() -> None:
    frame = LocalFrame(47.0, 8.0)
    strip = np.array([[0, 0], [2000, 0], [2000, 200], [0, 200]], dtype=float)
    area = [(float(a), float(b)) for a, b in frame.to_geo(strip)]
    r = survey(area, CameraCalc.manual(25.0, 20.0, 50.0))
    assert r.angle_deg % 180 == pytest.approx(90.0, abs=1e-6)  # east–west transects


def test_decompose_splits_at_a_zone_and_joins_after() -> None:
    # Three lines: one piece, two pieces (a zone between), one piece again.
    cells = decompose([[(0.0, 10.0)], [(0.0, 4.0), (6.0, 10.0)], [(0.0, 10.0)]])
    assert [[k for k, _, _ in c] for c in cells] == [[0], [1], [1], [2]]
    assert decompose([[(0.0, 10.0)], [(1.0, 9.0)], [(2.0, 8.0)]]) == [
        [(0, 0.0, 10.0), (1, 1.0, 9.0), (2, 2.0, 8.0)]
    ]


def test_bad_survey_input_is_a_mission_error() -> None:
    cam = CameraCalc.manual(25.0, 20.0, 50.0)
    with pytest.raises(MissionError, match="3 vertices"):
        survey(_square(100.0)[:2], cam)
    area = _square(100.0)
    frame = LocalFrame(*area[0])
    whole = GeoCircle(tuple(frame.to_geo(np.array([50.0, 50.0]))), 200.0)
    with pytest.raises(MissionError):
        survey(area, cam, [whole])
    with pytest.raises(MissionError, match="turnaround"):
        SurveyOptions(turnaround_m=math.nan)


def test_cell_order_two_opt_and_corners_shorten_the_gaps() -> None:
    # Four one-line cells along x = 0, 100, 200, 300 (each a transect from y 0 to 10, corner 0),
    # visited 0, 2, 1, 3: 2-opt uncrosses the order, the corners make each gap short.
    def cell(x: float) -> list[np.ndarray]:
        up_ = np.array([[[x, 0.0], [x, 10.0]]])
        down = up_[:, ::-1]
        return [up_, up_, down, down]  # corners: bit 1 reverses the first transect

    ways = [cell(x) for x in (0.0, 100.0, 200.0, 300.0)]
    order = orient(two_opt([(0, 0), (2, 0), (1, 0), (3, 0)], ways, None, [1] * 4), ways, None)
    assert [c for c, _ in order] in ([0, 1, 2, 3], [3, 2, 1, 0])
    gaps = [
        float(np.hypot(*(ways[b][kb][0, 0] - ways[a][ka][-1, 1])))
        for (a, ka), (b, kb) in itertools.pairwise(order)
    ]
    assert gaps == pytest.approx([100.0, 100.0, 100.0])  # exit and entry on the same side


def test_plot_survey_writes_a_png(tmp_path: Path) -> None:
    from uav_planner.viz.survey_plot import plot_survey

    m = survey_map(3, size_km2=0.1, zones=4, strip=False, convex=True)
    area, zones = m.geo()
    r = survey(area, BENCH_CAMERA, zones)
    assert len(r.zones) == 4
    out = tmp_path / "survey.png"
    plot_survey(r, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
