"""The alarm the fuzz sweeps and the tests run hostile inputs under (benchmarks/time_limit.py)."""

from __future__ import annotations

import signal
import time
from types import FrameType

import pytest
from time_limit import Hung, time_limit


def _outer(_signum: int, _frame: FrameType | None) -> None:
    raise AssertionError("the outer alarm went off inside the block")


def test_a_block_over_its_limit_is_interrupted() -> None:
    start = time.monotonic()
    with pytest.raises(Hung, match=r"^still running after 0\.05 s$"), time_limit(0.05):
        time.sleep(5.0)  # a blocking call: the signal interrupts it
    assert time.monotonic() - start < 1.0
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_the_previous_handler_and_alarm_are_back() -> None:
    old = signal.signal(signal.SIGALRM, _outer)
    try:
        signal.setitimer(signal.ITIMER_REAL, 30.0)
        with time_limit(0.5):
            time.sleep(0.05)
        assert signal.getsignal(signal.SIGALRM) is _outer
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 20.0 < left < 29.96  # re-armed for what it had left, not for its full 30 s
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_a_limit_must_be_positive() -> None:
    with pytest.raises(ValueError, match="positive"), time_limit(0.0):
        pass
