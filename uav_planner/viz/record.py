"""Rerun recordings (``.rrd``) of a planning run; no viewer needed.

:class:`RerunRecorder` is an engine :class:`~uav_planner.planning.search.Observer`. Entities:

- static: ``world/fence``, ``world/no_fly/raw``, ``world/no_fly/buffered`` (line strips, metres),
  ``world/start``, ``world/goal``, and in grid cells ``grid/obstacles`` (image) and
  ``grid/heatmap`` (the model's P with a colormap, neural planners only);
- on the ``iteration`` timeline: ``world/tree/edges`` (the whole tree, re-logged at intervals that
  grow with its size so that a 10 000-iteration run stays small), ``world/samples/<source>``
  (the samples since the last flush, coloured by source), ``world/informed/ellipse`` and
  ``world/path/best`` when the best cost improves, ``plots/best_cost`` and ``plots/tree_size``
  (one value per iteration);
- at the end: ``world/path/raw``, ``world/path/smoothed``, ``world/mission/waypoints``, and for a
  plan among UAS zones ``world/airspace/applied`` and ``world/airspace/ignored``
  (:meth:`RerunRecorder.log_airspace`);
- for a whole mission (:func:`record_route`), its original and routed legs, and a fixed wing's
  flown track ``world/mission/flown`` (:func:`log_flown`).

Open a recording with ``rerun FILE.rrd``. It is written atomically: to a temporary file beside
the target (:mod:`uav_planner.io.atomic`), renamed into place by :meth:`RerunRecorder.finish`;
:meth:`RerunRecorder.discard`, or leaving a ``with`` block on an exception, writes nothing.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from ..airspace.rules import AirspaceReport
from ..flown import track_name
from ..geometry.frames import LocalFrame
from ..geometry.raster import Raster, obstacle_mask
from ..geometry.workspace import Query, Workspace
from ..io import atomic
from ..planning.result import PlanResult
from ..planning.route_report import MissionRoute
from ..planning.samplers import Ellipse, Source
from ..planning.search import Observer, SearchResult
from ..vehicle import Airframe

if TYPE_CHECKING:
    from .profile import VerticalProfile

SOURCE_STYLE: dict[int, tuple[str, tuple[int, int, int]]] = {
    Source.UNIFORM: ("uniform", (150, 150, 150)),
    Source.INFORMED: ("informed", (200, 60, 200)),
    Source.NEURAL: ("neural", (255, 140, 0)),
    Source.NEURAL_INFORMED: ("neural_informed", (255, 60, 60)),
}
"""Entity name and colour of each sample source."""

MIN_SNAPSHOT_EVERY = 50
"""The tree is re-logged at least this many iterations apart (more once it is large)."""


def _rings(geom: object) -> list[NDArray[np.float64]]:
    out = []
    for poly in getattr(geom, "geoms", [geom]):
        if getattr(poly, "is_empty", True):
            continue
        out.append(np.asarray(poly.exterior.coords))
        out.extend(np.asarray(r.coords) for r in poly.interiors)
    return out


class RerunRecorder(Observer):
    """Writes one planning run to an ``.rrd`` file, atomically.

    The recording goes to a temporary file beside ``path`` until :meth:`finish` renames it into
    place; :meth:`discard` (or an exception inside ``with RerunRecorder(...)``) removes it.

    Parameters
    ----------
    path
        Output file.
    planner
        Planner name (the recording's application id suffix).
    snapshot_every
        Smallest interval between tree snapshots, iterations.
    """

    def __init__(
        self,
        path: str | Path,
        planner: str = "plan",
        snapshot_every: int = MIN_SNAPSHOT_EVERY,
    ) -> None:
        self.path = Path(path)
        self._tmp = atomic.temporary(self.path)
        self.rec = rr.RecordingStream(f"uav-planner-{planner}")
        self.rec.save(str(self._tmp))
        self.snapshot_every = snapshot_every
        self._next_snapshot = snapshot_every
        self._pending: dict[int, list[NDArray[np.float64]]] = {}
        self._nodes: list[NDArray[np.float64]] = []
        self._parents: list[int] = []

    def __enter__(self) -> RerunRecorder:
        """Use as a context manager: leaving the block on an exception writes nothing."""
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Discard the recording if the block raised (a finished one is already in place)."""
        if kind is not None:
            self.discard()

    def on_start(self, ws: Workspace, query: Query) -> None:
        """Log the static layers: fence, zones, start, goal and the obstacle grid."""
        self.ws = ws
        self.query = query
        self._nodes, self._parents = [query.start.copy()], [-1]
        rec = self.rec
        rec.log("world/fence", rr.LineStrips2D(_rings(ws.fence), colors=[(0, 0, 0)]), static=True)
        rec.log(
            "world/no_fly/raw",
            rr.LineStrips2D([r for z in ws.no_fly for r in _rings(z)], colors=[(90, 90, 90)]),
            static=True,
        )
        rec.log(
            "world/no_fly/buffered",
            rr.LineStrips2D(_rings(ws.free), colors=[(200, 0, 0)]),
            static=True,
        )
        rec.log(
            "world/start",
            rr.Points2D([query.start], radii=2.0, colors=[(255, 0, 0)], labels=["start"]),
            static=True,
        )
        rec.log(
            "world/goal",
            rr.Points2D([query.goal], radii=2.0, colors=[(0, 170, 0)], labels=["goal"]),
            static=True,
        )
        raster = Raster.for_workspace(ws)
        occ = obstacle_mask(ws, raster)
        rec.log(
            "grid/obstacles", rr.Image((~occ).astype(np.uint8) * 255, color_model="L"), static=True
        )

    def on_iteration(
        self,
        iteration: int,
        sample: NDArray[np.float64],
        source: int,
        node: int,
        parent: int,
        position: NDArray[np.float64],
    ) -> None:
        """Buffer the sample and the new node; flush a batch every so often."""
        self._pending.setdefault(source, []).append(np.asarray(sample, dtype=np.float64))
        if node >= 0:
            self._nodes.append(np.asarray(position, dtype=np.float64))
            self._parents.append(parent)
        if iteration + 1 >= self._next_snapshot:
            self._flush(iteration)

    def on_rewire(self, iteration: int, node: int, old_parent: int, new_parent: int) -> None:
        """Move ``node`` under ``new_parent`` in the recorded tree."""
        self._parents[node] = new_parent

    def _flush(self, iteration: int) -> None:
        self.rec.set_time("iteration", sequence=iteration)
        nodes = np.asarray(self._nodes)
        parents = np.asarray(self._parents)
        child = np.flatnonzero(parents >= 0)
        edges = np.stack([nodes[parents[child]], nodes[child]], axis=1).astype(np.float32)
        self.rec.log(
            "world/tree/edges", rr.LineStrips2D(edges, radii=0.25, colors=[(70, 130, 180)])
        )
        for source, pts in self._pending.items():
            name, colour = SOURCE_STYLE.get(source, (f"source_{source}", (0, 0, 0)))
            self.rec.log(
                f"world/samples/{name}",
                rr.Points2D(np.asarray(pts, dtype=np.float32), radii=0.6, colors=[colour]),
            )
        self._pending.clear()
        self._next_snapshot = iteration + 1 + max(self.snapshot_every, len(nodes) // 10)

    def on_best_cost(self, iteration: int, cost: float, path: NDArray[np.float64]) -> None:
        """Log the new best path and its informed ellipse."""
        self.rec.set_time("iteration", sequence=iteration)
        self.rec.log("world/path/best", rr.LineStrips2D([path], radii=0.8, colors=[(255, 200, 0)]))
        e = Ellipse.informed(self.query.start, self.query.goal, cost)
        t = np.linspace(0.0, 2 * math.pi, 97)
        ca, sa = math.cos(e.angle), math.sin(e.angle)
        u, v = e.a * np.cos(t), e.b * np.sin(t)
        ring = np.stack([e.center[0] + u * ca - v * sa, e.center[1] + u * sa + v * ca], 1)
        self.rec.log(
            "world/informed/ellipse", rr.LineStrips2D([ring], radii=0.4, colors=[(200, 60, 200)])
        )

    def on_finish(self, result: SearchResult) -> None:
        """Flush the last batch and log the per-iteration curves as columns."""
        if result.iterations:
            self._flush(result.iterations - 1)
            its = np.arange(result.iterations)
            best = np.where(np.isfinite(result.best_cost), result.best_cost, np.nan)
            self.rec.send_columns(
                "plots/best_cost",
                indexes=[rr.TimeColumn("iteration", sequence=its)],
                columns=rr.Scalars.columns(scalars=best),
            )
            size = 1 + np.cumsum(result.new_node >= 0)
            self.rec.send_columns(
                "plots/tree_size",
                indexes=[rr.TimeColumn("iteration", sequence=its)],
                columns=rr.Scalars.columns(scalars=size.astype(np.float64)),
            )

    def log_airspace(self, report: AirspaceReport, frame: LocalFrame) -> None:
        """Log the UAS zones: applied volumes ``world/airspace/applied`` (red), the rest blue."""
        for applied, colour in ((True, (220, 30, 30)), (False, (60, 110, 220))):
            strips, labels = [], []
            for d in report.decisions:
                for hit, shape in d.shapes(frame):
                    if hit is applied:
                        rings = _rings(shape)
                        strips += rings
                        labels += [d.zone.identifier] * len(rings)
            self.rec.log(
                f"world/airspace/{'applied' if applied else 'ignored'}",
                rr.LineStrips2D(
                    strips, radii=1.0 if applied else 0.4, colors=[colour], labels=labels
                ),
                static=True,
            )

    def finish(self, plan: PlanResult) -> None:
        """Log the heatmap, the raw and smoothed paths and the mission waypoints; write the file.

        Raises
        ------
        OSError
            The recording cannot be renamed into place (nothing is left behind).
        """
        if plan.heatmap is not None:
            self.rec.log(
                "grid/heatmap",
                rr.DepthImage(
                    np.asarray(plan.heatmap, dtype=np.float32),
                    meter=1.0,
                    colormap="viridis",
                    depth_range=[0.0, 1.0],
                ),
                static=True,
            )
        self.rec.set_time("iteration", sequence=max(plan.search.iterations - 1, 0))
        if plan.success:
            self.rec.log(
                "world/path/raw",
                rr.LineStrips2D([plan.raw_path], radii=0.6, colors=[(255, 140, 0)]),
            )
            self.rec.log(
                "world/path/smoothed",
                rr.LineStrips2D([plan.smoothed_path], radii=0.8, colors=[(0, 160, 0)]),
            )
            self.rec.log(
                "world/mission/waypoints",
                rr.Points2D(plan.smoothed_path, radii=1.0, colors=[(0, 90, 0)]),
            )
        self.rec.log(
            "log",
            rr.TextLog(
                f"{plan.planner}: {'solved' if plan.success else 'no path'}, raw {plan.raw.length_m:.1f} m, "
                f"smoothed {plan.smoothed.length_m:.1f} m, {1000 * plan.planning_time_s:.1f} ms",
                level=rr.TextLogLevel.INFO,
            ),
        )
        self._close()
        try:
            atomic.commit(self._tmp, self.path)
        except BaseException:
            atomic.discard(self._tmp)
            raise

    def discard(self) -> None:
        """Close the recording and remove it: nothing is written at :attr:`path`."""
        self._close()
        atomic.discard(self._tmp)

    def _close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


def log_flown(rec: rr.RecordingStream, route: MissionRoute, airframe: Airframe) -> None:
    """Log the track ``airframe``'s firmware flies through the routed items.

    ``world/mission/flown`` (orange, local metres, labelled ``"flown track (ArduPlane L1)"`` or
    ``"(PX4 NPFG)"``): :meth:`~uav_planner.planning.route_report.MissionRoute.predicted_track`,
    with its turns started early and its loiters flown on their circles.
    """
    xy = route.predicted_track(airframe).xy
    rec.log(
        "world/mission/flown",
        rr.LineStrips2D([xy], radii=0.8, colors=[(255, 140, 0)], labels=[track_name(airframe)]),
        static=True,
    )


def record_route(
    route: MissionRoute,
    path: str | Path,
    airframe: Airframe | None = None,
    profile: VerticalProfile | None = None,
) -> None:
    """Write a whole mission's recording: zones, the original legs beside the routed ones.

    Entities: ``world/zones``, ``world/fence``, ``world/zones/passed`` (the zones a leg passes
    over or under, :attr:`MissionRoute.passed`), ``world/mission/original`` (grey),
    ``world/mission/routed`` (green), ``world/mission/items`` (the user's positioned items) and
    ``world/mission/inserted``, all in local metres, and one text line per leg that changed;
    with a fixed wing's ``airframe``, ``world/mission/flown`` too (:func:`log_flown`). With
    ``profile`` (:func:`~.profile.profile_along`), the vertical profile too, distance along the
    route × height AMSL in metres: ``profile/terrain``, ``profile/band/min``,
    ``profile/band/max``, ``profile/route``, the items and one box per zone band crossed
    (:func:`~.profile.log_profile`). The file is written atomically.
    """
    from ..geometry.frames import LocalFrame

    path = Path(path)
    tmp = atomic.temporary(path)
    rec = rr.RecordingStream("uav-planner-mission")
    rec.save(str(tmp))
    try:
        ws = route.workspace
        frame = ws.frame if ws is not None else LocalFrame(*route.mission.frame_origin)
        if ws is not None:
            zones = [r for z in ws.no_fly for r in _rings(z)]
            if zones:
                rec.log("world/zones", rr.LineStrips2D(zones, colors=[(90, 90, 90)]), static=True)
            rec.log(
                "world/fence", rr.LineStrips2D(_rings(ws.fence), colors=[(0, 0, 0)]), static=True
            )
        if route.passed:  # zones passed over or under: out of the workspace, drawn apart
            rings = route.passed_rings(frame)
            rec.log(
                "world/zones/passed", rr.LineStrips2D(rings, colors=[(200, 120, 0)]), static=True
            )
        before, after = (frame.to_local(t) for t in route.tracks())
        rec.log(
            "world/mission/original",
            rr.LineStrips2D([before], radii=0.5, colors=[(150, 150, 150)]),
            static=True,
        )
        rec.log(
            "world/mission/routed",
            rr.LineStrips2D([after], radii=0.8, colors=[(0, 160, 0)]),
            static=True,
        )
        for name, keep in (("items", True), ("inserted", False)):
            pts = [
                frame.point_to_local((e.item.lat, e.item.lon))
                for e in route.mission.entries
                if e.item.has_position and bool(e.label) == keep
            ]
            if pts:
                colour = (30, 90, 200) if keep else (0, 120, 0)
                rec.log(
                    f"world/mission/{name}",
                    rr.Points2D(np.asarray(pts), radii=1.2, colors=[colour]),
                    static=True,
                )
        if airframe is not None and airframe.fixed_wing:
            log_flown(rec, route, airframe)
        for line in route.lines():
            rec.log("log", rr.TextLog(line, level=rr.TextLogLevel.INFO), static=True)
        if profile is not None:
            from .profile import log_profile

            log_profile(rec, profile)
        rec.flush()
        rec.disconnect()
        atomic.commit(tmp, path)
    except BaseException:
        rec.disconnect()
        atomic.discard(tmp)
        raise
