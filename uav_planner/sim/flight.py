"""Check a flown mission against the environment it was planned in."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..geometry.workspace import Workspace
    from ..mavlink.client import FlightLog


@dataclass(frozen=True)
class FlightCheck:
    """Where a vehicle flew, and whether every leg of it stayed in free space.

    Attributes
    ----------
    track
        ``(N, 2)`` streamed positions in the workspace's local frame, metres (x east, y north).
    flown_m
        Length of the track, metres.
    reached
        Mission item numbers from MISSION_ITEM_REACHED, in the order received.
    violations
        Indices of the legs of ``track`` (leg ``i`` joins positions ``i`` and ``i + 1``) that
        leave the fence or enter a buffered no-fly zone.
    """

    track: NDArray[np.float64]
    flown_m: float
    reached: tuple[int, ...]
    violations: tuple[int, ...]

    @property
    def ok(self) -> bool:
        """True when no leg of the track leaves free space."""
        return not self.violations


def check_flight(flight: FlightLog, ws: Workspace) -> FlightCheck:
    """Check every leg between consecutive streamed positions against the free space.

    Parameters
    ----------
    flight
        What the vehicle streamed (latitude and longitude in degrees; altitude is not checked).
    ws
        The environment the route was planned in; its frame converts degrees to local metres.

    Returns
    -------
    FlightCheck
        The track in local metres, its length, the items reached and the legs that left free
        space (checked exactly, with shapely, by :meth:`Workspace.path_violations`).
    """
    track = ws.frame.to_local(flight.positions[:, :2]).reshape(-1, 2)
    flown = float(np.hypot(*np.diff(track, axis=0).T).sum())
    bad = ws.path_violations(track) if len(track) else []
    return FlightCheck(track, flown, tuple(flight.reached), tuple(bad))
