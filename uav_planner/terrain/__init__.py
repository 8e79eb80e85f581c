"""Terrain: elevation data offline, safe heights along whole legs, zones judged over the ground.

- :class:`~.model.Terrain` reads the user's DEMs (:meth:`~.model.Terrain.from_files`: SRTM
  ``.hgt``, GeoTIFF in any CRS through rasterio), heights above EGM96 (:mod:`.geoid`), and
  bounds the ground along a leg rigorously (:meth:`~.model.Terrain.bounds`).
- :func:`~.heights.apply_terrain` gives a mission's items altitudes in the band, in the frame
  each autopilot takes, adding waypoints only where needed; :func:`~.check.check_mission` checks
  the result independently.
- :mod:`.zones` judges U-space zones against the ground under them and decides over or around.

Nothing here imports :mod:`uav_planner.io`, :mod:`uav_planner.mavlink` or the planners.
"""

from __future__ import annotations

from .check import LegCheck, check_mission
from .heights import TerrainReport, apply_terrain
from .model import GroundBounds, Terrain
from .options import Profile, TerrainOptions

__all__ = [
    "GroundBounds",
    "LegCheck",
    "Profile",
    "Terrain",
    "TerrainOptions",
    "TerrainReport",
    "apply_terrain",
    "check_mission",
]
