"""PNG figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from .geometry.workspace import Workspace
from .io.atomic import write_bytes
from .planning.planners import PlanResult

PLANNER_COLOURS = {
    "rrt-star": "tab:blue",
    "informed-rrt-star": "tab:purple",
    "neural-rrt-star": "tab:orange",
    "neural-informed-rrt-star": "tab:green",
}
"""One colour per planner, the same in every figure."""


def _polygons(ax: Axes, geom: object, **style: object) -> None:
    for poly in getattr(geom, "geoms", [geom]):
        if getattr(poly, "is_empty", True):
            continue
        x, y = poly.exterior.xy  # type: ignore[attr-defined]
        ax.fill(x, y, **style)
        for hole in poly.interiors:  # type: ignore[attr-defined]
            hx, hy = hole.xy
            ax.fill(hx, hy, color="white")


def draw_workspace(ax: Axes, ws: Workspace) -> None:
    """Fence, no-fly zones (raw, and grown by the clearance), start and goal, in metres."""
    fx, fy = ws.fence.exterior.xy if hasattr(ws.fence, "exterior") else ([], [])
    ax.plot(fx, fy, color="black", lw=1.0)
    for zone in ws.no_fly:
        _polygons(ax, zone, color="0.35", lw=0)
    if ws.clearance_m > 0:
        obstacles = ws.fence.difference(ws.free)
        _polygons(ax, obstacles, color="0.35", alpha=0.35, lw=0)
    ax.plot(*ws.start, "o", color="red", ms=7, zorder=5)
    ax.plot(*ws.goal, "*", color="green", ms=12, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")


def draw_path(
    ax: Axes, path: ArrayLike, label: str, colour: str | None = None, **style: object
) -> None:
    """A path in metres."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p):
        ax.plot(p[:, 0], p[:, 1], label=label, color=colour, lw=1.8, **style)


def save(fig: plt.Figure, out: str | Path, dpi: int = 100) -> None:
    """Write ``fig`` as PNG atomically and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    write_bytes(Path(out), buf.getvalue())


def plot_paths(
    ws: Workspace, paths: Mapping[str, ArrayLike], out: str | Path, title: str = ""
) -> None:
    """One map with a path per planner (legend by planner name), as an 800 × 800 px PNG."""
    fig, ax = plt.subplots(figsize=(8, 8))
    draw_workspace(ax, ws)
    for name, p in paths.items():
        if name == "optimum":
            draw_path(ax, p, name, "black", ls="--", alpha=0.7)
        else:
            draw_path(ax, p, name, PLANNER_COLOURS.get(name))
    if paths:
        ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    save(fig, out)


def draw_tree(ax: Axes, edges: ArrayLike, colour: str = "tab:blue") -> None:
    """Tree edges ``(n, 2, 2)`` metres as thin lines."""
    from matplotlib.collections import LineCollection

    e = np.asarray(edges, dtype=np.float64).reshape(-1, 2, 2)
    ax.add_collection(LineCollection(list(e), colors=colour, linewidths=0.4, alpha=0.6))


def plot_plan(result: PlanResult, out: str | Path) -> None:
    """One run: the map, the tree, the samples by source, the raw and smoothed paths (800 × 800 px)."""
    from .planning.samplers import Source

    fig, ax = plt.subplots(figsize=(8, 8))
    ws = result.workspace
    draw_workspace(ax, ws)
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
    ax.legend(loc="upper right", fontsize=8)
    ok = (
        f"{result.raw.length_m:.1f} m raw, {result.smoothed.length_m:.1f} m smoothed"
        if result.success
        else "no path"
    )
    ax.set_title(
        f"{result.mission.name}: {result.planner} ({ok}, {1000 * result.planning_time_s:.1f} ms)"
    )
    fig.tight_layout()
    save(fig, out)
