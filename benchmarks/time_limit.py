"""A wall-clock limit on a block of code, for the sweeps here and for the tests.

Not a benchmark script: the one copy of the alarm the fuzz sweeps and the tests run hostile
inputs under. It lives here because a script in ``benchmarks/`` imports only from its own folder
and the installed package; the tests find it through pytest's ``pythonpath`` and mypy through
``mypy_path`` (pyproject.toml). It is not product code: ``SIGALRM`` exists only on POSIX and
only the main thread receives it.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class Hung(BaseException):
    """A block ran past its :func:`time_limit`.

    A ``BaseException``, so that no ``except Exception`` in the code under test can take it for
    an error of its own and carry on.
    """


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`Hung` in the block once ``seconds`` (wall clock) have passed.

    Code that polls or blocks in a system call (``open`` of a FIFO, a socket wait) is
    interrupted, so a hang becomes a failure instead of a stalled run. On exit the previous
    ``SIGALRM`` handler is back and a previous alarm is armed again for the time it had left (one
    that fell due inside the block goes off at once).

    Parameters
    ----------
    seconds
        The limit, seconds (> 0).

    Raises
    ------
    Hung
        From inside the block, ``"still running after {seconds} s"``.
    ValueError
        If ``seconds`` is not positive (an alarm of 0 s is no alarm).
    """
    if not seconds > 0:
        raise ValueError(f"a time limit must be positive, got {seconds!r} s")

    def expire(_signum: int, _frame: FrameType | None) -> None:
        raise Hung(f"still running after {seconds:g} s")

    old_handler = signal.signal(signal.SIGALRM, expire)
    old_delay, old_interval = signal.setitimer(signal.ITIMER_REAL, seconds)
    start = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_handler)
        if old_delay > 0:
            left = old_delay - (time.monotonic() - start)
            signal.setitimer(signal.ITIMER_REAL, max(left, 1e-6), old_interval)
