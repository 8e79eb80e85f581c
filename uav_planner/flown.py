"""The track a fixed wing flies through its mission items: a kinematic model of its guidance.

A point mass at constant airspeed turns at a lateral acceleration limited by the bank angle,
``a ≤ g·tan φ``, in an optional constant wind. Its guidance is the firmware's, reduced to what
shapes the track:

- **ArduPlane** (``AP_L1_Control``): L1 line following, ``a = 4ζ²·V²/L1·sin(η)`` with
  ``L1 = ζ·T·V/π``; a waypoint is done ``min(WP_RADIUS·EAS2TAS², L1)·min(turn/90°, 1)`` before it
  (param2 > 0 replaces that distance) or once past its finish line, and the next line starts at
  the waypoint, not at the aircraft.
- **PX4** (NPFG): the same line following with NPFG_PERIOD; the switch comes at
  ``max(param2, the controller's switch distance)`` whatever the turn (Navigator's
  ``get_acceptance_radius``).
- **Loiters** (LOITER_UNLIM / TURNS / TIME / TO_ALT): a circle at the radius the firmware flies
  (:meth:`~uav_planner.vehicle.Airframe.loiter_radius`), clockwise for a positive radius,
  tracked by a vector field with the centripetal feed-forward. LOITER_UNLIM is flown one turn.

One model serves the planner's prediction (:mod:`.planning.fixed_wing`) and the simulator
(:mod:`.sim.fixedwing`). Left out: roll dynamics (the bank is reached at once), the TECS energy
loop (altitude is not modelled), take-off and landing flare.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .vehicle import Airframe, Firmware, G

LOITER_TURNS = 18
LOITER_TIME = 19
LOITERS = frozenset({17, LOITER_TURNS, LOITER_TIME, 31})
"""NAV_LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, LOITER_TO_ALT."""

NPFG_DAMPING = 0.7071
"""NPFG_DAMPING's default."""

BEHIND_RAD = math.radians(5.0)
"""Within this of straight behind, which way a plane turns back onto its line is not known: a
gust or a sensor's noise decides, and the firmware then keeps that way (ArduPlane's
``AP_L1_Control::_prevent_indecision``). The model turns the way its ``turn_bias`` says, and a
check flies both (:func:`~uav_planner.planning.fixed_wing.check_flown`)."""


@dataclass(frozen=True)
class NavTarget:
    """One positioned mission item, as the guidance flies it (local metres).

    Attributes
    ----------
    seq
        The item's index in the mission.
    command
        MAV_CMD id.
    xy
        ``(2,)`` position, metres.
    radius_m
        Loiter radius as the item gives it, signed (positive clockwise; 0: the default).
    turns, time_s
        LOITER_TURNS turns, LOITER_TIME seconds.
    acceptance_m
        A WAYPOINT's param2 (0: the firmware's own).
    """

    seq: int
    command: int
    xy: NDArray[np.float64]
    radius_m: float = 0.0
    turns: float = 1.0
    time_s: float = 0.0
    acceptance_m: float = 0.0

    @property
    def loiter(self) -> bool:
        """Whether it is flown as a circle."""
        return self.command in LOITERS


