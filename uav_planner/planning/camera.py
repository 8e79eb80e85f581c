"""A survey camera as QGroundControl's ``CameraCalc`` describes it: footprint, spacing, triggering.

A survey's transect spacing and trigger distance come from the camera and the overlaps (a sensor,
a focal length and an image size give the ground sample distance at the distance to the surface,
hence the footprint), or are given by hand ("Manual (no camera specs)"). The formulas are those of
QGroundControl's ``src/MissionManager/CameraCalc.cc`` (``_recalcTriggerDistance``):

- GSD (cm/px) = distance · sensor width · 100 / (image width · focal length), or the distance
  from a given GSD: distance = image width · GSD · focal length / (sensor width · 100);
- footprint side = image width · GSD / 100 (landscape; image height in portrait), footprint
  frontal = image height · GSD / 100 (image width in portrait), metres;
- spacing = footprint side · (100 − side overlap) / 100, trigger distance = footprint frontal ·
  (100 − frontal overlap) / 100, metres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import MissionError

MANUAL_CAMERA = "Manual (no camera specs)"
"""QGroundControl's name for a camera given by its spacing and trigger distance only."""

CUSTOM_CAMERA = "Custom Camera"
"""QGroundControl's name for a camera given by its sensor, lens and image size."""


@dataclass(frozen=True)
class CameraCalc:
    """A survey camera: where the photos are taken and what each one sees.

    Build it with :meth:`from_sensor`, :meth:`manual` or :meth:`from_qgc`.

    Attributes
    ----------
    spacing_m
        Distance between transects (QGC's ``AdjustedFootprintSide``), metres.
    trigger_distance_m
        Distance flown between photos (QGC's ``AdjustedFootprintFrontal``), metres; 0: the
        camera is not triggered.
    distance_to_surface_m
        Flight height above the surface, metres (QGC's ``DistanceToSurface``).
    footprint_side_m, footprint_frontal_m
        Ground size of one photo across and along the flight direction, metres (the spacing and
        trigger distance for a manual camera, which has no overlap to know).
    name
        QGC's ``CameraName``.
    relative
        Whether the height is above home (QGC's ``DistanceToSurfaceRelative``) or above mean
        sea level.
    gsd_cm_px
        Ground sample distance, centimetres per pixel (NaN for a manual camera).
    """

    spacing_m: float
    trigger_distance_m: float
    distance_to_surface_m: float
    footprint_side_m: float
    footprint_frontal_m: float
    name: str = MANUAL_CAMERA
    relative: bool = True
    gsd_cm_px: float = math.nan

    def __post_init__(self) -> None:
        _positive("camera spacing", self.spacing_m)
        _positive("camera distance to surface", self.distance_to_surface_m)
        if not (math.isfinite(self.trigger_distance_m) and self.trigger_distance_m >= 0):
            raise MissionError("camera trigger distance", "must be a finite number ≥ 0 m")

    @classmethod
    def manual(
        cls,
        spacing_m: float,
        trigger_distance_m: float,
        distance_to_surface_m: float,
        *,
        relative: bool = True,
    ) -> CameraCalc:
        """A camera given by hand: transect spacing and trigger distance, metres."""
        return cls(
            spacing_m,
            trigger_distance_m,
            distance_to_surface_m,
            spacing_m,
            trigger_distance_m,
            MANUAL_CAMERA,
            relative,
        )

    @classmethod
    def from_sensor(
        cls,
        *,
        sensor_width_mm: float,
        sensor_height_mm: float,
        image_width_px: float,
        image_height_px: float,
        focal_length_mm: float,
        side_overlap_pct: float,
        frontal_overlap_pct: float,
        distance_to_surface_m: float | None = None,
        gsd_cm_px: float | None = None,
        landscape: bool = True,
        name: str = CUSTOM_CAMERA,
        relative: bool = True,
    ) -> CameraCalc:
        """A camera given by its sensor, lens and image: QGC's ``_recalcTriggerDistance``.

        Give the distance to the surface (metres) or the ground sample distance (cm/px), not
        both.

        Raises
        ------
        MissionError
            A value is not positive, an overlap is outside [0, 100), or neither or both of the
            distance and the GSD are given.
        """
        for what, v in (
            ("sensor width", sensor_width_mm),
            ("sensor height", sensor_height_mm),
            ("image width", image_width_px),
            ("image height", image_height_px),
            ("focal length", focal_length_mm),
        ):
            _positive(f"camera {what}", v)
        for what, v in (
            ("side overlap", side_overlap_pct),
            ("frontal overlap", frontal_overlap_pct),
        ):
            if not (math.isfinite(v) and 0 <= v < 100):
                raise MissionError(f"camera {what}", f"must be in [0, 100) %, got {v}")
        if (distance_to_surface_m is None) == (gsd_cm_px is None):
            raise MissionError("camera", "give the distance to the surface or the GSD, not both")
        if distance_to_surface_m is not None:
            _positive("camera distance to surface", distance_to_surface_m)
            gsd = (
                distance_to_surface_m * sensor_width_mm * 100.0 / (image_width_px * focal_length_mm)
            )
            distance = distance_to_surface_m
        else:
            assert gsd_cm_px is not None
            _positive("camera GSD", gsd_cm_px)
            gsd = gsd_cm_px
            distance = image_width_px * gsd * focal_length_mm / (sensor_width_mm * 100.0)
        across, along = (
            (image_width_px, image_height_px) if landscape else (image_height_px, image_width_px)
        )
        side = across * gsd / 100.0
        frontal = along * gsd / 100.0
        return cls(
            side * (100.0 - side_overlap_pct) / 100.0,
            frontal * (100.0 - frontal_overlap_pct) / 100.0,
            distance,
            side,
            frontal,
            name,
            relative,
            gsd,
        )

    @classmethod
    def from_qgc(cls, doc: Mapping[str, Any]) -> CameraCalc:
        """The camera of a ``.plan`` survey's ``TransectStyleComplexItem.CameraCalc`` object.

        A manual camera keeps the file's ``AdjustedFootprintSide``/``Frontal``; any other is
        recomputed from its sensor as QGroundControl does when it loads one.

        Raises
        ------
        MissionError
            A key is missing or not a number, or a value is out of range.
        """
        name = str(doc.get("CameraName", MANUAL_CAMERA))
        relative = bool(doc.get("DistanceToSurfaceRelative", doc.get("DistanceMode", 1) == 1))
        distance = _number(doc, "DistanceToSurface")
        if name == MANUAL_CAMERA or "SensorWidth" not in doc:
            return cls.manual(
                _number(doc, "AdjustedFootprintSide"),
                _number(doc, "AdjustedFootprintFrontal"),
                distance,
                relative=relative,
            )
        by_distance = bool(doc.get("ValueSetIsDistance", True))
        return cls.from_sensor(
            sensor_width_mm=_number(doc, "SensorWidth"),
            sensor_height_mm=_number(doc, "SensorHeight"),
            image_width_px=_number(doc, "ImageWidth"),
            image_height_px=_number(doc, "ImageHeight"),
            focal_length_mm=_number(doc, "FocalLength"),
            side_overlap_pct=_number(doc, "SideOverlap"),
            frontal_overlap_pct=_number(doc, "FrontalOverlap"),
            distance_to_surface_m=distance if by_distance else None,
            gsd_cm_px=None if by_distance else _number(doc, "ImageDensity"),
            landscape=bool(doc.get("Landscape", True)),
            name=name,
            relative=relative,
        )


def _positive(what: str, v: float) -> None:
    if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
        raise MissionError(what, f"must be a finite number > 0, got {v}")


def _number(doc: Mapping[str, Any], key: str) -> float:
    v = doc.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise MissionError(f"CameraCalc.{key}", "missing or not a number")
    return float(v)
