"""The simulated vehicle's kinematic flight: legs from the stored mission, flown at a set speed.

The vehicle flies straight at each positioned NAV item in turn at
:attr:`~.vehicle.SimConfig.speed_m_s` (climbing at :attr:`~.vehicle.SimConfig.climb_m_s`), turns
for the next WAYPOINT within its acceptance radius as a real autopilot does, and reports its
position and mission state. What each item flies:

- WAYPOINT, SPLINE_WAYPOINT (straight), the loiters (TURNS, TIME, TO_ALT: their point; an
  unlimited loiter holds there and ends the flight), CONTINUE_AND_CHANGE_ALT, PAYLOAD_PLACE: to
  their position (none, ``(0, 0)``: here, at their altitude);
- TAKEOFF and VTOL_TAKEOFF: a climb. ArduPilot ignores their latitude and longitude (Copter's,
  Plane's and QuadPlane's take-offs climb where they stand); PX4 climbs there too, then flies to
  them ("if we just did a normal takeoff navigate to the actual waypoint now"; a VTOL take-off
  aligns towards its waypoint and transitions): the simulated vehicle flies straight to them,
  climbing on the way (the same track seen from above);
- LAND and VTOL_LAND: to their position at the present altitude, then down; RETURN_TO_LAUNCH:
  home at the present altitude, then down. Either ends the flight;
- DO and condition items, and NAV items with no location: reached at once, nothing flown; the
  camera's commands (``DO_SET_CAM_TRIGG_DIST``, ``IMAGE_START_CAPTURE``, ``DO_DIGICAM_CONTROL``)
  run there, and the camera takes the photos due as the vehicle flies (:mod:`.camera`), each
  reported in a CAMERA_FEEDBACK (ArduPilot) or CAMERA_TRIGGER (PX4);
- DO_JUMP: followed as the personality's autopilot does (:meth:`~.personalities.Personality.
  next_item`: ArduPilot's ``AP_Mission::get_next_cmd``, PX4's ``MissionBase::getNonJumpItem``),
  never reached itself. Legs are planned a few ahead as the flight goes, so that a jump that
  repeats forever flies for as long as the vehicle does.

A mixin of :class:`~.vehicle.SimVehicle`, whose loop calls :meth:`KinematicFlight._fly`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..geometry.frames import LocalFrame
from ..mavlink.wire import mavlink
from ..mission import Flavour, MissionItem, deg_e7
from ..track import TAKEOFF_COMMANDS
from ..vocabulary import LOCATION_COMMANDS, Command, Frame, MissionType

if TYPE_CHECKING:
    from .camera import SimCamera
    from .personalities import Personality
    from .vehicle import SimConfig

_AMSL_FRAMES = frozenset({Frame.GLOBAL, Frame.GLOBAL_INT})
_LANDINGS = frozenset({Command.NAV_LAND, mavlink.MAV_CMD_NAV_VTOL_LAND})
_FLOWN_TO = LOCATION_COMMANDS - TAKEOFF_COMMANDS - _LANDINGS
"""NAV commands flown straight to their location (waypoints, splines, loiters …)."""


@dataclass
class _Leg:
    seq: int
    target: np.ndarray | None  # (x, y, z) local metres, z above home; None: reached at once
    then_land: bool = False
    hold: bool = False  # stay at the target when reached (loiter, land)


class KinematicFlight:
    """Flight and telemetry of :class:`~.vehicle.SimVehicle`: a mixin; the vehicle has the state."""

    config: SimConfig
    armed: bool
    _link: Any
    _frame: LocalFrame
    _rules: Personality
    _stored: dict[int, list[MissionItem]]
    _current: int
    _legs: list[_Leg]
    _next_seq: int
    """The item after the last one planned into ``_legs``."""
    _ended: bool
    """Whether the last leg of the mission is planned (nothing is to follow ``_legs``)."""
    _here: np.ndarray
    """Where the last planned leg ends (local metres)."""
    _jumps_run: dict[int, int]
    """How many times each DO_JUMP (by sequence number) has jumped this flight."""
    _flying: bool
    _complete: bool
    _pos: np.ndarray
    _t0: float
    _last_step: float
    _camera: SimCamera
    _flown_s: float
    """Simulated seconds flown (moving) since the vehicle started."""
    _heading_deg: float
    """Direction of the last horizontal move, degrees clockwise from north."""
    _photos_told: int
    """Photos already reported to the ground station."""

    @property
    def position(self) -> tuple[float, float, float]:
        """Current ``(lat, lon, altitude above home)``: degrees, degrees, metres."""
        lat, lon = self._frame.to_geo(self._pos[:2])
        return float(lat), float(lon), float(self._pos[2])

    @property
    def _mission(self) -> list[MissionItem]:
        """The stored mission items (what the vehicle flies)."""
        return self._stored[MissionType.MISSION]

    def _target(self, item: MissionItem, here: np.ndarray) -> np.ndarray:
        z = item.z - self.config.home[2] if item.frame in _AMSL_FRAMES else item.z
        if item.x == 0 and item.y == 0:
            return np.array([here[0], here[1], z])
        x, y = self._frame.to_local(np.array([item.lat, item.lon]))
        return np.array([float(x), float(y), z])

    def _plan_legs(self) -> None:
        """Plan the flight on from the current item (a new flight: jump counts start again)."""
        self._complete = False
        if not self._flying:
            self._jumps_run = {}
        self._legs = []
        self._next_seq = self._current
        self._ended = False
        self._here = self._pos.copy()
        self._fill()

    def _fill(self) -> None:
        """Plan legs until two positioned ones are ahead (for the turn at the first) or the end."""
        mission = self._mission
        for _ in range(len(mission) + 1):  # a loop of DO items only: plan more as it flies
            if self._ended or sum(leg.target is not None for leg in self._legs) >= 2:
                return
            seq = self._rules.next_item(mission, self._next_seq, self._jumps_run)
            if seq is None:
                self._ended = True
                return
            self._next_seq = seq + 1
            self._legs.append(self._leg_for(seq, mission[seq]))

    def _leg_for(self, seq: int, item: MissionItem) -> _Leg:
        """The leg item ``seq`` flies from where the last planned leg ends (module text)."""
        here = self._here
        cmd = item.command
        if cmd in TAKEOFF_COMMANDS:
            target = self._target(item, here)
            if not (self._rules.takeoff_flies_to_position and item.has_position):
                target[:2] = here[:2]
        elif cmd in _FLOWN_TO:
            target = self._target(item, here)
        elif cmd in _LANDINGS:
            t = self._target(item, here)
            target = np.array([t[0], t[1], here[2]])
        elif cmd == Command.NAV_RETURN_TO_LAUNCH:
            target = np.array([0.0, 0.0, here[2]])
        else:
            return _Leg(seq, None)
        land = cmd in _LANDINGS or cmd == Command.NAV_RETURN_TO_LAUNCH
        hold = land or cmd == Command.NAV_LOITER_UNLIM
        self._here = np.array([target[0], target[1], 0.0]) if land else target
        self._ended = self._ended or hold
        return _Leg(seq, target, then_land=land, hold=hold)

    def _hold(self, *, home: bool) -> None:
        """Leave the mission: hold here (loiter), or fly home at this altitude and land (RTL)."""
        target = np.array([0.0, 0.0, self._pos[2]]) if home else self._pos.copy()
        self._legs = [_Leg(self._current, target, then_land=home, hold=True)]
        self._ended = True

    def _fly(self, now: float) -> None:
        cfg = self.config
        budget = (now - self._last_step) * cfg.time_scale  # simulated seconds to spend
        instant = 4 * len(self._mission) + 8  # items reached at once, at most, this step
        while budget > 0 and self._legs:
            leg = self._legs[0]
            self._current = leg.seq
            if leg.target is None:
                instant -= 1
                if instant < 0:  # a loop of DO items only: go on next step
                    break
                self._reached(leg)
                continue
            delta = leg.target - self._pos
            horizontal = float(np.hypot(delta[0], delta[1]))
            radius = self._turn_radius(leg, float(delta[2]))
            if radius > 0 and horizontal <= radius:  # within the acceptance radius: move on
                self._reached(leg)
                continue
            if radius > 0:  # fly only to the edge of the acceptance radius
                delta = delta * (1.0 - radius / horizontal)
                horizontal -= radius
            need = max(horizontal / cfg.speed_m_s, abs(delta[2]) / cfg.climb_m_s)
            if need <= budget:
                self._move(self._pos + delta if radius > 0 else leg.target.copy(), need)
                budget -= need
                if leg.then_land:
                    leg.target = np.array([self._pos[0], self._pos[1], 0.0])
                    leg.then_land = False
                    continue
                self._reached(leg)
            else:
                self._move(self._pos + delta * (budget / need), budget)
                budget = 0.0
        if not self._legs:
            self._flying = False
            self._complete = True
            if self._pos[2] <= 0.0:
                self.armed = False

    def _move(self, to: np.ndarray, seconds: float) -> None:
        """Fly straight to ``to`` (local metres) in ``seconds``, taking the photos due."""
        step = to[:2] - self._pos[:2]
        if float(np.hypot(*step)) > 1e-9:
            self._heading_deg = math.degrees(math.atan2(step[0], step[1])) % 360.0
        t = self._flown_s
        self._camera.moved(self._pos, to, t, t + seconds, self._heading_deg)
        self._pos = to
        self._flown_s = t + seconds
        self._tell_photos()

    def _tell_photos(self) -> None:
        """Report the new photos: CAMERA_FEEDBACK (ArduPilot), CAMERA_TRIGGER (PX4)."""
        shots = self._camera.shots
        for k in range(self._photos_told, len(shots)):
            shot = shots[k]
            usec = round(shot.time_s * 1e6)
            if self._camera.flavour is Flavour.ARDUPILOT:
                lat, lon = self._frame.to_geo(shot.at[:2])
                self._link.mav.camera_feedback_send(
                    usec,
                    0,
                    0,
                    k,
                    deg_e7(float(lat)),
                    deg_e7(float(lon)),
                    float(self.config.home[2] + shot.at[2]),
                    float(shot.at[2]),
                    0.0,
                    0.0,
                    shot.heading_deg,
                    0.0,
                    mavlink.CAMERA_FEEDBACK_PHOTO,
                    k + 1,
                )
            else:
                self._link.mav.camera_trigger_send(usec, k)
        self._photos_told = len(shots)

    def _turn_radius(self, leg: _Leg, vertical: float) -> float:
        """How near a leg's WAYPOINT counts as reached (its acceptance radius), metres; else 0.

        Only a level WAYPOINT with a positional leg after it has one: the vehicle then turns for
        the next item there, cutting the corner as a real autopilot does.
        """
        if leg.seq >= len(self._mission):  # flown out after the list was cut (ArduPilot)
            return 0.0
        item = self._mission[leg.seq]
        if item.command != Command.NAV_WAYPOINT or leg.hold or abs(vertical) > 0.5:
            return 0.0
        if item.param1 > 0:  # a hold time: the vehicle flies to the waypoint itself
            return 0.0
        if not any(other.target is not None for other in self._legs[1:]):
            return 0.0
        if self.config.flavour is Flavour.PX4 and item.param2 > 0:
            return float(item.param2)
        return self.config.acceptance_radius_m

    def _reached(self, leg: _Leg) -> None:
        if leg.target is None and leg.seq < len(self._mission):
            self._camera.command(
                self._mission[leg.seq], self._pos, self._flown_s, self._heading_deg
            )
            self._tell_photos()
        # Send the position at the waypoint itself, so that the streamed track has the corners.
        self._send_position()
        self._link.mav.mission_item_reached_send(leg.seq)
        self._legs.pop(0)
        if leg.hold:
            self._legs.clear()
            self._ended = True
        self._fill()
        if self._legs:
            self._current = self._legs[0].seq
        self._send_current()

    def _send_position(self) -> None:
        lat, lon, rel = self.position
        amsl = self.config.home[2] + rel
        self._link.mav.global_position_int_send(
            int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF,
            deg_e7(lat),
            deg_e7(lon),
            round(amsl * 1000),
            round(rel * 1000),
            0,
            0,
            0,
            0,
        )

    def _send_current(self) -> None:
        n = len(self._mission)
        if n == 0:
            state = mavlink.MISSION_STATE_NO_MISSION
        elif self._flying:
            state = mavlink.MISSION_STATE_ACTIVE
        elif self._complete:
            state = mavlink.MISSION_STATE_COMPLETE
        else:
            state = mavlink.MISSION_STATE_NOT_STARTED
        self._link.mav.mission_current_send(self._current, n, state, int(self._flying))
