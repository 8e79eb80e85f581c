"""Fault injection for the simulated vehicle: seeded drops and duplicates, delay, reordering."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uav_planner.sim.faults import Faults, FaultyQueue


def test_faulty_queue_is_seeded_and_drops_its_fraction() -> None:
    def run(seed: int) -> list[int]:
        q: FaultyQueue[int] = FaultyQueue(
            Faults(drop_in=0.3, duplicate=0.1), 0.3, np.random.default_rng(seed)
        )
        for k in range(4000):
            q.put(k, 0.0)
        return q.due(0.0)

    got = run(7)
    assert got == run(7) and got != run(8)
    assert 0.7 * 1.1 * 4000 * 0.95 < len(got) < 0.7 * 1.1 * 4000 * 1.05


def test_faulty_queue_delay_and_reorder() -> None:
    q: FaultyQueue[int] = FaultyQueue(
        Faults(delay_s=0.1, reorder=1.0, reorder_delay_s=0.2), 0.0, np.random.default_rng(0)
    )
    q.put(1, 0.0)
    assert q.due(0.2) == []
    assert q.due(0.31) == [1]


@pytest.mark.parametrize(
    "kwargs", [{"drop_in": 1.0}, {"drop_out": -0.1}, {"duplicate": 1.5}, {"delay_s": math.inf}]
)
def test_faults_reject_bad_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        Faults(**kwargs)
