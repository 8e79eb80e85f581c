"""PNG figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import shapely
from matplotlib.axes import Axes
from numpy.typing import ArrayLike, NDArray

from ..airspace.rules import AirspaceReport
from ..flown import track_name
from ..geometry.workspace import Query, Workspace
from ..io.atomic import write_bytes
from ..planning.result import PlanResult
from ..planning.route_report import MissionRoute
from ..vehicle import Airframe

PLANNER_COLOURS = {
    "rrt-star": "tab:blue",
    "informed-rrt-star": "tab:purple",
    "neural-rrt-star": "tab:orange",
    "neural-informed-rrt-star": "tab:green",
}
"""One colour per planner, the same in every figure."""


def _polygons(ax: Axes, geom: object, **style: Any) -> None:
    for poly in getattr(geom, "geoms", [geom]):
        if getattr(poly, "is_empty", True):
            continue
        x, y = poly.exterior.xy
        ax.fill(x, y, **style)
        for hole in poly.interiors:
            hx, hy = hole.xy
            ax.fill(hx, hy, color="white")


def draw_workspace(ax: Axes, ws: Workspace, query: Query | None = None) -> None:
    """Fence, no-fly zones (raw, and grown by the clearance), and the query's start and goal.

    All in metres.
    """
    fx, fy = ws.fence.exterior.xy if hasattr(ws.fence, "exterior") else ([], [])
    ax.plot(fx, fy, color="black", lw=1.0)
    for zone in ws.no_fly:
        _polygons(ax, zone, color="0.35", lw=0)
    if ws.clearance_m > 0:
        for poly in getattr(ws.free, "geoms", [ws.free]):
            for ring in [poly.exterior, *poly.interiors]:
                x, y = ring.xy
                ax.plot(x, y, color="tab:red", lw=0.6, ls="--")
    if query is not None:
        ax.plot(*query.start, "o", color="red", ms=7, zorder=5)
        ax.plot(*query.goal, "*", color="green", ms=12, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")


def draw_path(
    ax: Axes, path: ArrayLike, label: str, colour: str | None = None, **style: Any
) -> None:
    """A path in metres."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p):
        ax.plot(p[:, 0], p[:, 1], label=label, color=colour, lw=1.8, **style)


def legend(ax: Axes) -> None:
    """A small legend, if anything is labelled."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)


def save(fig: plt.Figure, out: str | Path, dpi: int = 100) -> None:
    """Write ``fig`` as PNG atomically and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_bytes(Path(out), buf.getvalue())


def plot_paths(
    ws: Workspace,
    query: Query,
    paths: Mapping[str, ArrayLike],
    out: str | Path,
    title: str = "",
) -> None:
    """One map with a path per planner (legend by planner name), as an 800 × 800 px PNG."""
    fig, ax = plt.subplots(figsize=(8, 8))
    draw_workspace(ax, ws, query)
    for name, p in paths.items():
        if name == "optimum":
            draw_path(ax, p, name, "black", ls="--", alpha=0.7)
        else:
            draw_path(ax, p, name, PLANNER_COLOURS.get(name))
    legend(ax)
    ax.set_title(title)
    fig.tight_layout()
    save(fig, out)


def draw_tree(ax: Axes, edges: ArrayLike, colour: str = "tab:blue") -> None:
    """Tree edges ``(n, 2, 2)`` metres as thin lines."""
    from matplotlib.collections import LineCollection

    e = np.asarray(edges, dtype=np.float64).reshape(-1, 2, 2)
    ax.add_collection(LineCollection(list(e), colors=colour, linewidths=0.4, alpha=0.6))


def draw_airspace(ax: Axes, report: AirspaceReport, ws: Workspace) -> None:
    """UAS zones: applied volumes hatched red, ignored ones dotted blue, labelled by identifier.

    Shapes are cut to a margin around the fence, so a zone that covers a whole country does not
    shrink the map. All in metres.
    """
    view = ws.fence.envelope.buffer(0.05 * max(np.ptp(np.reshape(ws.fence.bounds, (2, 2)), 0)))
    styles: dict[bool, dict[str, Any]] = {
        True: dict(fc="none", ec="tab:red", hatch="///", lw=1.2, label="applied zone"),
        False: dict(fc="none", ec="tab:blue", ls=":", lw=1.0, label="ignored zone"),
    }
    for d in report.decisions:
        first = None
        for applied, shape in d.shapes(ws.frame):
            part = shape.intersection(view)
            for poly in getattr(part, "geoms", [part]):
                if poly.is_empty or not hasattr(poly, "exterior"):
                    continue
                x, y = poly.exterior.xy
                ax.fill(x, y, zorder=3, **styles[applied])
                styles[applied].pop("label", None)  # one legend entry each
                first = first or poly
        if first is not None:
            at = first.representative_point()
            colour = "tab:red" if d.applied else "tab:blue"
            ax.annotate(  # as written: "$x$" is not math text to draw
                d.zone.identifier, (at.x, at.y), fontsize=6, color=colour, zorder=6,
                parse_math=False,
            )  # fmt: skip


