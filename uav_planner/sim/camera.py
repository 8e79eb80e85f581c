"""The simulated vehicle's camera: photos triggered by mission items, as each autopilot does.

What each command does is read from the autopilots' sources:

ArduPilot (``AP_Camera::handle_command``, ``AP_Camera_Backend::update`` and ``take_picture``)
    ``DO_SET_CAM_TRIGG_DIST`` sets the trigger distance to param1 (≤ 0: off) and takes a photo
    when param3 is 1. While the distance is positive the camera takes a photo whenever the
    vehicle is that far (horizontally, in a straight line) from where the last one was taken;
    a distance turned on with no photo since it was last off counts from where it was turned
    on, without a photo there. ``IMAGE_START_CAPTURE`` (param1 ≥ 0, the camera) takes one
    photo when param3 is 1 or param2 and param3 are both 0, else a photo every param2 seconds,
    param3 of them (0: until ``IMAGE_STOP_CAPTURE``); photos by time take the place of those
    by distance while they run. ``DO_DIGICAM_CONTROL`` takes one when its shooting command
    (param5, the item's ``x``) is 1. Each photo is reported in a CAMERA_FEEDBACK.
PX4 (``camera_trigger.cpp``, ``TRIG_MODE`` 4 "distance on command"; ``Navigator::
publish_vehicle_command``)
    ``DO_SET_CAM_TRIGG_DIST`` with param1 > 0 sets the distance and starts the trigger afresh,
    which takes a photo at once (the first valid position); param1 0 pauses it, -1 turns it
    off; param3 > 0 takes one photo now ("trigger once immediately": one in all with a start).
    While it runs, a photo is taken whenever the vehicle is the distance from the last one.
    ``IMAGE_START_CAPTURE`` with param3 1 is sent on as ``DO_DIGICAM_CONTROL`` (one photo);
    any other goes to a MAVLink camera component, which this vehicle does not have.
    ``DO_DIGICAM_CONTROL`` takes one when param5 is 1. Each photo is reported in a
    CAMERA_TRIGGER.

The firmware checks the distance at its loop rate (50 Hz and 20 Hz), so a real photo lands up to
one turn of it past the point this camera computes exactly (0.3 m at 15 m/s on ArduPilot), and
never two in one turn (kept here: :data:`LOOP_RATE_HZ`); the minimum interval between
photos (``CAM1_INTRVAL_MIN``, ``TRIG_MIN_INTERVA``) is taken as 0. ``DO_SET_CAM_TRIGG_INTERVAL``
is not acted on: ArduPilot's camera does not take it, and PX4's takes it only in its interval
modes (``TRIG_MODE`` 1 and 2), not with distance triggering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..mavlink.wire import mavlink
from ..mission import Flavour, MissionItem
from ..vocabulary import Command

_DIGICAM = mavlink.MAV_CMD_DO_DIGICAM_CONTROL
_STOP_CAPTURE = mavlink.MAV_CMD_IMAGE_STOP_CAPTURE
LOOP_RATE_HZ = {Flavour.ARDUPILOT: 50.0, Flavour.PX4: 20.0}
"""How often the firmware checks the distance (``AP_Camera::update``, ``CameraTrigger::Run``):
photos by distance are never closer in time than one turn of it."""


@dataclass(frozen=True)
class Photo:
    """A photo the simulated vehicle took.

    Attributes
    ----------
    index
        Its number, from 0 in the order taken.
    time_s
        When, simulated seconds since the vehicle started.
    lat, lon
        Where, degrees.
    alt_m
        Height above home, metres.
    heading_deg
        The vehicle's heading (its direction of travel), degrees clockwise from north.
    """

    index: int
    time_s: float
    lat: float
    lon: float
    alt_m: float
    heading_deg: float


@dataclass
class Shot:
    """A photo in the vehicle's local frame, before it is placed on the globe.

    Attributes
    ----------
    time_s
        Simulated seconds since the vehicle started.
    at
        ``(x, y, z)`` local metres (east, north, up from home).
    heading_deg
        Degrees clockwise from north.
    """

    time_s: float
    at: NDArray[np.float64]
    heading_deg: float


class SimCamera:
    """A camera driven by mission items; ArduPilot's or PX4's rules (module docstring).

    Parameters
    ----------
    flavour
        Whose rules it follows.
    """

    def __init__(self, flavour: Flavour) -> None:
        self.flavour = flavour
        self.shots: list[Shot] = []
        """The photos taken so far, in order."""
        self._distance = 0.0
        """Trigger distance, metres; 0: not triggering by distance."""
        self._last: NDArray[np.float64] | None = None
        """Where the distance is counted from (the last photo, or where it was turned on)."""
        self._interval_s = 0.0
        self._remaining = 0
        """Photos by time still to take (ArduPilot; -1: until stopped)."""
        self._last_photo_s = -math.inf

    def command(self, item: MissionItem, at: NDArray[np.float64], t: float, heading: float) -> None:
        """Run a mission item at ``at`` (local ``x, y, z``) and simulated time ``t`` seconds."""
        if self.flavour is Flavour.ARDUPILOT:
            self._ardupilot(item, at, t, heading)
        else:
            self._px4(item, at, t, heading)

    def _ardupilot(
        self, item: MissionItem, at: NDArray[np.float64], t: float, heading: float
    ) -> None:
        cmd, p1, p2, p3 = item.command, item.param1, item.param2, item.param3
        if cmd == Command.DO_SET_CAM_TRIGG_DIST:
            self._distance = p1 if p1 > 0 else 0.0
            if self._distance == 0.0:
                self._last = None  # update(): off, the counting point is forgotten
            if p3 == 1.0:
                self._take(at, t, heading)
            elif self._distance > 0 and self._last is None:
                self._last = at[:2].copy()  # counted from here, no photo
        elif cmd == _DIGICAM:
            if item.x == 1:
                self._take(at, t, heading)
        elif cmd == Command.IMAGE_START_CAPTURE and p1 >= 0:
            if p3 == 1.0 or (p2 == 0.0 and p3 == 0.0):
                self._take(at, t, heading)
            elif p2 > 0 and p3 >= 0:
                self._interval_s, self._remaining = p2, int(p3) if p3 > 0 else -1
        elif cmd == _STOP_CAPTURE and p1 >= 0:
            self._remaining = 0

    def _px4(self, item: MissionItem, at: NDArray[np.float64], t: float, heading: float) -> None:
        cmd, p1, p3 = item.command, item.param1, item.param3
        if cmd == Command.DO_SET_CAM_TRIGG_DIST:
            if p1 > 0:
                self._distance, self._last = p1, None  # started afresh
            elif _whole(p1) in (0, -1):
                self._distance = 0.0  # paused or off
            if self._distance > 0 and self._last is None:
                # update_distance(): the first valid position takes a photo (the one-shot's,
                # when param3 asks for one: a single photo either way) and is counted from.
                self._take(at, t, heading)
                self._last = at[:2].copy()
            elif p3 > 0:
                self._take(at, t, heading)
        elif cmd == _DIGICAM:
            if item.x == 1:
                self._take(at, t, heading)
        elif cmd == Command.IMAGE_START_CAPTURE and math.isfinite(p3) and int(p3) == 1:
            self._take(at, t, heading)  # sent on as DO_DIGICAM_CONTROL

    def moved(
        self,
        a: NDArray[np.float64],
        b: NDArray[np.float64],
        t0: float,
        t1: float,
        heading: float,
    ) -> None:
        """The vehicle flew straight from ``a`` to ``b`` (local metres) from ``t0`` to ``t1``.

        Takes the photos due on the way: by time while a capture by time runs (ArduPilot),
        else by distance.
        """
        if self._remaining:
            t = max(self._last_photo_s + self._interval_s, t0)
            while self._remaining and t <= t1:
                f = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
                self._take(a + f * (b - a), t, heading)
                if self._remaining > 0:
                    self._remaining -= 1
                t += self._interval_s
            return
        if self._distance <= 0 or self._last is None:
            return
        u = b[:2] - a[:2]
        length = float(np.hypot(*u))
        if length <= 0:
            return
        u = u / length
        d = self._distance
        # One photo per turn of the firmware's loop at most (a tiny distance, a fast vehicle):
        # the next no nearer along a → b than ``least``, ``step`` metres after the one before.
        step = length / (t1 - t0) / LOOP_RATE_HZ[self.flavour] if t1 > t0 else 0.0
        soonest = self._last_photo_s + 1.0 / LOOP_RATE_HZ[self.flavour]
        least = (soonest - t0) / (t1 - t0) * length if t1 > t0 else 0.0
        done = 0.0  # metres of a → b flown
        while True:
            # How far on the vehicle is d from the last photo: the far root of |w + s·u| = d,
            # w = (the point) − (the last photo); at once if it is that far already.
            w = a[:2] + done * u - self._last
            along = float(w @ u)
            s = max(-along + math.sqrt(max(along * along - float(w @ w) + d * d, 0.0)), 0.0)
            done = max(done + s, least)
            if done > length:
                return
            f = done / length
            at = a + f * (b - a)
            self._take(at, t0 + f * (t1 - t0), heading)
            self._last = at[:2].copy()
            least = done + step

    def _take(self, at: NDArray[np.float64], t: float, heading: float) -> None:
        """A photo here; ArduPilot's ``take_picture`` also counts the distance from it."""
        self.shots.append(Shot(t, np.array(at, dtype=np.float64), heading))
        self._last_photo_s = t
        if self.flavour is Flavour.ARDUPILOT and self._distance > 0:
            self._last = np.array(at[:2], dtype=np.float64)


def _whole(value: float) -> int | None:
    """``value`` as PX4's ``commandParamToInt`` rounds it (None for NaN)."""
    return round(value) if math.isfinite(value) else None