@dataclass(frozen=True)
class FlownTrack:
    """Where the model flew.

    Attributes
    ----------
    xy
        ``(n, 2)`` positions every :attr:`dt_s`, metres.
    heading
        ``(n,)`` course over ground, radians anticlockwise from east.
    reached
        ``(seq, sample index)`` for each item, in the order they were done.
    dt_s
        Sample interval, seconds.
    finished
        Whether every item was flown (False: the time limit came first).
    turned_by_bias
        Whether a turn back onto a line straight behind went the way the ``turn_bias`` said
        (:data:`BEHIND_RAD`): the other way is as likely.
    """

    xy: NDArray[np.float64]
    heading: NDArray[np.float64]
    reached: tuple[tuple[int, int], ...]
    dt_s: float
    finished: bool
    turned_by_bias: bool = False

    @property
    def length_m(self) -> float:
        """Length of the track, metres."""
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum()) if len(self.xy) > 1 else 0.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class FixedWingState:
    """The model's state as it steps: position, air heading, active item.

    Build it with :meth:`start`, then :meth:`step`.
    """

    airframe: Airframe
    targets: list[NavTarget]
    pos: NDArray[np.float64]
    psi: float
    wind: NDArray[np.float64]
    index: int = 0
    prev: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    loiter_angle: float = 0.0
    loiter_time: float = 0.0
    loiter_last: float | None = None
    reached: list[int] = field(default_factory=list)
    turn_bias: float = 1.0
    """+1: a turn back onto a line straight behind (:data:`BEHIND_RAD`) goes left; -1: right."""
    turned_by_bias: bool = False
    """Whether :attr:`turn_bias` has picked a turn's way."""

    @classmethod
    def start(
        cls,
        airframe: Airframe,
        targets: list[NavTarget],
        pose: tuple[float, float, float],
        wind: tuple[float, float] = (0.0, 0.0),
        turn_bias: float = 1.0,
    ) -> FixedWingState:
        """At ``pose`` ``(x, y, heading)`` (metres, radians), about to fly ``targets``."""
        xy = np.array(pose[:2], dtype=np.float64)
        return cls(
            airframe,
            list(targets),
            xy,
            float(pose[2]),
            np.asarray(wind, float),
            prev=xy.copy(),
            turn_bias=turn_bias,
        )

    @property
    def done(self) -> bool:
        """Whether every target is flown."""
        return self.index >= len(self.targets)

    @property
    def ground_velocity(self) -> NDArray[np.float64]:
        """Air velocity plus wind, m/s."""
        v = self.airframe.cruise_m_s
        return np.array([v * math.cos(self.psi), v * math.sin(self.psi)]) + self.wind

    def _line_accel(
        self, a: NDArray[np.float64], b: NDArray[np.float64], period: float, zeta: float
    ) -> float:
        """L1 lateral acceleration (positive left) to follow the line a → b."""
        vg = self.ground_velocity
        speed = max(float(np.hypot(*vg)), 0.1)
        l1 = zeta * period * speed / math.pi
        ab = b - a
        n = float(np.hypot(*ab))
        if n < 1e-6:
            ab = b - self.pos
            n = max(float(np.hypot(*ab)), 1e-6)
        u = ab / n
        rel = self.pos - a
        xtrack = u[0] * rel[1] - u[1] * rel[0]  # > 0: left of the line
        nu2 = math.atan2(u[0] * vg[1] - u[1] * vg[0], float(u @ vg))
        nu1 = math.asin(max(-0.7071, min(0.7071, xtrack / l1)))
        if math.pi - abs(nu2) < BEHIND_RAD:  # the line straight behind: the bias picks the way
            self.turned_by_bias = True
            return 4.0 * zeta * zeta * speed * speed / l1 * self.turn_bias
        nu = max(-math.pi / 2, min(math.pi / 2, nu1 + nu2))
        return -4.0 * zeta * zeta * speed * speed / l1 * math.sin(nu)

    def _circle_accel(
        self, c: NDArray[np.float64], r: float, cw: bool, period: float, zeta: float
    ) -> float:
        vg = self.ground_velocity
        speed = max(float(np.hypot(*vg)), 0.1)
        l1 = zeta * period * speed / math.pi
        rel = self.pos - c
        rho = max(float(np.hypot(*rel)), 1e-6)
        gamma = math.atan2(rel[1], rel[0])
        s = -1.0 if cw else 1.0  # +1: anticlockwise
        chi_d = gamma + s * (math.pi / 2 + math.atan(2.0 * (rho - r) / l1))
        chi = math.atan2(vg[1], vg[0])
        err = max(-math.pi / 2, min(math.pi / 2, _wrap(chi_d - chi)))
        ff = s * speed * speed / max(rho, 0.5 * r) if abs(rho - r) < l1 else 0.0
        return ff + 4.0 * zeta * zeta * speed * speed / l1 * math.sin(err)

    def _switch_distance(self, t: NavTarget) -> float:
        """How near the active WAYPOINT counts as done, metres."""
        af = self.airframe
        nxt = self.targets[self.index + 1] if self.index + 1 < len(self.targets) else None
        if nxt is None:
            return 0.0
        into = math.atan2(*(t.xy - self.prev)[::-1])
        out = math.atan2(*(nxt.xy - t.xy)[::-1])
        turn = abs(math.degrees(_wrap(out - into))) if not nxt.loiter else 90.0
        return af.turn_lead_m(turn, t.acceptance_m)

    def _advance(self) -> None:
        t = self.targets[self.index]
        self.reached.append(t.seq)
        self.prev = t.xy.copy()
        self.index += 1
        self.loiter_angle = self.loiter_time = 0.0
        self.loiter_last = None

    def step(self, dt: float) -> None:
        """Fly ``dt`` seconds: move on to the next item if this one is done, then steer for it."""
        if not self.done:
            self._check_done(dt)
        if self.done:
            self.pos = self.pos + self.ground_velocity * dt
            return
        af = self.airframe
        t = self.targets[self.index]
        if af.firmware is Firmware.PX4:
            period, zeta = af.npfg_period_s, NPFG_DAMPING
        else:
            period, zeta = af.l1_period_s, af.l1_damping
        if t.loiter:
            acc = self._circle_accel(
                t.xy, af.loiter_radius(t.radius_m), t.radius_m >= 0, period, zeta
            )
        else:
            acc = self._line_accel(self.prev, t.xy, period, zeta)
        amax = G * math.tan(math.radians(af.max_bank_deg))
        acc = max(-amax, min(amax, acc))
        self.psi += acc / af.cruise_m_s * dt
        self.pos = self.pos + self.ground_velocity * dt

    def _check_done(self, dt: float) -> None:
        """Advance past the active item if the firmware would count it done here."""
        af = self.airframe
        t = self.targets[self.index]
        if t.loiter:
            r = af.loiter_radius(t.radius_m)
            rel = self.pos - t.xy
            if float(np.hypot(*rel)) < r * 1.05 + 5.0:  # on the circle: count the turn
                ang = math.atan2(rel[1], rel[0])
                if self.loiter_last is not None:
                    self.loiter_angle += abs(_wrap(ang - self.loiter_last))
                self.loiter_last = ang
                self.loiter_time += dt
            if t.command == LOITER_TIME:
                if self.loiter_time >= t.time_s:
                    self._advance()
            elif self.loiter_angle >= 2.0 * math.pi * (
                t.turns if t.command == LOITER_TURNS else 1.0
            ):
                self._advance()
            return
        d = float(np.hypot(*(t.xy - self.pos)))
        ab = t.xy - self.prev
        past = float((self.pos - t.xy) @ ab) > 0 and float(np.hypot(*ab)) > 1e-6
        if d <= max(self._switch_distance(t), 0.5 * af.cruise_m_s * dt) or past:
            self._advance()


