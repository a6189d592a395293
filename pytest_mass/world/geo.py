"""Geodesy: a local east-north metric frame around a geodetic origin.

Modelled: the transverse Mercator projection of the WGS84 ellipsoid (a = 6378137 m,
f = 1/298.257223563) with scale factor 1 on the central meridian through the origin, shifted so the
origin is (0, 0). This is the projection PROJ calls ``+proj=tmerc`` (Poder/Engsager "extended"
algorithm). It is computed here with Krüger's series in the third flattening n to 4th order
(Karney, C. F. F. (2011), "Transverse Mercator with an accuracy of a few nanometers", J. Geodesy 85,
475-485, eqs. 35-36; the same series as in PROJ ``tmerc``), so scalars and arrays go through plain
NumPy without a PROJ round trip.

Accuracy: the truncated series is good to well under a millimetre within 500 km of the origin; the
test suite checks it against PROJ (``rasterio.warp.transform`` with ``+proj=tmerc``) to 1 mm for
points within 60 km and the forward/inverse round trip to 1e-6 m. Local east/north are grid
coordinates on the projection: the grid scale error ``k - 1 ~ (east / R)^2 / 2`` is 1.2e-6 at
10 km and 4.4e-5 at 60 km east or west of the origin, and grid north departs from true north by
the meridian convergence ``~ east / R * tan(lat)`` (0.05 deg at 10 km east at 33.7 N). Both are far
below what the harness resolves.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pytest_mass.interfaces import wrap_angle

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563

_N = WGS84_F / (2.0 - WGS84_F)  # third flattening
_N2, _N3, _N4 = _N**2, _N**3, _N**4
# Rectifying radius A (Karney 2011 eq. 14) with k0 = 1.
_A_M = WGS84_A_M / (1.0 + _N) * (1.0 + _N2 / 4.0 + _N4 / 64.0)
# Krüger series coefficients (Karney 2011 eqs. 35 and 36), 4th order in n.
_ALPHA = (
    _N / 2 - 2 * _N2 / 3 + 5 * _N3 / 16 + 41 * _N4 / 180,
    13 * _N2 / 48 - 3 * _N3 / 5 + 557 * _N4 / 1440,
    61 * _N3 / 240 - 103 * _N4 / 140,
    49561 * _N4 / 161280,
)
_BETA = (
    _N / 2 - 2 * _N2 / 3 + 37 * _N3 / 96 - _N4 / 360,
    _N2 / 48 + _N3 / 15 - 437 * _N4 / 1440,
    17 * _N3 / 480 - 37 * _N4 / 840,
    4397 * _N4 / 161280,
)
_E = math.sqrt(WGS84_F * (2.0 - WGS84_F))  # first eccentricity


def _tm_forward(lat_rad: np.ndarray, dlon_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Transverse Mercator (k0 = 1) of latitude and longitude from the central meridian."""
    sin_lat = np.sin(lat_rad)
    # Conformal latitude via tau' (Karney 2011 eq. 7, in the sinh/atanh form).
    t = np.sinh(np.arctanh(sin_lat) - _E * np.arctanh(_E * sin_lat))
    xi_p = np.arctan2(t, np.cos(dlon_rad))
    eta_p = np.arctanh(np.sin(dlon_rad) / np.sqrt(1.0 + t * t))
    xi = xi_p.copy()
    eta = eta_p.copy()
    for j, a in enumerate(_ALPHA, start=1):
        xi += a * np.sin(2 * j * xi_p) * np.cosh(2 * j * eta_p)
        eta += a * np.cos(2 * j * xi_p) * np.sinh(2 * j * eta_p)
    return _A_M * eta, _A_M * xi


