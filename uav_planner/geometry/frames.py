"""WGS84 ⇄ local East-North-Up metres around an origin (pymap3d's exact ENU conversion).

x is east and y north, in metres; the conversion goes through ECEF on the WGS84 ellipsoid, so it
has no flat-earth error (a flat-earth projection is off by about 5 m at 2 km).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

from ..mission import LatLon

LOCAL_MAP_ORIGIN: tuple[float, float, float] = (47.397742, 8.545594, 488.0)
"""Nominal origin ``(lat, lon, h)`` of local-frame maps: PX4 SITL's default home (Zurich).

A local map's ``(0, 0)`` sits here, so that its paths can be written as lat/lon missions.
"""


@dataclass(frozen=True)
class LocalFrame:
    """A local ENU frame.

    Attributes
    ----------
    lat0, lon0
        Origin latitude and longitude, degrees.
    h0
        Origin ellipsoidal height, metres. Points are taken at this height.
    """

    lat0: float
    lon0: float
    h0: float = 0.0

    def to_local(self, latlon: ArrayLike) -> NDArray[np.float64]:
        """Convert ``(lat, lon)`` degrees (shape ``(..., 2)``) to ``(x east, y north)`` metres."""
        ll = np.asarray(latlon, dtype=np.float64)
        e, n, _ = pymap3d.geodetic2enu(
            ll[..., 0], ll[..., 1], self.h0, self.lat0, self.lon0, self.h0
        )
        return np.stack([np.asarray(e, dtype=np.float64), np.asarray(n, dtype=np.float64)], -1)

    def to_geo(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Convert ``(x east, y north)`` metres (shape ``(..., 2)``) to ``(lat, lon)`` degrees.

        The points are placed at the origin's ellipsoidal height, so that :meth:`to_local`
        inverts this exactly (to about 1e-9 m).
        """
        p = np.asarray(xy, dtype=np.float64)
        up = np.zeros(p.shape[:-1])
        # The tangent plane rises above the ellipsoid with distance; lower "up" until the point
        # is at h0 (the vertical derivative is ~1, so three steps reach float precision).
        for _ in range(3):
            lat, lon, h = pymap3d.enu2geodetic(
                p[..., 0], p[..., 1], up, self.lat0, self.lon0, self.h0
            )
            up = up - (np.asarray(h) - self.h0)
        return np.stack([np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)], -1)

    def point_to_local(self, point: LatLon) -> tuple[float, float]:
        """Convert one ``(lat, lon)`` in degrees to ``(x, y)`` metres."""
        x, y = self.to_local(np.asarray(point, dtype=np.float64))
        return float(x), float(y)