def track_name(airframe: Airframe) -> str:
    """What figures and recordings call the track: ``"flown track (ArduPlane L1)"`` or PX4 NPFG."""
    return f"flown track ({airframe.firmware.guidance})"


def initial_heading(start: ArrayLike, points: Sequence[ArrayLike]) -> float:
    """The course a plane starts on, radians: towards the first of ``points`` over 1 m away.

    0 (east) if none is.
    """
    here = np.asarray(start, dtype=np.float64).reshape(2)
    for p in points:
        d = np.asarray(p, dtype=np.float64).reshape(2) - here
        if float(np.hypot(*d)) > 1.0:
            return math.atan2(d[1], d[0])
    return 0.0


def fly(
    targets: list[NavTarget],
    airframe: Airframe,
    pose: tuple[float, float, float],
    *,
    wind: tuple[float, float] = (0.0, 0.0),
    dt_s: float = 0.1,
    max_time_s: float | None = None,
    turn_bias: float = 1.0,
) -> FlownTrack:
    """Fly ``targets`` from ``pose`` and return the track.

    Parameters
    ----------
    targets
        The positioned items in flying order.
    airframe
        Speed, bank limit and the firmware's parameters.
    pose
        ``(x, y, heading)`` at the start: metres, radians anticlockwise from east.
    wind
        ``(east, north)`` wind the air mass moves with, m/s.
    dt_s
        Step, seconds.
    max_time_s
        Stop after this long (default: 3× the straight-line time of the targets, plus loiters).
    turn_bias
        Which way a turn back onto a line straight behind goes: +1 left, -1 right
        (:data:`BEHIND_RAD`).
    """
    st = FixedWingState.start(airframe, targets, pose, wind, turn_bias)
    if max_time_s is None:
        pts = np.concatenate([np.array(pose[:2])[None]] + [t.xy[None] for t in targets])
        dist = float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0
        loiter = sum(
            2 * math.pi * airframe.loiter_radius(t.radius_m) * max(t.turns, 1.0)
            + t.time_s * airframe.cruise_m_s
            for t in targets
            if t.loiter
        )
        max_time_s = 3.0 * (dist + loiter) / airframe.cruise_m_s + 60.0
    steps = math.ceil(max_time_s / dt_s)
    xy = np.empty((steps + 1, 2))
    hd = np.empty(steps + 1)
    xy[0] = st.pos
    hd[0] = math.atan2(*st.ground_velocity[::-1])
    reached: list[tuple[int, int]] = []
    n = 0
    while n < steps and not st.done:
        before = len(st.reached)
        st.step(dt_s)
        n += 1
        xy[n] = st.pos
        v = st.ground_velocity
        hd[n] = math.atan2(v[1], v[0])
        reached += [(s, n) for s in st.reached[before:]]
    return FlownTrack(
        xy[: n + 1].copy(), hd[: n + 1].copy(), tuple(reached), dt_s, st.done, st.turned_by_bias
    )
