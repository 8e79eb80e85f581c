"""What kind of vehicle flies a mission, and how a fixed wing turns.

:class:`Airframe` is a frozen value: the vehicle kind (from the file's MAV_TYPE or the caller),
the cruise airspeed, the bank limit and the worst-case wind, and the firmware's own turn
anticipation and loiter parameters with ArduPlane's and PX4's defaults. It is named apart from
:class:`~uav_planner.sim.vehicle.SimVehicle` and the MAVLink client's vehicle.

The minimum turn radius is that of a coordinated level turn at the bank limit, flown at the
worst ground speed the wind allows (airspeed + wind): ``R = (V + w)² / (g·tan φ)``.

References
----------
ArduPlane ``AP_L1_Control.cpp`` (NAVL1_PERIOD 20 s, NAVL1_DAMPING 0.75, WP_RADIUS 90 m,
WP_LOITER_RAD 60 m, both scaled by EAS2TAS²); PX4 ``FixedwingPositionControl`` / NPFG
(NPFG_PERIOD 10 s, NAV_LOITER_RAD 80 m, FW_LND_ANG 5°).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

G = 9.80665
"""Standard gravity, m/s²."""

ISA_LAPSE_PER_M = 2.25577e-5
"""ISA troposphere: ``T/T0 = 1 − this·h`` (h metres)."""

ISA_DENSITY_EXPONENT = 4.2559
"""ISA troposphere: density ratio ``σ = (T/T0)^this``."""

ISA_TROPOPAUSE_M = 11000.0
"""Top of the ISA troposphere, metres: EAS2TAS is held there above it."""


class VehicleKind(Enum):
    """How a vehicle flies: what a route for it must respect."""

    MULTICOPTER = "multicopter"
    FIXED_WING = "fixed wing"
    VTOL = "vtol"
    ROVER = "rover"
    OTHER = "other"


_MAV_TYPE_KIND: dict[int, VehicleKind] = {
    1: VehicleKind.FIXED_WING,  # MAV_TYPE_FIXED_WING
    16: VehicleKind.FIXED_WING,  # MAV_TYPE_FLAPPING_WING
    19: VehicleKind.VTOL,  # VTOL_TAILSITTER_DUOROTOR
    20: VehicleKind.VTOL,  # VTOL_TAILSITTER_QUADROTOR
    21: VehicleKind.VTOL,  # VTOL_TILTROTOR
    22: VehicleKind.VTOL,  # VTOL_FIXEDROTOR (QuadPlane)
    23: VehicleKind.VTOL,  # VTOL_TAILSITTER
    24: VehicleKind.VTOL,  # VTOL_TILTWING
    2: VehicleKind.MULTICOPTER,  # QUADROTOR
    3: VehicleKind.MULTICOPTER,  # COAXIAL
    4: VehicleKind.MULTICOPTER,  # HELICOPTER
    13: VehicleKind.MULTICOPTER,  # HEXAROTOR
    14: VehicleKind.MULTICOPTER,  # OCTOROTOR
    15: VehicleKind.MULTICOPTER,  # TRICOPTER
    29: VehicleKind.MULTICOPTER,  # DODECAROTOR
    35: VehicleKind.MULTICOPTER,  # DECAROTOR
    10: VehicleKind.ROVER,  # GROUND_ROVER
    11: VehicleKind.ROVER,  # SURFACE_BOAT
}

VEHICLE_NAMES: dict[str, VehicleKind] = {
    "copter": VehicleKind.MULTICOPTER,
    "multicopter": VehicleKind.MULTICOPTER,
    "plane": VehicleKind.FIXED_WING,
    "fixed-wing": VehicleKind.FIXED_WING,
    "vtol": VehicleKind.VTOL,
    "rover": VehicleKind.ROVER,
}
"""Names a caller may give for a kind (``--vehicle``)."""


def kind_of_mav_type(mav_type: int | None) -> VehicleKind:
    """The vehicle kind of a MAV_TYPE.

    ``None`` (no type in the file) is :attr:`VehicleKind.MULTICOPTER`, the kind every route was
    shaped for before; a type not listed is :attr:`VehicleKind.OTHER`.
    """
    if mav_type is None:
        return VehicleKind.MULTICOPTER
    return _MAV_TYPE_KIND.get(int(mav_type), VehicleKind.OTHER)


def eas2tas(altitude_amsl_m: float) -> float:
    """True over equivalent airspeed at an altitude (metres AMSL).

    ``1/√σ`` of the ISA troposphere, 1 at or below sea level. About 1.103 at 2000 m, so that EAS2TAS² (ArduPlane's loiter and WP_RADIUS scale) is 1.22.
    """
    h = min(max(altitude_amsl_m, 0.0), ISA_TROPOPAUSE_M)
    sigma = (1.0 - ISA_LAPSE_PER_M * h) ** ISA_DENSITY_EXPONENT
    return 1.0 / math.sqrt(sigma)


class Firmware(Enum):
    """Whose turn anticipation and loiter behaviour a plane flies with."""

    ARDUPLANE = "arduplane"
    PX4 = "px4"

    @property
    def guidance(self) -> str:
        """Its path-following guidance, as legends name it: ``"ArduPlane L1"``, ``"PX4 NPFG"``."""
        return "PX4 NPFG" if self is Firmware.PX4 else "ArduPlane L1"


@dataclass(frozen=True)
class Airframe:
    """A vehicle's flight envelope and its firmware's navigation parameters.

    Attributes
    ----------
    kind
        Multicopter, fixed wing, VTOL (planned as a fixed wing between its transitions) or rover.
    firmware
        ArduPlane or PX4: whose turn anticipation and default radii apply.
    cruise_m_s
        Cruise airspeed, m/s (ArduPlane AIRSPEED_CRUISE 22; PX4 FW_AIRSPD_TRIM 15).
    max_bank_deg
        Bank limit for turns, degrees (ArduPlane ROLL_LIMIT_DEG 45 minus a margin; 30 here).
    wind_m_s
        Worst-case wind the route must allow for, m/s: turns are sized at airspeed + wind.
    wp_radius_m
        ArduPlane WP_RADIUS, metres (scaled by EAS2TAS²).
    l1_period_s, l1_damping
        ArduPlane NAVL1_PERIOD (s) and NAVL1_DAMPING.
    npfg_period_s
        PX4 NPFG_PERIOD, seconds.
    npfg_switch_m
        How early PX4 switches to the next waypoint on a straight-leg mission, metres.
    loiter_radius_m
        Default loiter radius, metres (ArduPlane WP_LOITER_RAD 60, PX4 NAV_LOITER_RAD 80);
        ``None``: the firmware's.
    climb_m_s, sink_m_s
        Climb and sink limits, m/s (ArduPlane TECS_CLMB_MAX 5 / TECS_SINK_MAX 5).
    glide_slope_deg
        Landing approach glide slope, degrees (PX4 FW_LND_ANG 5).
    altitude_amsl_m
        Altitude the radii are scaled at (EAS2TAS), metres above mean sea level.
    """

    kind: VehicleKind = VehicleKind.FIXED_WING
    firmware: Firmware = Firmware.ARDUPLANE
    cruise_m_s: float = 20.0
    max_bank_deg: float = 30.0
    wind_m_s: float = 0.0
    wp_radius_m: float = 90.0
    l1_period_s: float = 20.0
    l1_damping: float = 0.75
    npfg_period_s: float = 10.0
    npfg_switch_m: float = 70.0
    loiter_radius_m: float | None = None
    climb_m_s: float = 5.0
    sink_m_s: float = 5.0
    glide_slope_deg: float = 5.0
    altitude_amsl_m: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "cruise_m_s",
            "wp_radius_m",
            "l1_period_s",
            "l1_damping",
            "npfg_period_s",
            "npfg_switch_m",
            "climb_m_s",
            "sink_m_s",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v}")
        if not 0 < self.max_bank_deg < 90:
            raise ValueError(f"max bank must be in (0, 90) degrees, got {self.max_bank_deg}")
        if not (math.isfinite(self.wind_m_s) and 0 <= self.wind_m_s < self.cruise_m_s):
            raise ValueError(
                f"wind must be in [0, cruise airspeed {self.cruise_m_s:g}) m/s, got {self.wind_m_s}"
            )
        if not 0 < self.glide_slope_deg < 45:
            raise ValueError(f"glide slope must be in (0, 45) degrees, got {self.glide_slope_deg}")
        r = self.loiter_radius_m
        if r is not None and not (math.isfinite(r) and r > 0):
            raise ValueError(f"loiter radius must be a finite number > 0, got {r}")

    @classmethod
    def for_mav_type(cls, mav_type: int | None, firmware_type: int | None = None) -> Airframe:
        """The default airframe of a file's MAV_TYPE and MAV_AUTOPILOT (12 = PX4, else ArduPilot)."""
        fw = Firmware.PX4 if firmware_type == 12 else Firmware.ARDUPLANE
        return cls(kind=kind_of_mav_type(mav_type), firmware=fw)

    def with_options(self, **changes: object) -> Airframe:
        """A copy with some fields changed (checked again)."""
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def fixed_wing(self) -> bool:
        """Whether routes must be curvature-bounded (fixed wing, or VTOL in forward flight)."""
        return self.kind in (VehicleKind.FIXED_WING, VehicleKind.VTOL)

    @property
    def ground_speed_max_m_s(self) -> float:
        """Worst-case ground speed: true airspeed plus the wind, m/s."""
        return self.cruise_m_s * eas2tas(self.altitude_amsl_m) + self.wind_m_s

    @property
    def turn_radius_m(self) -> float:
        """Minimum turn radius ``(V + w)² / (g·tan φ)``, metres (71 m at 20 m/s, 30°, no wind)."""
        v = self.ground_speed_max_m_s
        return v * v / (G * math.tan(math.radians(self.max_bank_deg)))

    @property
    def scale2(self) -> float:
        """ArduPlane's EAS2TAS² at :attr:`altitude_amsl_m`."""
        return eas2tas(self.altitude_amsl_m) ** 2

    @property
    def l1_distance_m(self) -> float:
        """ArduPlane's L1 distance ``(1/π)·ζ·T·V`` at cruise ground speed, metres (95 m at 20 m/s)."""
        v = self.cruise_m_s * eas2tas(self.altitude_amsl_m)
        return self.l1_damping * self.l1_period_s * v / math.pi

    def loiter_radius(self, param_m: float = 0.0) -> float:
        """The radius a loiter is flown at, metres.

        ``param_m`` is the item's radius (its magnitude; 0: the firmware default). ArduPlane
        scales it by EAS2TAS² and never flies a circle tighter than the turn radius allows; PX4
        flies the radius given, or NAV_LOITER_RAD.
        """
        r = abs(param_m)
        if r <= 0:
            if self.loiter_radius_m is not None:
                r = self.loiter_radius_m
            else:
                r = 80.0 if self.firmware is Firmware.PX4 else 60.0
        if self.firmware is Firmware.ARDUPLANE:
            r *= self.scale2
        return max(r, self.turn_radius_m)

    def turn_lead_m(self, turn_deg: float, acceptance_m: float = 0.0) -> float:
        """How far before a waypoint the firmware starts the turn onto the next leg, metres.

        ArduPlane: ``min(WP_RADIUS·EAS2TAS², L1)``, scaled by ``turn/90°`` for turns under 90°;
        ``acceptance_m`` > 0 (a WAYPOINT's param2) replaces it. PX4: the larger of
        ``acceptance_m`` and the NPFG switch distance, whatever the turn.
        """
        turn = min(abs(turn_deg), 180.0)
        if self.firmware is Firmware.PX4:
            return max(acceptance_m, self.npfg_switch_m)
        if acceptance_m > 0:
            return acceptance_m
        lead = min(self.wp_radius_m * self.scale2, self.l1_distance_m)
        return lead * min(turn / 90.0, 1.0)
