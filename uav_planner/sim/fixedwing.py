"""A fixed-wing personality for the simulated vehicle: constant airspeed, bank-limited turns.

:class:`FixedWingSimVehicle` is a :class:`~.vehicle.SimVehicle` whose flight is the fixed-wing
model of :mod:`uav_planner.flown` (ArduPlane's L1 turn anticipation or PX4's NPFG switch,
loiters flown as circles, optional wind) instead of the copter's straight legs. The legs it flies
are the copter's (:meth:`~.kinematics.KinematicFlight._plan_legs`: which items, in which order,
where it holds); only how it flies between them differs. Altitude follows at the airframe's
climb and sink limits; a landing ends on the landing point (no flare or roll-out).

:func:`sim_vehicle` picks the personality by the airframe: the one hook for callers that build
a simulated vehicle for a mission.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..autopilots import ARDUPILOT_SITL, Storage
from ..flown import LOITERS, FixedWingState, NavTarget, initial_heading
from ..mission import Flavour, MissionItem
from ..vehicle import Airframe
from ..vocabulary import Command
from .kinematics import _Leg
from .personalities import ArduPilot
from .vehicle import SimConfig, SimVehicle

STEP_S = 0.1
"""Simulated seconds per step of the fixed-wing model."""


class ArduPlane(ArduPilot):
    """ArduPilot's conventions, with a WAYPOINT stored as ArduPlane stores it.

    ``AP_Mission`` packs a plane's WAYPOINT acceptance radius (param2) and pass-by distance
    (param3) into one 16-bit field, a byte each: whole metres up to 255; ArduCopter keeps the
    hold time (param1) there instead.
    """

    def _store_mission(self, item: MissionItem) -> MissionItem:
        kept = super()._store_mission(item)
        if item.command != Command.NAV_WAYPOINT:
            return kept
        acc = int(item.param2) & 0xFF if math.isfinite(item.param2) and item.param2 > 0 else 0
        passby = int(item.param3) & 0xFF if math.isfinite(item.param3) and item.param3 > 0 else 0
        return replace(kept, param2=float(acc), param3=float(passby))


class FixedWingSimVehicle(SimVehicle):
    """The simulated vehicle flying as a fixed wing.

    Parameters
    ----------
    listen, config
        As :class:`~.vehicle.SimVehicle`.
    airframe
        Airspeed, bank limit and the firmware's guidance parameters.
    wind
        ``(east, north)`` wind, m/s.
    """

    def __init__(
        self,
        listen: str,
        config: SimConfig | None = None,
        *,
        airframe: Airframe,
        wind: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        cfg = config or SimConfig()
        rules = None
        if cfg.flavour is Flavour.ARDUPILOT:
            storage = None if cfg.capacity is None else Storage(*cfg.capacity)
            rules = ArduPlane(cfg.home, storage or ARDUPILOT_SITL)
        super().__init__(listen, cfg, rules=rules)
        self.airframe = airframe
        self.wind = wind
        self._state: FixedWingState | None = None
        self._psi: float | None = None
        self._carry = 0.0
        self._queue: list[_Leg] = []

    def _nav_target(self, leg: _Leg) -> NavTarget:
        """How the fixed-wing model flies a leg with a target."""
        assert leg.target is not None
        xy = np.asarray(leg.target[:2], dtype=np.float64)
        if leg.seq >= len(self._mission):  # flown out after the list was cut
            return NavTarget(leg.seq, int(Command.NAV_WAYPOINT), xy)
        item = self._mission[leg.seq]
        cmd = int(item.command)
        if cmd in LOITERS:
            radius = item.param2 if cmd == 31 else item.param3
            return NavTarget(
                leg.seq,
                cmd,
                xy,
                radius_m=float(radius) if math.isfinite(radius) else 0.0,
                turns=float(item.param1) if cmd == 18 else 1.0,
                time_s=float(item.param1) if cmd == 19 else 0.0,
            )
        acc = item.param2 if cmd == Command.NAV_WAYPOINT and math.isfinite(item.param2) else 0.0
        return NavTarget(leg.seq, cmd, xy, acceptance_m=max(float(acc), 0.0))

    def _sync(self) -> None:
        """Queue to the model every leg with a target the copter's planner has added since.

        The legs are planned a few ahead as the vehicle flies (DO_JUMP loops repeat items), so
        each leg object is queued once, in order.
        """
        st = self._state
        assert st is not None
        queued = {id(leg) for leg in self._queue[st.index :]}
        for leg in self._legs:
            if leg.target is not None and id(leg) not in queued:
                self._queue.append(leg)
                st.targets.append(self._nav_target(leg))

    def _start_state(self) -> None:
        here = self._pos[:2]
        if self._psi is None:  # on the ground: facing the first item away from here
            self._psi = initial_heading(
                here, [leg.target[:2] for leg in self._legs if leg.target is not None]
            )
        pose = (float(here[0]), float(here[1]), self._psi)
        self._state = FixedWingState.start(self.airframe, [], pose, self.wind)
        self._queue = []
        self._sync()

    def _plan_legs(self) -> None:
        super()._plan_legs()
        self._start_state()

    def _hold(self, *, home: bool) -> None:
        super()._hold(home=home)
        self._start_state()

    def _fly(self, now: float) -> None:
        cfg = self.config
        if self._state is None:
            self._start_state()
        st = self._state
        assert st is not None
        # Whole steps only, the rest carried over: the same steps as the planner's prediction.
        self._carry += (now - self._last_step) * cfg.time_scale
        af = self.airframe
        while self._carry >= STEP_S and self._legs:
            leg = self._legs[0]
            self._current = leg.seq
            if leg.target is None:
                self._reached(leg)
                self._sync()
                continue
            self._carry -= STEP_S
            before = st.index
            st.step(STEP_S)
            self._psi = st.psi
            dz = float(leg.target[2] - self._pos[2])
            rate = af.climb_m_s if dz > 0 else af.sink_m_s
            z = self._pos[2] + math.copysign(min(abs(dz), rate * STEP_S), dz)
            self._move(np.array([st.pos[0], st.pos[1], z]), STEP_S)
            for done in self._queue[before : st.index]:
                while self._legs and self._legs[0] is not done:  # DO items on the way
                    self._reached(self._legs[0])
                if self._legs:
                    if done.then_land:  # down on the spot: no flare or roll-out
                        self._pos = np.array([st.pos[0], st.pos[1], 0.0])
                    self._reached(self._legs[0])
                self._sync()
        if not self._legs:
            self._flying = False
            self._complete = True
            self.armed = self.armed and self._pos[2] > 0.0


def sim_vehicle(
    listen: str,
    config: SimConfig | None = None,
    airframe: Airframe | None = None,
    *,
    wind: tuple[float, float] = (0.0, 0.0),
) -> SimVehicle:
    """The simulated vehicle for an airframe: a fixed wing for planes and VTOLs, else the copter.

    Parameters
    ----------
    listen, config
        As :class:`~.vehicle.SimVehicle`.
    airframe
        The vehicle (``None``: the copter, as before).
    wind
        ``(east, north)`` wind for a fixed wing, m/s.
    """
    if airframe is not None and airframe.fixed_wing:
        return FixedWingSimVehicle(listen, config, airframe=airframe, wind=wind)
    return SimVehicle(listen, config)