def plot_plan(result: PlanResult, out: str | Path, airspace: AirspaceReport | None = None) -> None:
    """One run: the map, the tree, the samples by source, the raw and smoothed paths (800 × 800 px).

    With ``airspace``, the UAS zones it weighed are drawn too (:func:`draw_airspace`).
    """
    from ..planning.samplers import Source

    fig, ax = plt.subplots(figsize=(8, 8))
    ws = result.workspace
    draw_workspace(ax, ws, result.query)
    if airspace is not None:
        draw_airspace(ax, airspace, ws)
    draw_tree(ax, result.search.tree.edges(), "0.55")
    s, src = result.search.samples, result.search.sample_sources
    for source, colour in (
        (Source.NEURAL, "tab:orange"),
        (Source.NEURAL_INFORMED, "tab:red"),
        (Source.INFORMED, "tab:purple"),
    ):
        pick = src == source
        if pick.any():
            ax.plot(
                s[pick, 0],
                s[pick, 1],
                ".",
                ms=2,
                color=colour,
                alpha=0.6,
                label=source.name.lower(),
            )
    draw_path(ax, result.raw_path, "raw path", PLANNER_COLOURS.get(result.planner, "tab:blue"))
    draw_path(ax, result.smoothed_path, "smoothed path", "black", ls="--")
    legend(ax)
    ok = (
        f"{result.raw.length_m:.1f} m raw, {result.smoothed.length_m:.1f} m smoothed"
        if result.success
        else "no path"
    )
    ax.set_title(
        f"{result.mission.name}\n{result.planner}: {ok}, {1000 * result.planning_time_s:.1f} ms",
        fontsize=10,
    )
    fig.tight_layout()
    save(fig, out)


def plot_route(route: MissionRoute, out: str | Path, airframe: Airframe | None = None) -> None:
    """A whole mission's PNG (800 × 800 px): :func:`route_figure`, written to ``out``."""
    save(route_figure(route, airframe), out)


FLOWN_COLOUR = "tab:orange"
"""Colour of a fixed wing's flown track."""


def draw_flown(ax: Axes, route: MissionRoute, airframe: Airframe) -> NDArray[np.float64]:
    """Draw the track ``airframe``'s firmware flies through the routed items; return it.

    :meth:`~uav_planner.planning.route_report.MissionRoute.predicted_track`: the turns started
    early, the loiters flown on their circles. ``(n, 2)`` local metres.
    """
    xy = route.predicted_track(airframe).xy
    ax.plot(xy[:, 0], xy[:, 1], color=FLOWN_COLOUR, lw=1.4, label=track_name(airframe), zorder=3)
    return xy


