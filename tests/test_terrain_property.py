"""Property: every leg that apply_terrain returns keeps the band on a fine resampling of the DEM.

The resampling is the test's own: scipy's linear grid interpolator over the DEM's posts, 32
samples per post spacing along each leg (the fit's chords are 4 per post, the package's check
16), the altitude read from each item's frame here, not by the package.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, note, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator
from terrain_dems import LEFT, SIZE, STEP, TOP, mission, post, terrain, waypoint

from uav_planner.errors import MissionError
from uav_planner.mission import Mission
from uav_planner.terrain import Profile, TerrainOptions, apply_terrain
from uav_planner.track import legs
from uav_planner.vocabulary import Autopilot, Frame


def _dem(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows, cols = np.indices((SIZE, SIZE), dtype=np.float64)
    h = np.full((SIZE, SIZE), rng.uniform(100.0, 800.0))
    for _ in range(rng.integers(1, 6)):
        r, c = rng.uniform(0, SIZE, 2)
        width = rng.uniform(15.0, 60.0)
        h += rng.uniform(-120.0, 120.0) * np.exp(-((rows - r) ** 2 + (cols - c) ** 2) / width**2)
    return h + rng.uniform(-3.0, 3.0, h.shape)  # rough ground between the bumps


def _amsl(frame: int, z: float, home_m: float) -> float:
    if frame in (Frame.GLOBAL, Frame.GLOBAL_INT):
        return z
    assert frame in (Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT), frame
    return home_m + z


def _worst(out: Mission, h: np.ndarray, home_m: float, lo: float, hi: float, acc: float) -> float:
    surface = RegularGridInterpolator((np.arange(SIZE), np.arange(SIZE)), h)
    worst = math.inf
    for leg in legs(out):
        e0 = out.entries[leg.start] if leg.start is not None else out.entries[leg.end or 0]
        e1 = out.entries[leg.end] if leg.end is not None else e0
        z0 = _amsl(e0.item.frame, e0.item.z, home_m)
        z1 = _amsl(e1.item.frame, e1.item.z, home_m)
        rows = (TOP - np.array([leg.a[0], leg.b[0]])) / STEP
        cols = (np.array([leg.a[1], leg.b[1]]) - LEFT) / STEP
        n = max(2, math.ceil(math.hypot(*np.diff(rows), *np.diff(cols)) * 32) + 1)
        f = np.linspace(0.0, 1.0, n)
        ground = surface(
            np.stack([rows[0] + f * (rows[1] - rows[0]), cols[0] + f * (cols[1] - cols[0])], -1)
        )
        agl = z0 + f * (z1 - z0) - ground
        worst = min(worst, float(np.min(agl - acc - lo)), float(np.min(hi - agl - acc)))
    return worst


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    points=st.lists(
        st.tuples(st.integers(20, SIZE - 21), st.integers(20, SIZE - 21), st.floats(10.0, 200.0)),
        min_size=1,
        max_size=5,
    ),
    min_agl=st.floats(10.0, 50.0),
    acc=st.sampled_from([0.0, 5.0]),
    px4=st.booleans(),
    profile=st.sampled_from(list(Profile)),
)
def test_every_output_leg_keeps_the_band(
    seed: int,
    points: list[tuple[int, int, float]],
    min_agl: float,
    acc: float,
    px4: bool,
    profile: Profile,
) -> None:
    h = _dem(seed)
    t = terrain(h, accuracy_m=acc)
    home = post(SIZE // 2, SIZE // 2)
    entries = [
        waypoint(post(c, r), z, Frame.GLOBAL_RELATIVE_ALT_INT, f"wp{k}")
        for k, (c, r, z) in enumerate(points)
    ]
    m = mission(home, entries, Autopilot.PX4 if px4 else Autopilot.ARDUPILOTMEGA)
    opts = TerrainOptions(min_agl_m=min_agl, max_agl_m=120.0, profile=profile)
    try:
        out, report = apply_terrain(m, t, opts)
    except MissionError as e:
        note(f"refused: {e}")  # a band the ground or the limits make impossible: said, not flown
        assert "no altitude keeps the band" in str(e)
        return
    worst = _worst(out, h, report.home_ground_m, min_agl, 120.0, acc)
    note(f"worst {worst}, report {report.worst_margin_m}, added {report.added}")
    assert worst >= -1e-6
    assert report.worst_margin_m >= -1e-6
    assert [e.label for e in out.entries if e.label] == [e.label for e in entries]
