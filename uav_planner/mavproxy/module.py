"""The ``uavplan`` MAVProxy module: plan, upload and replan routes from the MAVProxy console.

A thin adapter: the fence comes from MAVProxy's own ``fence`` module (as the vehicle reports it),
routes go out through MAVProxy's own ``wp`` module (so ``wp list``, the map and the vehicle agree),
and the planning is :class:`~uav_planner.planning.replan.Replanner`, run in a worker thread
(:mod:`.worker`) so that MAVProxy's main loop never waits for it. Every failure is one line in
the console.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from MAVProxy.modules.lib import mp_module
from pymavlink import mavutil

from ..errors import MavlinkError, MavlinkResult, UavPlannerError
from ..geometry.safety import check_items, fence_zones
from ..geometry.zones import check_zone
from ..io.checks import MAX_PATH_CHARS, printable
from ..mavlink.readback import verify_readback
from ..mavlink.upload import held_after_failure
from ..mavlink.wire import item_from_msg, mission_result, result_name
from ..mission import (
    DEFAULT_FLAVOUR,
    FinalAction,
    Flavour,
    GeoCircle,
    GeoZone,
    LatLon,
    Mission,
    MissionItem,
    deg_e7,
)
from ..options import POSITIVE, latlon
from ..planning.replan import NoRoute, Replan
from ..vocabulary import Command, Frame, MissionType
from .options import PlanSettings
from .worker import Done, Fix, Job, Worker

UPLOAD_TIMEOUT_S = 10.0
"""Longest wait for each step of an upload (count to ACK, current item, read-back), seconds;
MAVProxy's ``wp`` module itself gives up after 10 s without a request."""

EXPECTED_LATENCY_S = 0.3
"""Seconds from a zone change to a verified upload assumed before any has been measured."""

REPLAN_TIMEOUT_S = 10.0
"""Seconds past the planner's time budget after which an in-flight replan counts as failed
(the vehicle is told the safe action)."""

AIRBORNE_M = 1.0
"""Height above home from which the vehicle counts as flying, metres."""

_USAGE = (
    "usage: uavplan <set KEY VALUE|show|goal LAT LON|goal click|plan|upload|"
    "zone add circle LAT LON RADIUS_M [--to-fence]|zone add polygon LAT,LON LAT,LON ... "
    "[--to-fence]|zone list|zone remove ID|replan on|off|now|status>"
)


def _signature(loader: Any) -> tuple[tuple[int, int, int, int, float], ...]:
    """What a MAVProxy item loader holds, as comparable values (command, frame, x, y, param1)."""
    items = [item_from_msg(loader.wp(i)) for i in range(loader.count())]
    return tuple((it.command, it.frame, it.x, it.y, it.param1) for it in items)


@dataclass
class _Upload:
    """A route on its way to the vehicle through the ``wp`` module."""

    items: list[MissionItem]
    current: int | None
    changed_at: float
    plan_s: float | None
    """Planning time of an in-flight replan (``None``: a ``uavplan upload``)."""
    phase: str = "ack"
    deadline: float = 0.0
    asked: int | None = None
    """The highest item the vehicle has asked for: the items before it are stored."""


