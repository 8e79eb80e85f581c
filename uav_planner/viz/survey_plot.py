"""A survey's figure: the free area, the zones, the photo footprints and the path flown."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from ..planning.survey import SurveyResult
from .plot import _polygons, legend, save


def plot_survey(result: SurveyResult, out: str | Path, title: str = "") -> None:
    """Write ``result`` as an 800 × 800 px PNG, in metres of its frame.

    The free survey area is pale, the no-fly zones dark, the union of the photos' footprints
    blue, the path a line and the photos dots.
    """
    fig, ax = plt.subplots(figsize=(8, 8))
    _polygons(ax, result.free, color="0.92", lw=0)
    _polygons(ax, result.covered.intersection(result.free), color="tab:blue", alpha=0.18, lw=0)
    for zone in result.zones:
        _polygons(ax, zone, color="0.3", lw=0)
    path = result.path
    ax.plot(*path.T, color="tab:red", lw=0.9, label=f"path {result.length_m / 1000:.2f} km")
    if len(result.photos):
        ax.plot(
            *result.photos.T, ".", color="tab:blue", ms=1.5, label=f"{len(result.photos)} photos"
        )
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(
        title
        or f"{result.transect_count} transects in {result.cell_count} cells, "
        f"coverage {100 * result.coverage:.1f} %"
    )
    legend(ax)
    fig.tight_layout()
    save(fig, out)
