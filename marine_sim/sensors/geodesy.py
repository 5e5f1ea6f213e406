"""WGS-84 geodesy: the simulator's local NED frame <-> geodetic latitude, longitude, altitude.

Method (exact, no flat-Earth approximation): the NED origin is a geodetic point
(lat0, lon0, h0); a NED offset is rotated into ECEF with the standard local-tangent-plane
rotation at (lat0, lon0), added to the origin's ECEF position, and converted back to geodetic
coordinates by Bowring's iteration (sub-millimetre after 3 iterations at any height a vehicle
reaches).  Ellipsoid: WGS-84, a = 6378137 m, f = 1/298.257223563 (NIMA TR8350.2, Table 3.1).
Altitudes are heights above the ellipsoid, positive up (NED z = -altitude change); no geoid
model, so "MSL" consumers see the same number.

Near the origin this reduces to the familiar tangent-plane form
``dlat = dN / (M + h)``, ``dlon = dE / ((N + h) cos lat)`` with the meridian radius
``M = a (1 - e^2) / (1 - e^2 sin^2 lat)^1.5`` and prime-vertical radius
``N = a / sqrt(1 - e^2 sin^2 lat)`` (:func:`meridian_radius`, :func:`prime_vertical_radius`).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

WGS84_A = 6378137.0                      # semi-major axis [m]
WGS84_F = 1.0 / 298.257223563            # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)     # first eccentricity squared
WGS84_B = WGS84_A * (1.0 - WGS84_F)      # semi-minor axis [m]
_EP2 = WGS84_E2 / (1.0 - WGS84_E2)       # second eccentricity squared


@dataclass(frozen=True)
class GeodeticOrigin:
    """Geodetic position of the NED origin: latitude, longitude [deg], ellipsoidal height [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self):
        if not (-90.0 <= self.lat_deg <= 90.0) or not (-180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"geodetic origin out of range: lat {self.lat_deg} deg (|lat| <= 90),"
                             f" lon {self.lon_deg} deg (|lon| <= 180)")


def meridian_radius(lat_rad: float) -> float:
    """WGS-84 meridian radius of curvature M [m] at geodetic latitude ``lat_rad``."""
    s2 = math.sin(lat_rad) ** 2
    return WGS84_A * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s2) ** 1.5


def prime_vertical_radius(lat_rad: float) -> float:
    """WGS-84 prime-vertical radius of curvature N [m] at geodetic latitude ``lat_rad``."""
    return WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat_rad) ** 2)


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
    """ECEF position [m] of a geodetic point (WGS-84)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = prime_vertical_radius(lat)
    c = (n + alt_m) * math.cos(lat)
    return np.array([c * math.cos(lon), c * math.sin(lon),
                     (n * (1.0 - WGS84_E2) + alt_m) * math.sin(lat)])


def ecef_to_geodetic(ecef) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_m) of an ECEF point [m]: Bowring's iteration on the parametric
    latitude (three passes; converges far below a millimetre outside the Earth's core)."""
    x, y, z = ecef.tolist() if isinstance(ecef, np.ndarray) else (float(v) for v in ecef)
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    beta = math.atan2(z, p * (1.0 - WGS84_F))
    lat = 0.0
    for _ in range(3):
        lat = math.atan2(z + _EP2 * WGS84_B * math.sin(beta) ** 3,
                         p - WGS84_E2 * WGS84_A * math.cos(beta) ** 3)
        beta = math.atan2((1.0 - WGS84_F) * math.sin(lat), math.cos(lat))
    n = prime_vertical_radius(lat)
    if abs(lat) < math.radians(80.0):
        alt = p / math.cos(lat) - n
    else:   # near the poles use the z form (cos lat -> 0)
        alt = z / math.sin(lat) - n * (1.0 - WGS84_E2)
    return math.degrees(lat), math.degrees(lon), alt


def ned_to_ecef_rotation(lat_deg: float, lon_deg: float) -> np.ndarray:
    """R (3x3) with ``d_ecef = R d_ned`` at the geodetic point (lat, lon)."""
    sl, cl = math.sin(math.radians(lat_deg)), math.cos(math.radians(lat_deg))
    so, co = math.sin(math.radians(lon_deg)), math.cos(math.radians(lon_deg))
    return np.array([[-sl * co, -so, -cl * co],
                     [-sl * so, co, -cl * so],
                     [cl, 0.0, -sl]])


