"""Seeded fault injection for the simulated vehicle's link: loss, duplicates, delay, reordering."""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

T = TypeVar("T")


@dataclass(frozen=True)
class Faults:
    """How the link misbehaves, per packet.

    Attributes
    ----------
    drop_in
        Fraction of packets from the ground station that are lost, in [0, 1).
    drop_out
        Fraction of packets to the ground station that are lost, in [0, 1).
    duplicate
        Fraction of packets (either way) delivered twice, in [0, 1].
    delay_s
        Latency added to every packet, seconds.
    reorder
        Fraction of packets (either way) held back by ``reorder_delay_s`` more, so that later
        packets overtake them, in [0, 1].
    reorder_delay_s
        Extra latency of a held-back packet, seconds.
    """

    drop_in: float = 0.0
    drop_out: float = 0.0
    duplicate: float = 0.0
    delay_s: float = 0.0
    reorder: float = 0.0
    reorder_delay_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("drop_in", "drop_out"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {v}")
        for name in ("duplicate", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        for name in ("delay_s", "reorder_delay_s"):
            v = getattr(self, name)
            if not (v >= 0.0 and math.isfinite(v)):
                raise ValueError(f"{name} must be a finite number >= 0, got {v}")

    @classmethod
    def loss(cls, fraction: float, *, duplicate: float = 0.0) -> Faults:
        """The same loss ``fraction`` each way (and optional duplicates)."""
        return cls(drop_in=fraction, drop_out=fraction, duplicate=duplicate)


class FaultyQueue(Generic[T]):
    """Packets of one direction on their way: dropped, duplicated and delayed as ``Faults`` say.

    Parameters
    ----------
    faults
        The fault settings.
    drop
        This direction's loss fraction (``faults.drop_in`` or ``faults.drop_out``).
    rng
        The random source (shared by both directions of one vehicle, so a seed fixes a run).
    """

    def __init__(self, faults: Faults, drop: float, rng: np.random.Generator) -> None:
        self._faults = faults
        self._drop = drop
        self._rng = rng
        self._heap: list[tuple[float, int, T]] = []
        self._order = itertools.count()
        self.dropped = 0
        self.duplicated = 0

    def put(self, packet: T, now: float) -> None:
        """Hand ``packet`` to the link at time ``now`` (seconds, monotonic)."""
        f = self._faults
        copies = 1
        if f.duplicate and self._rng.random() < f.duplicate:
            copies = 2
            self.duplicated += 1
        for _ in range(copies):
            if self._drop and self._rng.random() < self._drop:
                self.dropped += 1
                continue
            at = now + f.delay_s
            if f.reorder and self._rng.random() < f.reorder:
                at += f.reorder_delay_s
            heapq.heappush(self._heap, (at, next(self._order), packet))

    def due(self, now: float) -> list[T]:
        """The packets that arrive by ``now``, in arrival order."""
        out: list[T] = []
        while self._heap and self._heap[0][0] <= now:
            out.append(heapq.heappop(self._heap)[2])
        return out