class UavPlanModule(mp_module.MPModule):
    """``uavplan``: route planning around the geofence and zones, and in-flight replanning.

    Parameters
    ----------
    mpstate
        MAVProxy's state object.
    """

    def __init__(self, mpstate: Any) -> None:
        super().__init__(mpstate, "uavplan", "uav-planner route planning", public=True)
        self.plan_settings = PlanSettings()
        self.goal: LatLon | None = None
        self.zones: dict[int, GeoZone] = {}
        self._next_zone = 1
        self.replanning = False
        self.route: Replan | None = None
        self._ours: tuple[object, ...] | None = None
        """Signature of the last mission we uploaded and verified (what the vehicle flies)."""
        self._upload: _Upload | None = None
        self._fixes: deque[Fix] = deque(maxlen=64)
        self._rel_alt = 0.0
        self._current_seq: int | None = None
        self._home: tuple[float, float, float] | None = None
        self._landed_fix = False
        """Whether :attr:`_home` comes from a position on the ground (not HOME_POSITION)."""
        self._flavour = DEFAULT_FLAVOUR  # until the vehicle's heartbeat says
        self._fence_seen: tuple[object, ...] | None = None
        self._fence_fetch_at: float | None = None
        self._fence_items: list[MissionItem] = []
        self._waiting_change: float | None = None
        self._replanning_since: float | None = None
        """``time.monotonic()`` when the in-flight replan in hand was asked for."""
        self.latencies: list[float] = []
        """Seconds from each zone change to its verified upload, in order."""
        self._worker = Worker()
        self.add_command(
            "uavplan",
            self.cmd_uavplan,
            "uav-planner: plan, upload and replan routes around zones",
            ["<set|show|goal|plan|upload|zone|replan|status>"],
        )

    # --- MAVProxy hooks ---------------------------------------------------------------------

    def unload(self) -> None:
        """Stop the worker thread and remove the command."""
        self._worker.stop()
        self.remove_command("uavplan")

    def cmd_uavplan(self, args: Sequence[str]) -> None:
        """Run one ``uavplan`` command; every failure is one console line."""
        commands: dict[str, Callable[[Sequence[str]], None]] = {
            "set": self._cmd_set,
            "show": lambda a: self._say(self.plan_settings.show()),
            "goal": self._cmd_goal,
            "plan": lambda a: self._submit(upload=False),
            "upload": self._cmd_upload,
            "zone": self._cmd_zone,
            "replan": self._cmd_replan,
            "status": lambda a: self._say(self._status()),
        }
        if not args or args[0] not in commands:
            self._say(_USAGE)
            return
        self._guard(lambda: commands[args[0]](list(args[1:])))

    def mavlink_packet(self, m: Any) -> None:
        """Track position, home, flavour, fence downloads and the upload in progress."""
        self._guard(lambda: self._packet(m))

    def idle_task(self) -> None:
        """Apply finished plans, advance the upload, watch the fence for changes."""
        self._guard(self._idle)

    def _guard(self, fn: Callable[[], None]) -> None:
        try:
            fn()
        except (UavPlannerError, ValueError) as e:
            self._say(f"error: {e}")
        except Exception as e:  # a module must not take MAVProxy's loop down: one line instead
            self._say(f"error: {type(e).__name__}: {e}")

    def _say(self, text: str) -> None:
        # Escaped: a message may quote what was typed or what the vehicle sent.
        print(f"uavplan: {printable(text, MAX_PATH_CHARS)}", flush=True)

    # --- commands ---------------------------------------------------------------------------

    def _cmd_set(self, args: Sequence[str]) -> None:
        if len(args) != 2:
            self._say(f"usage: uavplan set KEY VALUE (keys: {', '.join(PlanSettings.names())})")
            return
        self.plan_settings = self.plan_settings.set(args[0], args[1])
        self._say(self.plan_settings.show())

    def _cmd_goal(self, args: Sequence[str]) -> None:
        if list(args) == ["click"]:
            click = self.mpstate.click_location
            if click is None:
                self._say("error: no map click yet (click on the map, then `uavplan goal click`)")
                return
            args = [str(click[0]), str(click[1])]
        if len(args) != 2:
            self._say("usage: uavplan goal LAT LON | uavplan goal click")
            return
        self.goal = _latlon(args[0], args[1])
        self._say(f"goal {self.goal[0]:.7f}, {self.goal[1]:.7f}")

    def _cmd_upload(self, args: Sequence[str]) -> None:
        if self.route is None:
            self._say("error: no route yet (`uavplan plan` first)")
            return
        self._start_upload(self.route, time.monotonic(), None)

    def _cmd_replan(self, args: Sequence[str]) -> None:
        if list(args) in (["on"], ["off"]):
            self.replanning = args[0] == "on"
            self._say(f"replanning {args[0]}")
        elif list(args) == ["now"]:
            self._changed(force=True)
        else:
            self._say("usage: uavplan replan on|off|now")

    def _cmd_zone(self, args: Sequence[str]) -> None:
        words = list(args)
        to_fence = "--to-fence" in words
        words = [w for w in words if w != "--to-fence"]
        if words[:2] == ["add", "circle"] and len(words) == 5:
            center = _latlon(words[2], words[3])
            self._add_zone(GeoCircle(center, _positive("radius", words[4])), to_fence)
        elif words[:2] == ["add", "polygon"] and len(words) >= 5:
            ring = tuple(
                _latlon(*w.split(",", 1)) if "," in w else _latlon(w, "") for w in words[2:]
            )
            self._add_zone(ring, to_fence)
        elif words == ["list"]:
            for zid, zone in sorted(self.zones.items()):
                self._say(f"zone {zid}: {_describe(zone)}")
            if not self.zones:
                self._say("no zones (the fence's zones are listed by `fence list`)")
        elif len(words) == 2 and words[0] == "remove":
            zid = int(words[1]) if words[1].isdigit() else -1
            if self.zones.pop(zid, None) is None:
                known = ", ".join(map(str, sorted(self.zones))) or "none"
                self._say(f"error: no zone {words[1]} (known: {known})")
                return
            self._say(f"removed zone {zid}")
            self._changed()
        else:
            self._say(
                "usage: uavplan zone add circle LAT LON RADIUS_M | zone add polygon LAT,LON "
                "LAT,LON LAT,LON ... [--to-fence] | zone list | zone remove ID"
            )

    def _add_zone(self, zone: GeoZone, to_fence: bool) -> None:
        check_zone(zone)  # refused here, in one line, rather than failing every replan after
        if to_fence:
            self._send_to_fence(zone)
            return
        zid = self._next_zone
        self._next_zone += 1
        self.zones[zid] = zone
        self._say(f"zone {zid}: {_describe(zone)}")
        self._changed()

    def _send_to_fence(self, zone: GeoZone) -> None:
        """Append ``zone`` to the vehicle's fence as an exclusion zone, through the fence module."""
        fence = self.module("fence")
        if fence is None:
            self._say("error: the fence module is not loaded (`module load fence`)")
            return
        if isinstance(zone, GeoCircle):
            rows = [(Command.NAV_FENCE_CIRCLE_EXCLUSION, zone.center, zone.radius_m)]
        else:
            cmd = Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
            rows = [(cmd, v, float(len(zone))) for v in zone]
        for command, (lat, lon), p1 in rows:
            item = MissionItem(
                command,
                Frame.GLOBAL,
                deg_e7(lat),
                deg_e7(lon),
                param1=p1,
                mission_type=MissionType.FENCE,
            )
            fence.wploader.add(_message(item, self))
        fence.wploader.expected_count = fence.wploader.count()
        fence.send_all_items()
        self._say(f"sent {_describe(zone)} to the vehicle's fence as an exclusion zone")

    # --- planning ---------------------------------------------------------------------------

    def _changed(self, *, force: bool = False) -> None:
        """The zones changed: replan and upload if the vehicle flies our mission, else say so."""
        now = time.monotonic()
        if not (force or self.replanning):
            return
        if self._flying_ours():
            self._submit(upload=True, changed_at=now)
        elif force:
            self._submit(upload=False, changed_at=now)

    def _flying_ours(self) -> bool:
        """Whether the vehicle flies (or, armed, is taking off on) the mission we uploaded."""
        wp = self.module("wp")
        return (
            self._ours is not None
            and (
                self._rel_alt > AIRBORNE_M
                or (self.master is not None and bool(self.master.motors_armed()))
            )
            and wp is not None
            and _signature(wp.wploader) == self._ours
        )

    def _submit(self, *, upload: bool, changed_at: float | None = None) -> None:
        if self.goal is None:
            self._say("error: no goal (`uavplan goal LAT LON`)")
            return
        if not self._fixes or self._home is None:
            self._say("error: no position from the vehicle yet")
            return
        if upload and (self._worker.busy or self._upload is not None):
            # One replan at a time: this change is planned as soon as the one in hand is done.
            self._waiting_change = self._waiting_change or changed_at
            return
        if upload and self._rel_alt > AIRBORNE_M:
            self._replanning_since = time.monotonic()
        self._worker.submit(
            Job(
                mission=self._mission(self.goal),
                zones=dict(self.zones),
                fixes=tuple(self._fixes),
                airborne=self._rel_alt > AIRBORNE_M,
                current_seq=self._current_seq,
                latency_s=statistics.median(self.latencies[-5:] or [EXPECTED_LATENCY_S]),
                flavour=self._flavour,
                settings=self.plan_settings,
                changed_at=time.monotonic() if changed_at is None else changed_at,
                upload=upload,
            )
        )

    def _mission(self, goal: LatLon) -> Mission:
        """The fence's zones as the vehicle reported them, home and goal, as a mission."""
        inside, outside, inside_c, outside_c = fence_zones(self._fence_items)
        assert self._home is not None
        lat, lon, amsl = self._home
        s = self.plan_settings
        return Mission(
            name="mavproxy",
            home=(lat, lon),
            goal=goal,
            altitude_m=s.altitude,
            clearance_m=s.clearance,
            fence=tuple(inside),
            no_fly=tuple(outside),
            fence_circles=tuple(inside_c),
            no_fly_circles=tuple(outside_c),
            home_amsl_m=amsl,
        )

    def _apply(self, done: Done) -> None:
        job, outcome = done.job, done.outcome
        if job.upload:
            self._replanning_since = None
        for zid, why in sorted(done.refused.items()):
            if self.zones.pop(zid, None) is not None:
                self._say(f"error: zone {zid} refused and removed: {why}")
        if done.error:
            self._fall_back(f"error: {done.error}", job, job.settings.fallback_action)
        elif isinstance(outcome, NoRoute):
            self._fall_back(f"no route: {outcome.reason}", job, outcome.action)
        elif isinstance(outcome, Replan):
            self.route = outcome
            self._say(_summary(outcome, job))
            self._draw(outcome)
            if job.upload:
                try:
                    self._start_upload(outcome, job.changed_at, outcome.seconds)
                except UavPlannerError as e:
                    self._fall_back(f"error: {e}", job, job.settings.fallback_action)

    def _fall_back(self, why: str, job: Job, action: FinalAction) -> None:
        """Say ``why`` the replan failed; in flight, first tell the vehicle to loiter or return.

        Whatever failed (no route, an error, a refused upload, a timeout), a vehicle flying our
        mission would otherwise fly on into what the replan was to avoid.
        """
        if not (job.upload and job.airborne):
            self._say(why)
            return
        self._safe_action(action)
        self._say(f"{why}; told the vehicle to {action.value}")

    def _safe_action(self, action: FinalAction) -> None:
        if action is FinalAction.RTL:
            self.master.set_mode_rtl()
        else:
            self.master.set_mode_loiter()

    def _draw(self, route: Replan) -> None:
        """Draw the route on MAVProxy's map, when the map module is loaded."""
        map_module = self.module("map")
        if map_module is None:
            return
        # The map's shapes (mp_slipmap itself pulls in wx, which the map module has anyway).
        from MAVProxy.modules.mavproxy_map import mp_slipmap_util

        points = [(float(a), float(b)) for a, b in route.result.workspace.frame.to_geo(route.path)]
        map_module.map.add_object(
            mp_slipmap_util.SlipPolygon(
                "uavplan route", points, layer="uavplan", linewidth=2, colour=(0, 255, 255)
            )
        )

    # --- upload through the wp module -------------------------------------------------------

    def _start_upload(self, route: Replan, changed_at: float, plan_s: float | None) -> None:
        """Send ``route``'s items through the ``wp`` module, once they pass the item check.

        Raises
        ------
        UavPlannerError
            The ``wp`` module is not loaded or busy with an upload, or a leg of the items leaves
            the fence or enters a zone (:func:`~uav_planner.geometry.safety.check_items`):
            nothing is sent.
        """
        wp = self.module("wp")
        if wp is None:
            raise UavPlannerError("the wp module is not loaded (`module load wp`)")
        if self._upload is not None:
            raise UavPlannerError(f"an upload is in progress ({self._upload.phase})")
        airborne = self._rel_alt > AIRBORNE_M
        # The items as they leave, against the fence and zones as the module holds them now.
        check_items(
            route.items,
            self._fence_items,
            zones=list(self.zones.values()),
            clearance_m=self.plan_settings.clearance,
            current=route.current if airborne else 0,
        )
        loader = wp.wploader
        loader.clear()
        loader.target_system, loader.target_component = self.target_system, self.target_component
        for item in route.items:
            loader.add(_message(item, self))
        loader.expected_count = loader.count()
        self._upload = _Upload(
            list(route.items),
            route.current if airborne else None,
            changed_at,
            plan_s,
            deadline=time.monotonic() + UPLOAD_TIMEOUT_S,
        )
        wp.send_all_waypoints()

    def _upload_packet(self, m: Any, up: _Upload) -> None:
        kind = m.get_type()
        if (
            up.phase == "ack"
            and kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT")
            and m.mission_type == MissionType.MISSION
        ):
            up.asked = max(up.asked or 0, int(m.seq))
        if up.phase == "ack" and kind == "MISSION_ACK" and m.mission_type == MissionType.MISSION:
            if m.type == mavutil.mavlink.MAV_MISSION_INVALID_SEQUENCE:
                # ArduPilot's answer to an item it did not ask for (a duplicate): it goes on
                # receiving, so this is not the upload's end (MissionItemProtocol.cpp).
                return
            if m.type != mavutil.mavlink.MAV_MISSION_ACCEPTED:
                why = f"the vehicle refused the mission: {result_name(m.type)}"
                self._upload_failed(why, mission_result(m.type))
            elif up.current is not None:
                self.module("wp").cmd_set([str(up.current)])
                self._next_phase(up, "current")
            else:
                self._read_back(up)
        elif up.phase == "current" and kind == "COMMAND_ACK":
            if m.command != Command.DO_SET_MISSION_CURRENT:
                return
            if m.result != mavutil.mavlink.MAV_RESULT_ACCEPTED:
                self._upload_failed(f"the vehicle refused current item {up.current}")
            else:
                self._read_back(up)

    def _next_phase(self, up: _Upload, phase: str) -> None:
        up.phase = phase
        up.deadline = time.monotonic() + UPLOAD_TIMEOUT_S

    def _read_back(self, up: _Upload) -> None:
        self._next_phase(up, "read")
        self.module("wp").fetch()

    def _upload_idle(self, up: _Upload) -> None:
        if time.monotonic() > up.deadline:
            why = f"timed out after {UPLOAD_TIMEOUT_S:g} s waiting for {up.phase}"
            self._upload_failed(why, MavlinkResult.TIMEOUT if up.phase == "ack" else None)
            return
        loader = self.module("wp").wploader
        if up.phase != "read" or self.module("wp").wp_op is not None:
            return
        if loader.count() != loader.expected_count:
            return
        got = [item_from_msg(loader.wp(i)) for i in range(loader.count())]
        try:
            verify_readback(up.items, got, "uavplan upload", self._flavour)
        except MavlinkError as e:
            self._upload_failed(str(e))
            return
        self._upload = None
        self._ours = _signature(loader)
        latency = time.monotonic() - up.changed_at
        current = "" if up.current is None else f", current item {up.current}"
        if up.plan_s is not None:
            self.latencies.append(latency)
            self._say(
                f"replanned and uploaded {len(got)} items{current}, verified by read-back: "
                f"{latency:.3f} s from the zone change (planning {up.plan_s:.3f} s)"
            )
        else:
            self._say(f"uploaded {len(got)} items{current}, verified by read-back")

    def _upload_failed(self, why: str, result: MavlinkResult | None = None) -> None:
        """Say why the upload failed, and what the vehicle's mission now is.

        Where the failure ended the mission transfer (``result``), the line says what the
        vehicle holds: ArduPilot stores items as they arrive, PX4 keeps its previous mission.
        """
        up, self._upload = self._upload, None
        if result is not None and up is not None:
            error = MavlinkError(result, "uavplan upload", why, stored=up.asked)
            held = held_after_failure(MissionType.MISSION, len(up.items), error, self._flavour)
            why = f"{why}; {held}"
        self._say(f"error: upload failed: {why}")

    # --- what the vehicle reports -----------------------------------------------------------

    def _packet(self, m: Any) -> None:
        kind = m.get_type()
        if not self.message_is_from_primary_vehicle(m):
            return
        if kind == "GLOBAL_POSITION_INT":
            self._fixes.append((m.lat / 1e7, m.lon / 1e7, time.monotonic()))
            self._rel_alt = m.relative_alt / 1e3
            if self._rel_alt <= AIRBORNE_M:
                # On the ground the route starts here, and here is where the take-off is.
                self._home = (m.lat / 1e7, m.lon / 1e7, (m.alt - m.relative_alt) / 1e3)
                self._landed_fix = True
        elif kind == "HOME_POSITION" and not self._landed_fix:
            # Loaded in flight: the home the vehicle reports, until it lands.
            self._home = (m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1e3)
        elif kind == "MISSION_CURRENT":
            self._current_seq = int(m.seq)
        elif kind == "HEARTBEAT" and m.type != mavutil.mavlink.MAV_TYPE_GCS:
            self._flavour = Flavour.of_autopilot(m.autopilot)
        if self._upload is not None:
            self._upload_packet(m, self._upload)

    def _idle(self) -> None:
        for done in self._worker.results():
            self._apply(done)
        since = self._replanning_since
        limit = (self.plan_settings.time_budget or 0.0) + REPLAN_TIMEOUT_S
        if since is not None and time.monotonic() - since > limit:
            self._replanning_since = None  # once; a late route is still uploaded when it comes
            action = self.plan_settings.fallback_action
            self._safe_action(action)
            self._say(
                f"error: replanning has taken over {limit:g} s; told the vehicle to {action.value}"
            )
        if self._upload is not None:
            self._upload_idle(self._upload)
        self._watch_fence()
        if self._waiting_change is not None and self._upload is None and not self._worker.busy:
            changed, self._waiting_change = self._waiting_change, None
            if self._flying_ours():
                self._submit(upload=True, changed_at=changed)

    def _watch_fence(self) -> None:
        """Read the fence back from the vehicle whenever the fence module's copy changes.

        The planner then uses the fence as the vehicle reported it (a ``fence load`` holds the
        file's items until the vehicle has them), and a change of it is a change of zones.
        """
        fence = self.module("fence")
        if fence is None or self.master is None:
            return
        loader = fence.wploader
        busy = fence.wp_op is not None or fence.loading_waypoints
        if self._fence_fetch_at is not None:
            # Done when the download is (or an empty fence: its MISSION_COUNT of 0 came).
            empty = loader.expected_count == 0 and loader.last_change > self._fence_fetch_at
            if fence.wp_op is not None and not empty:
                if time.time() - self._fence_fetch_at > UPLOAD_TIMEOUT_S:
                    self._fence_fetch_at = None  # try again on the next change
                return
            if empty:
                fence.wp_op = None
            self._fence_fetch_at = None
            items = [item_from_msg(loader.wp(i)) for i in range(loader.count())]
            self._fence_seen = _signature(loader)
            if items != self._fence_items:
                self._fence_items = items
                self._say(f"fence from the vehicle: {_fence_text(items)}")
                self._changed()
            return
        stale = self._fence_seen is None or _signature(loader) != self._fence_seen
        if stale and not busy and time.time() - loader.last_change > 0.3:
            self._fence_fetch_at = time.time()
            fence.fetch()

    def _status(self) -> str:
        goal = "none" if self.goal is None else f"{self.goal[0]:.7f}, {self.goal[1]:.7f}"
        where = "no position yet"
        if self._fixes:
            lat, lon, _ = self._fixes[-1]
            state = "flying" if self._rel_alt > AIRBORNE_M else "on the ground"
            where = f"{state} at {lat:.7f}, {lon:.7f} ({self._flavour.value})"
        route = "none" if self.route is None else f"{self.route.length_m:.0f} m"
        upload = "idle" if self._upload is None else self._upload.phase
        return (
            f"vehicle {where}; goal {goal}; fence {_fence_text(self._fence_items)}; "
            f"{len(self.zones)} console zones; route {route}; upload {upload}; "
            f"replanning {'on' if self.replanning else 'off'}"
        )