def ned_to_geodetic(origin: GeodeticOrigin, ned) -> tuple[float, float, float]:
    """Geodetic (lat_deg, lon_deg, alt_m) of the point ``ned`` [m] (north, east, down) of the
    local NED frame anchored at ``origin``; exact NED -> ECEF -> geodetic (module docstring)."""
    d = np.asarray(ned, dtype=float)
    origin_ecef, rotation = _origin_frame(origin.lat_deg, origin.lon_deg, origin.alt_m)
    ecef = origin_ecef + rotation @ d
    return ecef_to_geodetic(ecef)


@functools.lru_cache(maxsize=8)
def _origin_frame(lat_deg: float, lon_deg: float, alt_m: float):
    """(ECEF position, NED -> ECEF rotation) of an origin, computed once per origin (the PX4
    link converts every ground-truth frame); read-only arrays, as they are shared."""
    ecef, rotation = geodetic_to_ecef(lat_deg, lon_deg, alt_m), ned_to_ecef_rotation(lat_deg,
                                                                                      lon_deg)
    ecef.flags.writeable = rotation.flags.writeable = False
    return ecef, rotation


def geodetic_to_ned(origin: GeodeticOrigin, lat_deg: float, lon_deg: float,
                    alt_m: float) -> np.ndarray:
    """NED position [m] (3,) of a geodetic point relative to ``origin`` (inverse of
    :func:`ned_to_geodetic`)."""
    d = (geodetic_to_ecef(lat_deg, lon_deg, alt_m)
         - geodetic_to_ecef(origin.lat_deg, origin.lon_deg, origin.alt_m))
    return ned_to_ecef_rotation(origin.lat_deg, origin.lon_deg).T @ d


# IGRF-13 degree-1 (dipole) Gauss coefficients for epoch 2020.0 [nT]
IGRF2020_DIPOLE_NT = (-29404.8, -1450.9, 4652.5)          # g10, g11, h11


def dipole_field(lat_deg: float, lon_deg: float, coefficients=IGRF2020_DIPOLE_NT) -> tuple:
    """The Earth's field at the surface at geodetic (lat, lon) [deg] from a centred, tilted
    dipole (IGRF-13 2020 degree-1 terms by default): (intensity [T], inclination [rad, down
    positive], declination [rad, east of true north]).

    B0 = sqrt(g10^2 + g11^2 + h11^2); the boreal geomagnetic pole is at colatitude
    acos(-g10 / B0), longitude atan2(-h11, -g11) (80.59 N, 72.68 W for 2020). With the
    geomagnetic latitude phi_m of the site: |B| = B0 sqrt(1 + 3 sin^2 phi_m), tan I = 2 tan
    phi_m, and the horizontal field points along the great circle to that pole. A first-order
    model: the real field departs from it, by some 20 deg in declination at places (use
    intensity/inclination/declination from a table such as the WMM for a given site)."""
    g10, g11, h11 = coefficients
    b0 = math.sqrt(g10 * g10 + g11 * g11 + h11 * h11) * 1e-9
    lat_p = math.pi / 2 - math.acos(-g10 * 1e-9 / b0)
    lon_p = math.atan2(-h11, -g11)
    lat, dlon = math.radians(lat_deg), lon_p - math.radians(lon_deg)
    sin_m = (math.sin(lat) * math.sin(lat_p)
             + math.cos(lat) * math.cos(lat_p) * math.cos(dlon))
    lat_m = math.asin(max(-1.0, min(1.0, sin_m)))
    intensity = b0 * math.sqrt(1.0 + 3.0 * sin_m * sin_m)
    inclination = math.atan2(2.0 * math.sin(lat_m), math.cos(lat_m))
    declination = math.atan2(math.sin(dlon) * math.cos(lat_p),
                             math.cos(lat) * math.sin(lat_p)
                             - math.sin(lat) * math.cos(lat_p) * math.cos(dlon))
    return intensity, inclination, declination

