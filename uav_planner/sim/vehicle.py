"""A simulated MAVLink autopilot over a real pymavlink link on UDP or TCP, or an in-memory one.

It sends heartbeats, runs the vehicle side of the mission protocol for missions, geofences and
rally points (with the refusals a real autopilot gives), and flies a simple kinematic flight of
the mission.

It runs in a background thread (:meth:`SimVehicle.start` / :meth:`SimVehicle.stop`) for tests,
or in the foreground (:meth:`SimVehicle.run`) for ``uav-planner sim``; on an in-memory link
(:meth:`SimVehicle.in_memory`) it runs a step whenever the ground station waits, in fake time.
This module holds its configuration and the link loop (receive, fault injection, timers,
heartbeat, dispatch); the vehicle side of the protocol is :mod:`.protocol`, the kinematic flight
:mod:`.kinematics`.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any

import numpy as np

from ..autopilots import Storage
from ..geometry.frames import LOCAL_MAP_ORIGIN, LocalFrame
from ..mavlink.peers import PeerTable, bound_udp_peers
from ..mavlink.transport import FakeClock, MemoryLink, PymavlinkLink, WireLink, memory_pair
from ..mavlink.wire import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    enable_signing,
    mavlink,
    open_link,
)
from ..mission import DEFAULT_FLAVOUR, Flavour, MissionItem
from ..vocabulary import MissionType
from .camera import Photo, SimCamera
from .faults import Faults, FaultyQueue
from .personalities import Personality, PX4Params, personality
from .protocol import ProtocolHandlers

log = logging.getLogger(__name__)

_MAX_MESSAGES_PER_TICK = 2000
"""Messages read per turn of the loop, so that a flood cannot starve the heartbeat and timers."""


@dataclass(frozen=True)
class SimConfig:
    """How the simulated vehicle behaves.

    Attributes
    ----------
    flavour
        The personality (:mod:`uav_planner.sim.personalities`): ArduPilot (HEARTBEAT.autopilot
        3; mission item 0 is home, frames and parameters stored as ArduPilot stores them, mission
        and rally items stored as they arrive, fence validation, "Auto: Missing Takeoff Cmd") or
        PX4 (12; no home item, uploads taken only once whole, mission feasibility checks).
    system_id, component_id
        The vehicle's MAVLink ids.
    home
        ``(lat, lon, amsl)``: degrees, degrees, metres.
    capacity
        Most items held per mission type ``(mission, fence, rally)``; more is refused with
        MAV_MISSION_NO_SPACE. None: the personality's SITL storage
        (:data:`~uav_planner.autopilots.ARDUPILOT_SITL`, :data:`~uav_planner.autopilots.PX4_SITL`).
    speed_m_s, climb_m_s
        Flight speed along legs and vertical speed, metres per simulated second.
    acceptance_radius_m
        The vehicle's own waypoint acceptance radius, metres (PX4's NAV_ACC_RAD, ArduPilot's
        WPNAV_RADIUS; both 2 m by default): within it of a WAYPOINT it turns for the next one,
        cutting the corner as a real autopilot does. A PX4 vehicle takes a WAYPOINT's param2
        instead when it is positive; ArduCopter ignores param2. A WAYPOINT with a hold time
        (param1 > 0) is flown to exactly.
    time_scale
        Simulated seconds per wall-clock second (e.g. 50 to fly a 2 km route in a second or two).
    position_rate_hz
        GLOBAL_POSITION_INT messages per wall-clock second while flying.
    faults
        Link faults (loss each way, duplicates, delay, reordering).
    seed
        Seed of the fault generator.
    signing_key
        32-byte MAVLink 2 key: when set, everything sent is signed and unsigned or badly signed
        commands are refused.
    force_nack
        ``(MAV_MISSION_RESULT, seq)``: refuse item ``seq`` of every upload with that result
        (``seq`` = -1 refuses the MISSION_COUNT), for tests of the client's error reports.
    legacy_requests
        Ask for upload items with the deprecated MISSION_REQUEST instead of MISSION_REQUEST_INT
        (None: as the personality does; ArduPilot does, PX4 does not).
    accept_float_items
        Take float MISSION_ITEM uploads; real vehicles ignore them, and so does this one by default.
    answer_float_requests
        Answer the deprecated MISSION_REQUEST with a float MISSION_ITEM (off: only
        MISSION_REQUEST_INT is answered).
    upload_timeout_s
        An upload with no new item for this long (wall seconds) is abandoned, as the
        personality does (ArduPilot then holds what came; PX4 its old items). None: the
        personality's (ArduPilot 8 s, PX4 5 s).
    max_peers
        Most ground-station addresses a ``udpin`` vehicle answers at once (the most recently
        heard; each is forgotten after 5 s of silence).
    max_sessions
        Most uploads in progress at once, one per ground station ``(system, component)``; a
        MISSION_COUNT beyond them is answered with MAV_MISSION_DENIED (busy), as ArduPilot
        answers a second upload.
    px4
        The parameters PX4's mission checks read (``MIS_DIST_1WP`` …).
    """

    flavour: Flavour = DEFAULT_FLAVOUR
    system_id: int = 1
    component_id: int = mavlink.MAV_COMP_ID_AUTOPILOT1
    home: tuple[float, float, float] = LOCAL_MAP_ORIGIN
    capacity: tuple[int, int, int] | None = None
    speed_m_s: float = 10.0
    climb_m_s: float = 3.0
    acceptance_radius_m: float = 2.0
    time_scale: float = 1.0
    position_rate_hz: float = 10.0
    faults: Faults = field(default_factory=Faults)
    seed: int = 0
    signing_key: bytes | None = None
    force_nack: tuple[int, int] | None = None
    legacy_requests: bool | None = None
    accept_float_items: bool = False
    answer_float_requests: bool = False
    upload_timeout_s: float | None = None
    max_peers: int = 64
    max_sessions: int = 32
    px4: PX4Params = field(default_factory=PX4Params)

    def __post_init__(self) -> None:
        for name in (
            "speed_m_s",
            "climb_m_s",
            "time_scale",
            "position_rate_hz",
            "upload_timeout_s",
        ):
            v = getattr(self, name)
            if v is None and name == "upload_timeout_s":
                continue
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be a positive number, got {v}")
        if not (self.acceptance_radius_m >= 0 and math.isfinite(self.acceptance_radius_m)):
            raise ValueError(f"acceptance_radius_m must be ≥ 0, got {self.acceptance_radius_m}")
        for name in ("max_peers", "max_sessions"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError("signing_key must be 32 bytes")


@dataclass(frozen=True)
class SimStats:
    """Counters of a simulated vehicle's link.

    Attributes
    ----------
    received
        Messages accepted from the ground station (after loss).
    rejected_signature
        Packets refused for a bad or missing signature.
    dropped_in, dropped_out
        Packets lost by fault injection, each way.
    duplicated
        Packets delivered twice.
    uploads
        Uploads completed, all mission types.
    peers
        Ground-station addresses answered now (``udpin`` links; 0 for others).
    ignored
        Messages ignored because a field could not be used (NaN, out of range).
    """

    received: int
    rejected_signature: int
    dropped_in: int
    dropped_out: int
    duplicated: int
    uploads: int
    peers: int
    ignored: int


class _Outbox:
    """Stands in for the link as pymavlink's write target.

    Sent packets then go through the fault queue.
    """

    def __init__(self, vehicle: SimVehicle) -> None:
        self._vehicle = vehicle

    def write(self, buf: bytes) -> None:
        self._vehicle._send_raw(bytes(buf))


class SimVehicle(ProtocolHandlers):
    """A simulated autopilot on a MAVLink link.

    Parameters
    ----------
    listen
        pymavlink connection string for the vehicle's side: ``udpin:127.0.0.1:0`` or
        ``tcpin:127.0.0.1:0`` (port 0: a free port; see :attr:`client_url`), or ``udpout:HOST:PORT``
        towards a ground station that listens; or a link already open (the vehicle's end of a
        :func:`~uav_planner.mavlink.transport.memory_pair`: see :meth:`in_memory`).
    config
        Behaviour, faults, signing.
    rules
        The personality to use instead of ``config.flavour``'s (a test's own, such as one that
        stores items wrongly, to check that a verification catches it).

    Raises
    ------
    MavlinkError
        ``CONNECTION_FAILED`` if the address cannot be opened.
    ValueError
        ``config.signing_key`` on a link that is not a pymavlink connection.
    """

    def __init__(
        self,
        listen: str | WireLink = "udpin:127.0.0.1:0",
        config: SimConfig | None = None,
        *,
        rules: Personality | None = None,
    ) -> None:
        self.config = cfg = config or SimConfig()
        self._peers = PeerTable(cfg.max_peers)
        self._connection: Any = None
        """The pymavlink connection, when the vehicle opened one."""
        self._link = self._open(listen)
        self.listen = listen if isinstance(listen, str) else "memory"
        self._clock = self._link.clock
        rng = np.random.default_rng(cfg.seed)
        self._in: FaultyQueue[Any] = FaultyQueue(cfg.faults, cfg.faults.drop_in, rng)
        self._out: FaultyQueue[bytes] = FaultyQueue(cfg.faults, cfg.faults.drop_out, rng)
        self._link.mav.file = _Outbox(self)
        self._frame = LocalFrame(cfg.home[0], cfg.home[1], cfg.home[2])
        storage = None if cfg.capacity is None else Storage(*cfg.capacity)
        self._rules = rules or personality(cfg.flavour, cfg.home, storage, px4=cfg.px4)
        """How this vehicle stores, refuses and answers items (its autopilot's way)."""
        self._upload_timeout_s = cfg.upload_timeout_s or self._rules.upload_timeout_s
        self._stored: dict[int, list[MissionItem]] = {
            MissionType.MISSION: [],
            MissionType.FENCE: [],
            MissionType.RALLY: [],
        }
        self._sessions = {}
        """Uploads in progress, by ground station ``(system, component)``."""
        self._last_done: OrderedDict[tuple[int, int], tuple[int, int]] = OrderedDict()
        """``(mission type, count)`` of each ground station's last finished upload (a few)."""
        self._gcs = (GCS_SYSTEM_ID, GCS_COMPONENT_ID)
        self._received = 0
        self._rejected = 0
        self._uploads = 0
        self._ignored = 0
        self.silent = False
        """When True the vehicle neither answers nor sends anything (a lost link)."""
        self.armed = False
        self._current = 0
        self._legs = []
        self._next_seq = 0
        self._ended = True
        self._jumps_run = {}
        self._flying = False
        self._pos = np.zeros(3)
        self._here = self._pos
        self._t0 = self._clock()
        self._next_beat = 0.0
        self._next_position = 0.0
        self._next_current = 0.0
        self._complete = False
        self._last_step = self._t0
        self._camera = SimCamera(self._rules.flavour)
        self._flown_s = 0.0
        self._heading_deg = 0.0
        self._photos_told = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _open(self, listen: str | WireLink) -> WireLink:
        """The vehicle's link: ``listen`` opened (with its peer table and signing), or as it is."""
        cfg = self.config
        if not isinstance(listen, str):
            if cfg.signing_key is not None:
                raise ValueError("signing needs a pymavlink connection, not an in-memory link")
            return listen
        self._connection = open_link(
            listen, source_system=cfg.system_id, source_component=cfg.component_id
        )
        bound_udp_peers(self._connection, self._peers)
        if cfg.signing_key is not None:
            enable_signing(self._connection, cfg.signing_key, refuse_before_now=True)
        return PymavlinkLink(self._connection)

    @classmethod
    def in_memory(
        cls,
        config: SimConfig | None = None,
        *,
        rules: Personality | None = None,
        clock: FakeClock | None = None,
    ) -> tuple[SimVehicle, MemoryLink]:
        """A vehicle on an in-memory link, and the ground station's end of that link.

        No socket, no thread, no sleep: the vehicle takes a :meth:`step` whenever the ground
        station's end waits for a message (its ``idle`` hook), and time is ``clock``, which
        only those waits move on. Give the end to
        :func:`~uav_planner.mavlink.discovery.connect_link`.

        Parameters
        ----------
        config, rules
            As the constructor (no signing key).
        clock
            The link's clock (default: a new :class:`~uav_planner.mavlink.transport.FakeClock`).

        Returns
        -------
        tuple of SimVehicle and MemoryLink
            The vehicle (not started) and the ground station's end, which sends as 255/190.
        """
        cfg = config or SimConfig()
        gcs, own = memory_pair(
            (GCS_SYSTEM_ID, GCS_COMPONENT_ID), (cfg.system_id, cfg.component_id), clock
        )
        vehicle = cls(own, cfg, rules=rules)
        gcs.idle = vehicle.step
        return vehicle, gcs

    # -- life cycle ------------------------------------------------------------------------

    @property
    def client_url(self) -> str:
        """The connection string a ground station uses to reach this vehicle."""
        kind, _, rest = self.listen.partition(":")
        host = rest.rsplit(":", 1)[0]
        if kind == "udpin":
            return f"udpout:{host}:{self._connection.port.getsockname()[1]}"
        if kind == "tcpin":
            return f"tcp:{host}:{self._connection.listen.getsockname()[1]}"
        if kind == "udpout":
            return f"udpin:{rest}"
        return self.listen

    def start(self) -> SimVehicle:
        """Run the vehicle in a background (daemon) thread; returns ``self``."""
        if self._thread is not None:
            raise RuntimeError("the simulated vehicle is already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self.run, name="sim-vehicle", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the background thread (waiting at most ``timeout_s`` seconds) and close the link."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                log.warning("simulated vehicle thread did not stop within %g s", timeout_s)
            self._thread = None
        self._link.close()

    def __enter__(self) -> SimVehicle:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def run(self, duration_s: float | None = None) -> None:
        """Serve the link until :meth:`stop` (or for ``duration_s`` wall seconds)."""
        end = None if duration_s is None else self._clock() + duration_s
        while not self._stop.is_set() and (end is None or self._clock() < end):
            self._tick(0.005)

    def step(self) -> None:
        """Take what has arrived, answer it and run the timers once, without waiting."""
        self._tick(0.0)

    # -- state seen from tests -------------------------------------------------------------

    def items(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
        """The items the vehicle holds for ``mission_type``."""
        return list(self._stored[mission_type])

    def photos(self) -> tuple[Photo, ...]:
        """The photos the camera took so far, in order (see :mod:`.camera`)."""
        out = []
        for k, shot in enumerate(list(self._camera.shots)):
            lat, lon = self._frame.to_geo(shot.at[:2])
            out.append(
                Photo(k, shot.time_s, float(lat), float(lon), float(shot.at[2]), shot.heading_deg)
            )
        return tuple(out)

    def stats(self) -> SimStats:
        """Link counters so far."""
        return SimStats(
            received=self._received,
            rejected_signature=self._rejected,
            dropped_in=self._in.dropped,
            dropped_out=self._out.dropped,
            duplicated=self._in.duplicated + self._out.duplicated,
            uploads=self._uploads,
            peers=len(self._peers),
            ignored=self._ignored,
        )

    # -- the loop --------------------------------------------------------------------------

    def _tick(self, wait_s: float) -> None:
        """One turn of the loop: wait up to ``wait_s`` seconds for a message, then serve."""
        link = self._link
        msg = link.recv(None, wait_s)
        now = self._clock()
        for _ in range(_MAX_MESSAGES_PER_TICK):
            if msg is None:
                break
            self._arrive(msg, now)
            msg = link.recv(None, 0.0)
        else:
            if msg is not None:
                self._arrive(msg, now)
        for m in self._in.due(now):
            if not self.silent:
                self._handle(m, now)
        self._timers(now)
        for buf in self._out.due(self._clock()):
            link.write(buf)

    def _arrive(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            if "signature" in str(getattr(msg, "reason", "")):
                self._rejected += 1
            return
        if msg.get_srcSystem() == self.config.system_id:
            return
        self._in.put(msg, now)

    def _send_raw(self, buf: bytes) -> None:
        if not self.silent:
            self._out.put(buf, self._clock())

    def _timers(self, now: float) -> None:
        cfg = self.config
        if now >= self._next_beat:
            self._next_beat = now + 1.0
            self._heartbeat()
        if self._flying:
            self._fly(now)
        self._last_step = now
        if now >= self._next_position:
            self._next_position = now + (1.0 / cfg.position_rate_hz if self._flying else 1.0)
            self._send_position()
        if now >= self._next_current:
            self._next_current = now + 1.0
            self._send_current()
        for gcs, up in list(self._sessions.items()):
            if now - up.last_activity > self._upload_timeout_s:
                log.info("abandoning an unfinished upload of %d items from %s", up.count, gcs)
                del self._sessions[gcs]
                self._answer(self._rules.abandoned(up.mission_type), up.mission_type, gcs)

    def _heartbeat(self) -> None:
        mode = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if self._flying:
            mode |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        state = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
        self._link.mav.heartbeat_send(
            mavlink.MAV_TYPE_QUADROTOR, self.config.flavour.autopilot, mode, 0, state
        )

    # -- messages --------------------------------------------------------------------------

    def _handle(self, msg: Any, now: float) -> None:
        self._received += 1
        self._gcs = (msg.get_srcSystem(), msg.get_srcComponent())
        if getattr(msg, "target_system", self.config.system_id) not in (0, self.config.system_id):
            return
        handler = getattr(self, f"_on_{msg.get_type().lower()}", None)
        if handler is None:
            return
        try:
            handler(msg, now)
        except (ValueError, OverflowError, TypeError, struct.error) as e:
            # The handlers check what they convert; this is the last line, so that no message
            # content can stop the vehicle.
            self._ignored += 1
            log.warning("ignored a %s the vehicle could not use: %s", msg.get_type(), e)