# --- small helpers ----------------------------------------------------------------------------


def _latlon(lat: str, lon: str) -> LatLon:
    try:
        return latlon(f"{lat},{lon}")
    except argparse.ArgumentTypeError as e:  # the CLI's one-line reason
        raise ValueError(str(e)) from None


def _positive(name: str, text: str) -> float:
    try:
        return float(POSITIVE(text))
    except argparse.ArgumentTypeError as e:
        raise ValueError(f"{name}: {e}") from None


def _describe(zone: GeoZone) -> str:
    if isinstance(zone, GeoCircle):
        lat, lon = zone.center
        return f"circle at {lat:.7f}, {lon:.7f} radius {zone.radius_m:g} m"
    return f"polygon of {len(zone)} vertices from {zone[0][0]:.7f}, {zone[0][1]:.7f}"


def _fence_text(items: Sequence[MissionItem]) -> str:
    inside, outside, inside_c, outside_c = fence_zones(items)
    return (
        f"{len(inside)} inclusion and {len(outside)} exclusion polygons, "
        f"{len(inside_c)} inclusion and {len(outside_c)} exclusion circles"
    )


def _summary(route: Replan, job: Job) -> str:
    start = "home" if not job.airborne else "the vehicle"
    leave = "" if route.exit is None else f" (first {route.exit.length_m:.1f} m out of a clearance)"
    return (
        f"route {route.length_m:.1f} m from {start}{leave} to the goal, "
        f"{len(route.result.smoothed_path)} waypoints, {len(route.items)} items "
        f"({job.flavour.value}), {len(job.zones)} console zones + fence, "
        f"planned in {1000 * route.seconds:.0f} ms"
    )


def _message(item: MissionItem, module: Any) -> Any:
    """``item`` as the MISSION_ITEM_INT message MAVProxy's item loaders hold."""
    return mavutil.mavlink.MAVLink_mission_item_int_message(
        module.target_system,
        module.target_component,
        0,
        item.frame,
        item.command,
        0,
        int(item.autocontinue),
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        item.x,
        item.y,
        item.z,
        item.mission_type,
    )
