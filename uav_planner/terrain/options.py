"""The options of :func:`~.heights.apply_terrain`: the height band, the vertical limits, the profile."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from ..errors import OptionsError
from ..mission import Mission
from ..vocabulary import Frame

DEFAULT_MIN_AGL_M = 30.0
"""Lowest height above the ground, metres: clear of trees and masts of most open country."""

DEFAULT_MAX_AGL_M = 120.0
"""Highest height above the ground, metres: the EU open category's limit (Regulation (EU)
2019/947, UAS.OPEN.010), counted above the closest point of the surface."""

DEFAULT_CLIMB_M_S = 2.5
"""A multicopter's largest climb rate, m/s: ArduPilot Copter's ``WPNAV_SPEED_UP`` (PX4's is 3)."""

DEFAULT_DESCENT_M_S = 1.5
"""A multicopter's largest descent rate, m/s: ArduPilot's ``WPNAV_SPEED_DN``, PX4's
``MPC_Z_VEL_MAX_DN``."""

FIXED_WING_RATE_M_S = 5.0
"""A fixed wing's (or a VTOL's in cruise) largest climb and sink rate, m/s: ArduPilot Plane's
``TECS_CLMB_MAX`` and ``TECS_SINK_MAX``, PX4's ``FW_T_CLMB_MAX`` and ``FW_T_SINK_MAX``."""

DEFAULT_SPEED_M_S = 15.0
"""Horizontal speed the gradients are taken at when the mission gives no cruise speed, m/s."""

ROTORCRAFT = frozenset({2, 3, 4, 13, 14, 15})
"""MAV_TYPEs that climb in place: quadrotor, coaxial, helicopter, hexa-, octo- and tricopter."""

STEEPEST_GRADIENT = 1e3
"""The gradient bound of a vehicle that climbs in place, metres per metre (all but vertical)."""

TERRAIN_FRAMES = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
CALC_ABOVE_TERRAIN = 3
"""QGroundControl's ``AltitudeMode`` "calculated above terrain"."""


class Profile(Enum):
    """How altitude changes along the route."""

    FOLLOW = "follow"
    """Keep each item's altitude; add waypoints only where the band needs them."""
    CONSTANT = "constant"
    """One AMSL altitude over as many consecutive items as the band allows."""


@dataclass(frozen=True)
class TerrainOptions:
    """The height band and the vehicle's vertical limits.

    Attributes
    ----------
    min_agl_m, max_agl_m
        The band above the ground, metres (the DEM's margin is kept on top).
    climb_m_s, descent_m_s
        Largest climb and descent rates, m/s; ``None``: by the mission's vehicle type
        (:data:`DEFAULT_CLIMB_M_S` and :data:`DEFAULT_DESCENT_M_S` for a multicopter,
        :data:`FIXED_WING_RATE_M_S` otherwise).
    speed_m_s
        Horizontal speed, m/s; ``None``: the mission's cruise speed, else
        :data:`DEFAULT_SPEED_M_S`.
    profile
        :class:`Profile`.
    terrain_frame
        ArduPilot only: put every item in the terrain frame.
    gradient_limited
        Whether the climb and descent rates bound the path's gradient (rate / speed): a fixed
        wing's (and a VTOL's in cruise) do; a multicopter flies any straight 3D line, slowing
        down to climb. ``None``: by the mission's vehicle type (multicopters and helicopters
        not, any other or unknown type yes).
    """

    min_agl_m: float = DEFAULT_MIN_AGL_M
    max_agl_m: float = DEFAULT_MAX_AGL_M
    climb_m_s: float | None = None
    descent_m_s: float | None = None
    speed_m_s: float | None = None
    profile: Profile = Profile.FOLLOW
    terrain_frame: bool = False
    gradient_limited: bool | None = None

    def __post_init__(self) -> None:
        for name in ("min_agl_m", "climb_m_s", "descent_m_s"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise OptionsError(f"{name} must be a finite number ≥ 0, got {v}")
        if not (math.isfinite(self.max_agl_m) and self.max_agl_m > self.min_agl_m):
            raise OptionsError(
                f"max_agl_m must exceed min_agl_m ({self.min_agl_m:g}), got {self.max_agl_m}"
            )
        if self.speed_m_s is not None and not (
            math.isfinite(self.speed_m_s) and self.speed_m_s > 0
        ):
            raise OptionsError(f"speed_m_s must be > 0, got {self.speed_m_s}")

    def rates(self, vehicle_type: int | None) -> tuple[float, float]:
        """Largest climb and descent rates for a MAV_TYPE, m/s (see climb_m_s)."""
        copter = vehicle_type in ROTORCRAFT
        climb = DEFAULT_CLIMB_M_S if copter else FIXED_WING_RATE_M_S
        descent = DEFAULT_DESCENT_M_S if copter else FIXED_WING_RATE_M_S
        return (
            climb if self.climb_m_s is None else self.climb_m_s,
            descent if self.descent_m_s is None else self.descent_m_s,
        )

    def gradients(self, mission: Mission) -> tuple[float, float]:
        """Largest climb and descent gradients, metres per metre flown (see gradient_limited)."""
        limited = self.gradient_limited
        if limited is None:
            limited = mission.info.vehicle_type not in ROTORCRAFT
        if not limited:
            return STEEPEST_GRADIENT, STEEPEST_GRADIENT
        climb, descent = self.rates(mission.info.vehicle_type)
        speed = self.speed_m_s or mission.info.cruise_speed_m_s or DEFAULT_SPEED_M_S
        return climb / speed, descent / speed
