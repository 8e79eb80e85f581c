"""The planning thread of the MAVProxy module: jobs in, :class:`Done` results out.

MAVProxy runs every module on its main loop, so nothing slow may run there. The module snapshots
what a plan needs into a :class:`Job` and hands it to :class:`Worker`, whose thread plans (the
model and the JIT-compiled code load there, once) and queues a :class:`Done` that the module
applies in its ``idle_task``. The worker keeps one :class:`~uav_planner.planning.replan.Replanner`
for as long as the environment (fence, home, goal, settings) stays the same, and adds and removes
the console's zones on it incrementally.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import MissionError, UavPlannerError
from ..mission import Flavour, GeoZone, LatLon, Mission
from ..planning.planners import Planner, PlannerOptions
from ..planning.replan import NoRoute, Replan, Replanner
from ..planning.smoothing import SmoothingOptions
from .options import PlanSettings

log = logging.getLogger(__name__)

BACKUP = "informed-rrt-star"
"""The recipe tried when a neural planner finds no path (no model, so no inference to wait for)."""

Fix = tuple[float, float, float]
"""``(lat °, lon °, monotonic time s)`` of one position report."""


@dataclass(frozen=True)
class Job:
    """A snapshot of everything one plan needs, taken on MAVProxy's main loop.

    Attributes
    ----------
    mission
        Fence and fence zones as the vehicle reported them, home, goal, altitude, clearance.
    zones
        The console's zones by their ``uavplan zone`` id.
    fixes
        Recent position reports, oldest first; the last is where the vehicle is.
    airborne
        Whether the vehicle is flying (else it plans from home).
    current_seq
        The vehicle's current mission item (MISSION_CURRENT), if known.
    latency_s
        How long the recent replans took from change to verified upload, seconds.
    flavour
        The vehicle's autopilot conventions.
    settings
        ``uavplan set`` values.
    changed_at
        ``time.monotonic()`` of the zone change that asked for the plan (for the latency).
    upload
        Whether the result goes to the vehicle at once (in-flight replanning).
    """

    mission: Mission
    zones: dict[int, GeoZone]
    fixes: tuple[Fix, ...]
    airborne: bool
    current_seq: int | None
    latency_s: float
    flavour: Flavour
    settings: PlanSettings
    changed_at: float
    upload: bool


@dataclass(frozen=True)
class Done:
    """What a job gave: a route, no route, or an error line; and the zones that were refused.

    Attributes
    ----------
    refused
        Console zone id → why the environment refused it (it leaves no free space): planned
        without it, and the module drops it.
    """

    job: Job
    outcome: Replan | NoRoute | None
    error: str = ""
    refused: dict[int, str] = field(default_factory=dict)


class Worker:
    """One daemon thread that plans :class:`Job`s in order; :meth:`results` gives them back."""

    def __init__(self) -> None:
        self._jobs: queue.Queue[Job | None] = queue.Queue()
        self._done: queue.SimpleQueue[Done] = queue.SimpleQueue()
        self._planners: dict[tuple[str, float | None, float], Planner] = {}
        self._replanner: Replanner | None = None
        self._key: tuple[object, ...] = ()
        self._ids: dict[int, int] = {}
        """Console zone id → workspace zone id, for the current replanner."""
        self._refused: dict[int, str] = {}
        """Console zones the job in hand could not add, with why (see :attr:`Done.refused`)."""
        self.busy = False
        self._thread = threading.Thread(target=self._run, name="uavplan-worker", daemon=True)
        self._thread.start()

    def submit(self, job: Job) -> None:
        """Queue ``job``; it runs after the ones before it."""
        self.busy = True
        self._jobs.put(job)

    def results(self) -> list[Done]:
        """The results finished since the last call, in order."""
        out = []
        while True:
            try:
                out.append(self._done.get_nowait())
            except queue.Empty:
                return out

    def stop(self, timeout_s: float = 2.0) -> None:
        """End the thread after the job in hand (waiting at most ``timeout_s``)."""
        self._jobs.put(None)
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            self._refused = {}
            try:
                self._done.put(Done(job, self.plan(job), refused=self._refused))
            except UavPlannerError as e:
                self._done.put(Done(job, None, str(e), self._refused))
            except Exception as e:  # the thread must outlive any failure; the console gets a line
                log.exception("uavplan worker")
                self._done.put(Done(job, None, f"{type(e).__name__}: {e}", self._refused))
            finally:
                self.busy = not self._jobs.empty()

    def plan(self, job: Job) -> Replan | NoRoute:
        """Plan ``job`` (in the calling thread).

        Raises
        ------
        UavPlannerError
            The environment cannot be built (no fence and no zones, no free space), or a zone
            or option is invalid.
        """
        replanner = self._replanner_for(job)
        lat, lon, _ = job.fixes[-1]
        position: LatLon = (lat, lon) if job.airborne else job.mission.home
        return replanner.replan(
            position,
            velocity=_velocity(replanner, job.fixes) if job.airborne else (0.0, 0.0),
            airborne=job.airborne,
            flavour=job.flavour,
            current_seq=job.current_seq,
            latency_s=job.latency_s if job.airborne else 0.0,
        )

    def _replanner_for(self, job: Job) -> Replanner:
        s = job.settings
        key = (job.mission, s)
        if self._replanner is None or key != self._key:
            self._replanner = None  # a failure below leaves none rather than a stale one
            planner = self._planner(s.planner, s.time_budget, s.turn_radius)
            # Without its heatmap in time (inference is slow on a busy machine), a neural
            # planner finds nothing: then one try without a model, on half the budget.
            half = None if s.time_budget is None else s.time_budget / 2
            backup = self._planner(BACKUP, half, s.turn_radius) if planner.model else None
            self._replanner = Replanner(
                job.mission,
                planner,
                style=s.style,
                fallback=s.fallback_action,
                backup=backup,
            )
            self._key, self._ids = key, {}
        r = self._replanner
        for zid in [z for z in self._ids if z not in job.zones]:
            r.remove_zone(self._ids.pop(zid))
        for zid, zone in job.zones.items():
            if zid not in self._ids:
                try:
                    self._ids[zid] = r.add_zone(zone)
                except MissionError as e:  # one zone that leaves no room must not stop them all
                    self._refused[zid] = e.what
        return r

    def _planner(self, name: str, budget_s: float | None, turn_radius_m: float) -> Planner:
        key = (name, budget_s, turn_radius_m)
        if key not in self._planners:
            options = PlannerOptions(
                time_budget_s=budget_s, smoothing=SmoothingOptions(turn_radius_m=turn_radius_m)
            )
            self._planners[key] = Planner(name, options, seed=0)
        return self._planners[key]


def _velocity(replanner: Replanner, fixes: Sequence[Fix]) -> tuple[float, float]:
    """Ground velocity ``(east, north)`` m/s over the last second of fixes (0 if too few)."""
    last = fixes[-1]
    window = [f for f in fixes if last[2] - f[2] <= 1.0]
    first = window[0]
    dt = last[2] - first[2]
    if dt < 0.2:
        return (0.0, 0.0)
    a, b = replanner.workspace.frame.to_local(np.array([first[:2], last[:2]]))
    ve, vn = (b - a) / dt
    return (float(ve), float(vn))
