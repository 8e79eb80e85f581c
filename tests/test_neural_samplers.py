"""The heatmap sampler and the neural recipes, with hand-made heatmaps (no model needed)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely

from uav_planner.geometry.raster import Raster, obstacle_mask
from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.io import load_mission
from uav_planner.planning.neural import HeatmapSampler, NeuralInformedSampler, NeuralSampler
from uav_planner.planning.planners import Planner
from uav_planner.planning.samplers import Ellipse, Source

BENCH = Path(__file__).resolve().parents[1] / "missions" / "bench"


class ConstantModel:
    """A model that has learned nothing: the same probability everywhere."""

    def predict(self, image: np.ndarray) -> np.ndarray:
        """Probability 0.5 in every cell of a ``(3, 224, 224)`` image: ``(224, 224)`` float32."""
        assert image.shape == (3, 224, 224)
        return np.full((224, 224), 0.5, dtype=np.float32)


def test_heatmap_sampler_follows_pixel_weights(dense_ws: Workspace, dense_query: Query) -> None:
    raster = Raster.for_workspace(dense_ws)
    heat = np.zeros((224, 224))
    # Pixels wholly in free space, so that no draw inside them is redrawn.
    centres = raster.cell_centers()
    half = raster.cell_m / 2
    cells = [
        (r, c)
        for r, c in np.argwhere(~obstacle_mask(dense_ws, raster))[::997]
        if dense_ws.planning_free.contains(
            shapely.box(*(centres[r, c] - half), *(centres[r, c] + half))
        )
    ][:6]
    for k, (r, c) in enumerate(cells):
        heat[r, c] = k + 1.0
    pts, src = HeatmapSampler(dense_ws, dense_query, raster, heat).sample(
        np.random.default_rng(0), 21_000, math.inf
    )
    assert np.all(src == Source.NEURAL) and dense_ws.points_free(pts).all()
    rc = np.floor(raster.to_pixel(pts)).astype(int)
    counts = np.array([np.sum((rc[:, 0] == r) & (rc[:, 1] == c)) for r, c in cells])
    assert counts.sum() == len(pts)
    expected = np.arange(1, 7) / 21 * len(pts)
    assert float(((counts - expected) ** 2 / expected).sum()) < 20.5  # chi² 5 dof, 99.9 %


def test_obstacle_pixels_get_no_samples(dense_ws: Workspace, dense_query: Query) -> None:
    raster = Raster.for_workspace(dense_ws)
    pts, _ = HeatmapSampler(dense_ws, dense_query, raster, np.ones((224, 224))).sample(
        np.random.default_rng(1), 5000, math.inf
    )
    rc = np.floor(raster.to_pixel(pts)).astype(int)
    assert not obstacle_mask(dense_ws, raster)[rc[:, 0], rc[:, 1]].any()


def test_restriction_is_exactly_the_ellipse(dense_ws: Workspace, dense_query: Query) -> None:
    raster = Raster.for_workspace(dense_ws)
    rng = np.random.default_rng(2)
    heat = rng.random((224, 224))
    sampler = HeatmapSampler(dense_ws, dense_query, raster, heat)
    c_min = float(np.hypot(*(dense_query.goal - dense_query.start)))
    for c_best in (1.05 * c_min, 1.3 * c_min, 2.0 * c_min):
        e = Ellipse.informed(dense_query.start, dense_query.goal, c_best)
        pts, _ = sampler.sample_in(rng, 4000, c_best)
        assert len(pts) == 4000 and e.contains(pts).all() and dense_ws.points_free(pts).all()
        # Every pixel whose centre is in the ellipse is among the candidates.
        centres = raster.cell_centers().reshape(-1, 2)
        w = heat.ravel() * ~obstacle_mask(dense_ws, raster).ravel()
        inside_mass = w[e.contains(centres)].sum() / w.sum()
        assert sampler.ellipse_mass(c_best) >= inside_mass - 1e-12


def test_informed_phase_switches_on_a_solution(dense_ws: Workspace, dense_query: Query) -> None:
    raster = Raster.for_workspace(dense_ws)
    s = NeuralInformedSampler(dense_ws, dense_query, raster, np.ones((224, 224)), alpha=0.5)
    rng = np.random.default_rng(3)
    _, before = s.sample(rng, 4000, math.inf)
    assert set(np.unique(before)) == {Source.NEURAL, Source.UNIFORM}
    c_best = 1.2 * float(np.hypot(*(dense_query.goal - dense_query.start)))
    pts, after = s.sample(rng, 4000, c_best)
    assert set(np.unique(after)) == {Source.NEURAL_INFORMED, Source.INFORMED}
    assert Ellipse.informed(dense_query.start, dense_query.goal, c_best).contains(pts).all()
    assert abs(np.mean(after == Source.NEURAL_INFORMED) - 0.5) < 0.05


def test_zero_heatmap_falls_back_to_uniform(dense_ws: Workspace, dense_query: Query) -> None:
    raster = Raster.for_workspace(dense_ws)
    for make in (NeuralSampler, NeuralInformedSampler):
        s = make(dense_ws, dense_query, raster, np.zeros((224, 224)), alpha=0.5)
        _, src = s.sample(np.random.default_rng(4), 100, math.inf)
        assert s.alpha == 0.0 and np.all(src == Source.UNIFORM)


def test_constant_model_plans_like_rrt_star() -> None:
    # A flat heatmap carries no information: the neural recipes must then find paths as long as
    # their classical counterparts' (medians over 8 seeds within 3 %; the seeds' spread is ~4 %).
    mission = load_mission(BENCH / "dense_2.json")
    model = ConstantModel()
    for name, classical in (
        ("neural-rrt-star", "rrt-star"),
        ("neural-informed-rrt-star", "informed-rrt-star"),
    ):
        lengths: dict[str, list[float]] = {name: [], classical: []}
        for seed in range(8):
            r = Planner(name, model=model, iterations=2000, seed=seed).plan(mission)
            assert r.success and r.inference_time_s > 0
            assert r.workspace.path_violations(r.smoothed_path) == []
            lengths[name].append(r.raw.length_m)
            c = Planner(classical, iterations=2000, seed=seed).plan(mission)
            assert c.success
            lengths[classical].append(c.raw.length_m)
        ratio = np.median(lengths[name]) / np.median(lengths[classical])
        assert abs(ratio - 1.0) < 0.03, (name, lengths)