def route_figure(route: MissionRoute, airframe: Airframe | None = None) -> plt.Figure:
    """A whole mission's figure: its zones, the legs as the file had them and as routed.

    The original track is dashed grey, the routed one green; the user's positioned items are
    numbered as ground stations number them (1 for the first item after home), inserted
    waypoints are small green dots. With a fixed wing's ``airframe``, the track its firmware
    flies is drawn too (:func:`draw_flown`, orange).
    """
    fig, ax = plt.subplots(figsize=(8, 8))
    if route.workspace is not None:
        draw_workspace(ax, route.workspace)
        frame = route.workspace.frame
    else:
        from ..geometry.frames import LocalFrame

        frame = LocalFrame(*route.mission.frame_origin)
        ax.set_aspect("equal")
    for k, ring in enumerate(route.passed_rings(frame)):  # out of the workspace: drawn apart
        closed = np.vstack([ring, ring[:1]])
        label = "zone passed over or under" if k == 0 else None
        ax.plot(*closed.T, color="tab:orange", ls=":", lw=1.5, label=label)
    before, after = (frame.to_local(t) for t in route.tracks())
    draw_path(ax, before, "as in the file", "0.45", ls="--")
    draw_path(ax, after, "routed", "tab:green")
    ax.plot(*after[0], "o", color="red", ms=7, zorder=5, label="home")
    for k, entry in enumerate(route.mission.entries):
        if not entry.item.has_position:
            continue
        x, y = frame.point_to_local((entry.item.lat, entry.item.lon))
        if entry.label:
            ax.plot(x, y, "o", color="tab:blue", ms=4, zorder=4)
            ax.annotate(str(k + 1), (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        else:
            ax.plot(x, y, ".", color="tab:green", ms=5, zorder=4)
    seen = np.vstack([before, after])
    if airframe is not None and airframe.fixed_wing:
        seen = np.vstack([seen, draw_flown(ax, route, airframe)])
    # The view: the mission, its flown track and the zones near it (the area may be far larger).
    lo, hi = seen.min(axis=0), seen.max(axis=0)
    if route.workspace is not None:
        grow = 0.3 * float(max(hi - lo)) + 10.0
        box = shapely.box(*(lo - grow), *(hi + grow))
        near = [np.asarray(z.exterior.coords) for z in route.workspace.no_fly if z.intersects(box)]
        seen = np.vstack([seen, *near, *route.passed_rings(frame)])
        lo, hi = seen.min(axis=0), seen.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 5.0
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    legend(ax)
    ax.set_title(
        f"{route.mission.name}\n{len(route.legs)} legs, {route.rerouted} rerouted "
        f"({route.planner}, clearance {route.clearance_m:g} m)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _ellipse_ring(query: Query, c_best: float) -> np.ndarray:
    from ..planning.samplers import Ellipse

    e = Ellipse.informed(query.start, query.goal, c_best)
    t = np.linspace(0.0, 2 * np.pi, 181)
    ca, sa = np.cos(e.angle), np.sin(e.angle)
    u, v = e.a * np.cos(t), e.b * np.sin(t)
    return np.stack([e.center[0] + u * ca - v * sa, e.center[1] + u * sa + v * ca], 1)


def plot_comparison(results: Mapping[str, PlanResult], out: str | Path, title: str = "") -> None:
    """The paper's Fig. 1: each planner's tree, samples and path, and all final paths (2 × 2).

    Neural samples are orange and the informed ellipse of the final cost is dashed magenta.
    Expects up to three planners; the fourth panel overlays every final path.
    """
    from ..planning.samplers import Source

    fig, axes = plt.subplots(2, 2, figsize=(12, 12))
    flat = list(axes.ravel())
    for ax, (name, r) in zip(flat[:3], list(results.items())[:3], strict=False):
        draw_workspace(ax, r.workspace, r.query)
        draw_tree(ax, r.search.tree.edges(), "0.6")
        s, src = r.search.samples, r.search.sample_sources
        neural = (src == Source.NEURAL) | (src == Source.NEURAL_INFORMED)
        if neural.any():
            ax.plot(
                s[neural, 0],
                s[neural, 1],
                ".",
                ms=2.5,
                color="tab:orange",
                alpha=0.7,
                label="neural samples",
            )
        if r.success and name.endswith("informed-rrt-star"):
            ring = _ellipse_ring(r.query, r.raw.length_m)
            ax.plot(ring[:, 0], ring[:, 1], "--", color="magenta", lw=1.2, label="informed ellipse")
        draw_path(ax, r.raw_path, "path", PLANNER_COLOURS.get(name))
        ok = (
            f"{r.raw.length_m:.1f} m, {1000 * r.planning_time_s:.1f} ms" if r.success else "no path"
        )
        ax.set_title(f"{name} ({ok})")
        legend(ax)
        ax.autoscale_view()
    last = flat[3]
    first = next(iter(results.values()))
    draw_workspace(last, first.workspace, first.query)
    for name, r in results.items():
        draw_path(last, r.raw_path, name, PLANNER_COLOURS.get(name))
    legend(last)
    last.set_title("all final paths")
    for ax in flat[len(results) : 3]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, out)


def plot_convergence(
    curves: Mapping[str, ArrayLike],
    out: str | Path,
    optimum_m: float | None = None,
    title: str = "",
    ylabel: str = "best path length (m)",
) -> None:
    """Best cost against iteration: the median over runs and its interquartile band per planner.

    ``curves[name]`` is ``(runs, iterations)`` best costs (``inf`` before a solution), in metres or
    as a ratio to the optimum (then pass ``optimum_m=1`` and a matching ``ylabel``).
    """
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, c in curves.items():
        # Unsolved runs count as +inf, so the median and quartiles show only once most runs
        # (at least half, and three quarters for the upper quartile) have a path.
        a = np.asarray(c, dtype=np.float64)
        its = np.arange(1, a.shape[1] + 1)
        with np.errstate(invalid="ignore"):
            lo, med, hi = np.percentile(a, [25, 50, 75], axis=0, method="lower")
        solved = np.isfinite(med)
        hi = np.where(np.isfinite(hi), hi, np.nan)
        colour = PLANNER_COLOURS.get(name)
        ax.plot(its[solved], med[solved], label=name, color=colour)
        ax.fill_between(its[solved], lo[solved], hi[solved], color=colour, alpha=0.15)
    if optimum_m is not None:
        ax.axhline(optimum_m, color="black", ls="--", lw=1, label="optimum")
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, out)


def plot_category(
    maps: list[tuple[str, Workspace, Query, Mapping[str, ArrayLike]]],
    out: str | Path,
    title: str = "",
) -> None:
    """One row of maps of a category, each with every planner's path (for the benchmark)."""
    n = max(len(maps), 1)
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 4.4), squeeze=False)
    for ax, (name, ws, query, paths) in zip(axes[0], maps, strict=False):
        draw_workspace(ax, ws, query)
        for planner, p in paths.items():
            draw_path(ax, p, planner, PLANNER_COLOURS.get(planner))
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("")
        ax.set_ylabel("")
    legend: dict[str, Any] = {}
    for ax in axes[0]:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, h)
    handles, labels = list(legend.values()), list(legend)
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    save(fig, out)
