"""A leg's altitude profile inside the height band, with climb and descent limits.

Along a leg cut into chords (:class:`~.model.GroundBounds`) the band at chord ``k`` is
``[upper_k + min_agl, lower_k + max_agl]`` metres AMSL. The vehicle flies straight (in altitude
too) between waypoints, so a profile whose vertices lie on chord ends keeps the band on a chord
when both of its ends do: each chord end must lie in the bands of the chords on either side.

:func:`feasible` propagates, forward from the start altitude and back from the end one, which
altitudes each chord end can hold within the climb and descent gradients (intervals, exact for
vertices on chord ends). :func:`fit` keeps the straight line when it lies inside, and otherwise
draws the profile with the fewest vertices it finds greedily: from each vertex, the longest
straight run that stays inside, aimed at the end altitude where it can be. Every vertex it
places lies in the feasible set, so the next run always exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .model import GroundBounds

_TOL_M = 1e-6
"""Rounding allowance on heights, metres."""


@dataclass(frozen=True)
class Infeasible:
    """Why no profile holds the band on a leg.

    Attributes
    ----------
    t
        Where along the leg, as a fraction 0–1.
    what
        The reason, a sentence fragment.
    """

    t: float
    what: str


def node_band(
    ground: GroundBounds, min_agl_m: float, max_agl_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lowest and highest altitude AMSL at each chord end, metres (both neighbours' bands)."""
    lo_c = ground.upper + min_agl_m
    hi_c = ground.lower + max_agl_m
    lo = np.maximum(np.append(lo_c, lo_c[-1]), np.insert(lo_c, 0, lo_c[0]))
    hi = np.minimum(np.append(hi_c, hi_c[-1]), np.insert(hi_c, 0, hi_c[0]))
    return lo, hi


def feasible(
    s: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    z0: float,
    z1: float,
    climb: float,
    descent: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | Infeasible:
    """The altitudes each chord end can hold, from ``z0`` at the start to ``z1`` at the end.

    Parameters
    ----------
    s
        ``(N + 1,)`` distances of the chord ends along the leg, metres.
    lo, hi
        The band at each chord end, metres AMSL (:func:`node_band`).
    z0, z1
        Start and end altitudes, metres AMSL.
    climb, descent
        Largest climb and descent gradients (metres per metre flown, both ≥ 0).

    Returns
    -------
    tuple of numpy.ndarray or Infeasible
        ``(f_lo, f_hi)`` per chord end, or where and why none exists.
    """
    n = len(s)
    bad = np.flatnonzero(lo > hi + _TOL_M)
    if len(bad):
        k = int(bad[0])
        return Infeasible(
            float(k / max(n - 1, 1)),
            f"the ground varies by more than the band allows ({lo[k] - hi[k]:.1f} m too much)",
        )
    f_lo, f_hi = np.empty(n), np.empty(n)
    a, b = z0, z0
    for k in range(n):
        if k:
            ds = s[k] - s[k - 1]
            a, b = a - descent * ds, b + climb * ds
        a, b = max(a, lo[k]), min(b, hi[k])
        if a > b + _TOL_M:
            return Infeasible(float(s[k] / s[-1]) if s[-1] else 0.0, _why(k == 0, z0, lo[k], hi[k]))
        f_lo[k], f_hi[k] = a, b
    a, b = z1, z1
    for k in range(n - 1, -1, -1):
        if k < n - 1:
            ds = s[k + 1] - s[k]
            a, b = a - climb * ds, b + descent * ds
        a, b = max(a, f_lo[k]), min(b, f_hi[k])
        if a > b + _TOL_M:
            return Infeasible(
                float(s[k] / s[-1]) if s[-1] else 1.0, _why(k == n - 1, z1, lo[k], hi[k])
            )
        f_lo[k], f_hi[k] = a, b
    return f_lo, f_hi


def _why(at_end: bool, z: float, lo: float, hi: float) -> str:
    if at_end and not lo - _TOL_M <= z <= hi + _TOL_M:
        return f"the altitude {z:.1f} m AMSL there leaves the band {lo:.1f}–{hi:.1f} m AMSL"
    return f"the climb and descent limits cannot keep the band {lo:.1f}–{hi:.1f} m AMSL"


def fit(
    s: NDArray[np.float64],
    f_lo: NDArray[np.float64],
    f_hi: NDArray[np.float64],
    z0: float,
    z1: float,
    climb: float,
    descent: float,
) -> list[tuple[int, float]]:
    """The profile's inner vertices ``(chord end index, altitude AMSL)``; ``[]``: straight.

    Parameters
    ----------
    s, z0, z1, climb, descent
        As :func:`feasible` has them.
    f_lo, f_hi
        Its result.
    """
    n = len(s) - 1
    length = s[-1]
    if length <= 0:
        return []
    line = z0 + (z1 - z0) * s / length
    slope = (z1 - z0) / length
    if -descent - 1e-12 <= slope <= climb + 1e-12 and bool(
        np.all((line >= f_lo - _TOL_M) & (line <= f_hi + _TOL_M))
    ):
        return []
    out: list[tuple[int, float]] = []
    i, zi = 0, z0
    while i < n:
        w_lo, w_hi = -descent, climb
        last, ok_lo, ok_hi = i, w_lo, w_hi
        for j in range(i + 1, n + 1):
            ds = s[j] - s[i]
            w_lo = max(w_lo, (f_lo[j] - _TOL_M - zi) / ds)
            w_hi = min(w_hi, (f_hi[j] + _TOL_M - zi) / ds)
            if w_lo > w_hi:
                break
            last, ok_lo, ok_hi = j, w_lo, w_hi
        if last == n:
            break
        if last == i:  # cannot happen from a feasible vertex; refuse rather than loop
            raise AssertionError("profile fit stalled at a feasible vertex")
        aim = (z1 - zi) / (length - s[i])
        g = min(max(aim, ok_lo), ok_hi)
        zi = zi + g * (s[last] - s[i])
        zi = min(max(zi, f_lo[last]), f_hi[last])
        out.append((last, zi))
        i = last
    return out


def altitudes(
    s: NDArray[np.float64], z0: float, z1: float, vertices: list[tuple[int, float]]
) -> NDArray[np.float64]:
    """The profile's altitude at each chord end, metres AMSL (linear between vertices)."""
    ks = [0, *(k for k, _ in vertices), len(s) - 1]
    zs = [z0, *(z for _, z in vertices), z1]
    return np.interp(s, s[ks], zs)