def _tm_inverse(x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`_tm_forward`: (lat_rad, dlon_rad) from projected (x, y), vectorised."""
    xi = y_m / _A_M
    eta = x_m / _A_M
    xi_p, eta_p = xi, eta
    for j, b in enumerate(_BETA, start=1):
        xi_p = xi_p - b * np.sin(2 * j * xi) * np.cosh(2 * j * eta)
        eta_p = eta_p - b * np.cos(2 * j * xi) * np.sinh(2 * j * eta)
    sinh_eta = np.sinh(eta_p)
    cos_xi = np.cos(xi_p)
    # tau' = tan(conformal latitude); solve tau from tau' by Newton (Karney 2011 eqs. 19-21).
    tau_p = np.sin(xi_p) / np.sqrt(sinh_eta**2 + cos_xi**2)
    dlon = np.arctan2(sinh_eta, cos_xi)
    tau = tau_p
    e2 = _E * _E
    for _ in range(4):
        s = np.sqrt(1.0 + tau * tau)
        sig = np.sinh(_E * np.arctanh(_E * tau / s))
        tau_i = tau * np.sqrt(1.0 + sig * sig) - sig * s
        dtau = (tau_p - tau_i) / np.sqrt(1.0 + tau_i * tau_i) * (1.0 + (1.0 - e2) * tau * tau) / (
            (1.0 - e2) * s)
        tau = tau + dtau
    return np.arctan(tau), dlon


_B1, _B2, _B3, _B4 = _BETA


@njit(cache=True)
def lonlat_point(x_m, y_m, lon0_rad, two):
    """(lon_deg, lat_deg) of one projected point (x, y) on the central meridian ``lon0_rad``: :func:`_tm_inverse`
    compiled for one point in libm arithmetic (CPython's ``math`` functions; per-report callers such as the AIS
    receiver). ``two`` is 2.0 passed at run time, so that ``v ** two`` stays libm's pow as CPython's ``v ** 2``
    is (LLVM would fold a constant 2 into ``v * v``, which differs from pow on about 0.1 % of inputs). Within
    a few ulp of the array version (libm vs NumPy's SIMD ``sinh``/``atan``; PROJ-checked in the tests)."""
    xi = y_m / _A_M
    eta = x_m / _A_M
    xi_p, eta_p = xi, eta
    j = 1
    for b in (_B1, _B2, _B3, _B4):
        xi_p = xi_p - b * math.sin(2 * j * xi) * math.cosh(2 * j * eta)
        eta_p = eta_p - b * math.cos(2 * j * xi) * math.sinh(2 * j * eta)
        j += 1
    sinh_eta = math.sinh(eta_p)
    cos_xi = math.cos(xi_p)
    tau_p = math.sin(xi_p) / math.sqrt(sinh_eta ** two + cos_xi ** two)
    dlon = math.atan2(sinh_eta, cos_xi)
    tau = tau_p
    e2 = _E * _E
    for _ in range(4):
        s = math.sqrt(1.0 + tau * tau)
        sig = math.sinh(_E * math.atanh(_E * tau / s))
        tau_i = tau * math.sqrt(1.0 + sig * sig) - sig * s
        dtau = (tau_p - tau_i) / math.sqrt(1.0 + tau_i * tau_i) * (1.0 + (1.0 - e2) * tau * tau) / ((1.0 - e2) * s)
        tau = tau + dtau
    return math.degrees(dlon + lon0_rad), math.degrees(math.atan(tau))


class LocalFrame:
    """Local east-north frame in metres around ``(lat0_deg, lon0_deg)`` on WGS84.

    Transverse Mercator with its central meridian through the origin, scale 1 there, origin at
    (0, 0) (see the module docstring for the accuracy). Vectorised over NumPy arrays; scalars in
    give 0-d arrays out.
    """

    __slots__ = ("lat0_deg", "lon0_deg", "_lon0_rad", "_y0_m")

    def __init__(self, lat0_deg: float, lon0_deg: float) -> None:
        lat0 = float(lat0_deg)
        lon0 = float(lon0_deg)
        if not (math.isfinite(lat0) and math.isfinite(lon0)) or abs(lat0) > 89.0 or abs(lon0) > 360.0:
            raise ValueError(f"LocalFrame origin must be a finite lat in [-89, 89] deg and lon, got "
                             f"({lat0_deg}, {lon0_deg})")
        self.lat0_deg = lat0
        self.lon0_deg = lon0
        self._lon0_rad = math.radians(lon0)
        _, y0 = _tm_forward(np.array(math.radians(lat0)), np.array(0.0))
        self._y0_m = float(y0)

    def to_local(self, lon_deg: np.ndarray | float, lat_deg: np.ndarray | float
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(east_m, north_m) of geodetic longitude/latitude in degrees (vectorised)."""
        lon = np.radians(np.asarray(lon_deg, dtype=float)) - self._lon0_rad
        lon = wrap_angle(lon)
        lat = np.radians(np.asarray(lat_deg, dtype=float))
        x, y = _tm_forward(lat, lon)
        return x, y - self._y0_m

    def to_lonlat(self, east_m: np.ndarray | float, north_m: np.ndarray | float
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(lon_deg, lat_deg) of local east/north metres (vectorised)."""
        x = np.asarray(east_m, dtype=float)
        y = np.asarray(north_m, dtype=float) + self._y0_m
        lat, dlon = _tm_inverse(x, y)
        return np.degrees(dlon + self._lon0_rad), np.degrees(lat)

    def to_lonlat_point(self, east_m: float, north_m: float) -> tuple[float, float]:
        """(lon_deg, lat_deg) of one local point as floats (:func:`lonlat_point`, compiled, for per-report
        callers such as the AIS receiver); within a few ulp of :meth:`to_lonlat` (PROJ-checked in the tests)."""
        return lonlat_point(float(east_m), float(north_m) + self._y0_m, self._lon0_rad, 2.0)

    def proj4(self) -> str:
        """The equivalent PROJ string (for rasterio / GDAL reprojection into this frame)."""
        return (f"+proj=tmerc +lat_0={self.lat0_deg!r} +lon_0={self.lon0_deg!r} +k=1 +x_0=0 +y_0=0 "
                "+ellps=WGS84 +units=m +no_defs")

    def __repr__(self) -> str:
        return f"LocalFrame(lat0_deg={self.lat0_deg!r}, lon0_deg={self.lon0_deg!r})"

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, LocalFrame) and self.lat0_deg == other.lat0_deg
                and self.lon0_deg == other.lon0_deg)

    def __hash__(self) -> int:
        return hash((self.lat0_deg, self.lon0_deg))
