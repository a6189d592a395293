"""Integral line-of-sight (ILOS) path following with waypoint switching.

Fossen 2021, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., 12.4.2
(ILOS, eqs. 12.108-12.110; also MSS ``ILOSpsi.m`` and colav-simulator ``guidances.py``):

    y_e       = -(x - x_k) sin(pi_h) + (y - y_k) cos(pi_h)        cross-track error (starboard +)
    psi_d     = pi_h - atan(Kp y_e + Ki y_int),  Kp = 1/Delta, Ki = kappa Kp
    dy_int/dt = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

written here in east/north with compass angles. The waypoint is switched when the along-track
distance to it falls below the acceptance radius. The integral state is reset on switching and
clamped (``kappa * y_int`` of 300 m covers a 20 deg crab angle at the 700 m lookahead). Everything
is plain float math: this runs every step (the baseline stack's steps without a radar scan run its
compiled twin in ``perstep.py``, checked against this form bit for bit).
"""

from __future__ import annotations

import math

from pytest_mass.interfaces import wrap_angle


class ILOSGuidance:
    """ILOS following of a polyline ``[(east, north), ...]``; call :meth:`update` every step."""

    def __init__(self, lookahead_m: float = 700.0, kappa: float = 2.0, acceptance_radius_m: float = 400.0,
                 y_int_limit_m: float = 150.0) -> None:
        self.lookahead_m = lookahead_m
        self.kappa = kappa
        self.acceptance_radius_m = acceptance_radius_m
        self.y_int_limit_m = y_int_limit_m
        self.waypoints: list[tuple[float, float]] = []
        self.index = 1  # current segment is waypoints[index-1] -> waypoints[index]
        self.y_int_m = 0.0
        self.cross_track_m = 0.0
        self.finished = False
        self._segments: list[tuple[float, ...] | None] = []
        self._segments_of: list[tuple[float, float]] | None = None  # the waypoint list the cache belongs to

    def set_path(self, waypoints: list[tuple[float, float]]) -> None:
        self.waypoints = [(float(e), float(n)) for e, n in waypoints]
        self.index = 1
        self.y_int_m = 0.0
        self.finished = len(self.waypoints) < 2

    def _segment(self, k: int) -> tuple[float, ...]:
        """Segment ``k`` (waypoints k-1 -> k): start, end, length, course and its sine and cosine (cached
        per waypoint list; the course terms are NaN for a zero-length segment)."""
        if self._segments_of is not self.waypoints:
            self._segments_of = self.waypoints
            self._segments = [None] * len(self.waypoints)
        seg_k = self._segments[k]
        if seg_k is None:
            wps = self.waypoints
            e0, n0 = wps[k - 1]
            e1, n1 = wps[k]
            de, dn = e1 - e0, n1 - n0
            seg = math.hypot(de, dn)
            if seg < 1e-9:
                seg_k = (e0, n0, e1, n1, seg, math.nan, math.nan, math.nan)
            else:
                seg_k = (e0, n0, e1, n1, seg, math.atan2(de, dn), de / seg, dn / seg)
            self._segments[k] = seg_k
        return seg_k

    def update(self, east_m: float, north_m: float, dt_s: float) -> float:
        """Desired heading (rad, compass) for the current position."""
        n_wp = len(self.waypoints)
        k = self.index
        e0, n0, e1, n1, seg, pi_h, sp, cp = self._segment(k)
        if seg < 1e-9:
            return wrap_angle(math.atan2(e1 - east_m, n1 - north_m), 0.0)
        re, rn = east_m - e0, north_m - n0
        along = rn * cp + re * sp
        while k < n_wp - 1 and seg - along < self.acceptance_radius_m:
            k += 1
            self.index = k
            self.y_int_m = 0.0
            e0, n0, e1, n1, seg, pi_h_k, sp_k, cp_k = self._segment(k)
            if seg < 1e-9:
                continue
            pi_h, sp, cp = pi_h_k, sp_k, cp_k
            re, rn = east_m - e0, north_m - n0
            along = rn * cp + re * sp
        if k == n_wp - 1 and along >= seg:
            self.finished = True
        y_e = -rn * sp + re * cp
        self.cross_track_m = y_e
        delta = self.lookahead_m
        kap = self.kappa
        yi = self.y_int_m
        yi += dt_s * delta * y_e / (delta * delta + (y_e + kap * yi) ** 2)
        lim = self.y_int_limit_m
        yi = lim if yi > lim else (-lim if yi < -lim else yi)
        self.y_int_m = yi
        return wrap_angle(pi_h - math.atan((y_e + kap * yi) / delta), 0.0)
