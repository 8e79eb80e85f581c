"""Time budgets end to end: the set-up's time, and the finish's, come out of the search's budget.

No assertion times anything tightly: a fake model sleeps a known least time, and the budget the
engine is given is checked against an upper bound that holds on any machine, however loaded.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uav_planner.cli import main
from uav_planner.geometry.workspace import Query, Workspace
from uav_planner.mission import Mission
from uav_planner.planning import planners
from uav_planner.planning.planners import Planner
from uav_planner.planning.result import budget_spent
from uav_planner.planning.search import Status, Termination

ROOT = Path(__file__).resolve().parents[1]
MAP = str(ROOT / "missions" / "bench" / "sparse_1.json")
NAP_S = 0.2
"""What the slow model's inference takes, at least, seconds."""


class SlowModel:
    """A heatmap model that takes at least :data:`NAP_S` per image (a uniform heatmap)."""

    def predict(self, image: np.ndarray) -> np.ndarray:
        """Sleep, then return ones of the image's grid."""
        time.sleep(NAP_S)
        return np.ones(image.shape[1:], dtype=np.float32)


@pytest.fixture
def given_budget(monkeypatch: pytest.MonkeyPatch) -> list[float | None]:
    """The time budgets the engine was given, in call order (seconds)."""
    seen: list[float | None] = []
    grow = planners.grow_tree

    def spy(*args: Any) -> Any:
        term = args[5]
        assert isinstance(term, Termination)
        seen.append(term.time_s)
        return grow(*args)

    monkeypatch.setattr(planners, "grow_tree", spy)
    return seen


def test_the_search_gets_what_the_inference_leaves(
    dense_ws: Workspace, dense_query: Query, given_budget: list[float | None]
) -> None:
    budget = 30.0
    planner = Planner("neural-rrt-star", model=SlowModel(), iterations=200, time_budget_s=budget)
    given_budget.clear()  # the warm-up plan of the constructor
    t0 = time.perf_counter()
    r = planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal)
    elapsed = time.perf_counter() - t0
    (search_budget,) = given_budget
    assert search_budget is not None
    assert r.setup.inference_s >= NAP_S and r.setup.workspace_s == 0.0  # prebuilt: not counted
    kept = planners.FIRST_FINISH_SHARE * budget  # the first call's share for the finish
    assert budget - r.planning_time_s - kept <= search_budget <= budget - r.setup.total_s - kept
    assert search_budget <= budget - NAP_S
    assert r.setup.total_s <= r.planning_time_s <= r.total_time_s <= elapsed


def test_the_search_leaves_what_the_finish_took_before(
    dense_ws: Workspace, dense_query: Query, given_budget: list[float | None]
) -> None:
    budget = 30.0
    planner = Planner("rrt-star", iterations=5000, time_budget_s=budget)
    given_budget.clear()  # the warm-up plan of the constructor
    first = planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal)
    assert first.success
    finish = first.total_time_s - first.planning_time_s
    second = planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal)
    _, search_budget = given_budget
    assert search_budget is not None
    # What the first call's smoothing, check and result took is kept from the second's search.
    assert search_budget <= budget - second.setup.total_s - finish + 1e-9
    assert search_budget >= budget - second.planning_time_s - finish - 1e-9


def test_a_budget_the_set_up_spends_is_a_run_without_search(
    dense_ws: Workspace, dense_query: Query, given_budget: list[float | None]
) -> None:
    planner = Planner("neural-rrt-star", model=SlowModel(), time_budget_s=NAP_S / 2)
    given_budget.clear()
    r = planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal)
    assert r.search.status is Status.BUDGET_SPENT and not r.success
    assert r.search.iterations == 0 and given_budget == []  # no search was started
    assert r.setup.inference_s >= NAP_S
    msg = str(budget_spent(NAP_S / 2, r.setup))
    assert "\n" not in msg and "inference 2" in msg and "--time-budget" in msg


def test_a_mission_counts_its_workspace_build(
    dense_mission: Mission, given_budget: list[float | None]
) -> None:
    r = Planner("rrt-star", time_budget_s=1e-9).plan(dense_mission)
    assert r.search.status is Status.BUDGET_SPENT and r.setup.workspace_s > 0
    planner = Planner("rrt-star", time_budget_s=60.0, iterations=100)
    given_budget.clear()
    r = planner.plan(dense_mission)
    assert r.setup.workspace_s > 0 and r.search.iterations == 100
    (search_budget,) = given_budget
    assert search_budget is not None
    kept = planners.FIRST_FINISH_SHARE * 60.0
    assert 60.0 - r.planning_time_s - kept <= search_budget <= 60.0 - r.setup.total_s - kept


def test_no_budget_no_time_limit(dense_ws: Workspace, dense_query: Query) -> None:
    r = Planner("rrt-star", iterations=50).plan(
        dense_ws, start=dense_query.start, goal=dense_query.goal, rng=np.random.default_rng(0)
    )
    assert r.search.iterations == 50 and r.setup.inference_s == 0.0


def test_cli_plan_refuses_a_budget_spent_by_the_set_up(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", MAP, "--planner", "rrt-star", "--time-budget", "1e-9"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "the set-up took" in err and "workspace" in err and "--time-budget" in err


def test_a_budget_for_the_search_alone_keeps_nothing_for_the_finish(
    dense_ws: Workspace, dense_query: Query, given_budget: list[float | None]
) -> None:
    # The benchmark's timed pass: bounded as OMPL bounds solve(), smoothing not counted.
    budget = 30.0
    planner = Planner("rrt-star", iterations=200, time_budget_s=budget, budget_covers_finish=False)
    given_budget.clear()  # the warm-up plan of the constructor
    r = planner.plan(dense_ws, start=dense_query.start, goal=dense_query.goal)
    (search_budget,) = given_budget
    assert search_budget is not None
    assert budget - r.planning_time_s <= search_budget <= budget - r.setup.total_s
