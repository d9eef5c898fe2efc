"""Geodesy in one module: latitude/longitude(/altitude) <-> local north/east(/down).

- :func:`project` / :func:`reproject`: PX4's own local projection (``lib/geo``
  map_projection), azimuthal equidistant about the reference point (``ref_lat``,
  ``ref_lon`` of vehicle_local_position), Earth radius 6371000 m, as PX4 computes its
  local x (north) and y (east): used where a PX4 log's local frame must be matched.
- :func:`geodetic_to_ned` (and its inverse :func:`ned_to_geodetic`): WGS-84 to local NED
  about an origin (pymap3d), for every other
  source (ArduPilot's EKF origin, MAVROS home).

Frame rotations are :mod:`sttlog.frames`; this module is geodesy only.
"""

from __future__ import annotations

import numpy as np

EARTH_RADIUS = 6_371_000.0  # m, CONSTANTS_RADIUS_OF_EARTH


def project(lat_deg: np.ndarray, lon_deg: np.ndarray, ref_lat_deg: float,
            ref_lon_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Latitude/longitude (deg) -> local (north, east), m."""
    lat, lon = np.radians(np.asarray(lat_deg, float)), np.radians(np.asarray(lon_deg, float))
    rlat, rlon = np.radians(ref_lat_deg), np.radians(ref_lon_deg)
    cos_d = np.cos(lon - rlon)
    arg = np.clip(np.sin(rlat) * np.sin(lat) + np.cos(rlat) * np.cos(lat) * cos_d, -1.0, 1.0)
    c = np.arccos(arg)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(np.abs(c) > 0, c / np.sin(c), 1.0)
    north = k * (np.cos(rlat) * np.sin(lat) - np.sin(rlat) * np.cos(lat) * cos_d) * EARTH_RADIUS
    east = k * np.cos(lat) * np.sin(lon - rlon) * EARTH_RADIUS
    return north, east


def reproject(north: np.ndarray, east: np.ndarray, ref_lat_deg: float,
              ref_lon_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Local (north, east), m -> latitude/longitude (deg): the inverse of :func:`project`."""
    x, y = np.asarray(north, float) / EARTH_RADIUS, np.asarray(east, float) / EARTH_RADIUS
    rlat, rlon = np.radians(ref_lat_deg), np.radians(ref_lon_deg)
    c = np.hypot(x, y)
    sin_c, cos_c = np.sin(c), np.cos(c)
    with np.errstate(invalid="ignore", divide="ignore"):
        lat = np.where(c > 0, np.arcsin(np.clip(cos_c * np.sin(rlat)
                                                + x * sin_c * np.cos(rlat) / np.where(c > 0, c, 1),
                                                -1, 1)), rlat)
        lon = np.where(c > 0, rlon + np.arctan2(y * sin_c, c * np.cos(rlat) * cos_c
                                                - x * np.sin(rlat) * sin_c), rlon)
    return np.degrees(lat), np.degrees(lon)


def geodetic_to_ned(lat_deg: np.ndarray, lon_deg: np.ndarray, alt_m: np.ndarray,
                    lat0_deg: float, lon0_deg: float, alt0_m: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS-84 latitude, longitude (deg) and ellipsoidal altitude (m) -> local NED about an
    origin (north, east, down, m), on pymap3d's ``geodetic2ned``.

    For the logs of autopilots that do not define their own projection (ArduPilot's EKF
    origin, MAVROS home): the paper's x, y are the returned north, east.
    """
    import pymap3d

    n, e, d = pymap3d.geodetic2ned(np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                                   np.asarray(alt_m, float), lat0_deg, lon0_deg, alt0_m)
    return np.asarray(n, float), np.asarray(e, float), np.asarray(d, float)


def ned_to_geodetic(north_m: np.ndarray, east_m: np.ndarray, down_m: np.ndarray,
                    lat0_deg: float, lon0_deg: float, alt0_m: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED about an origin (m) -> WGS-84 latitude, longitude (deg) and ellipsoidal
    altitude (m): the inverse of :func:`geodetic_to_ned` (pymap3d ``ned2geodetic``)."""
    import pymap3d

    lat, lon, alt = pymap3d.ned2geodetic(np.asarray(north_m, float), np.asarray(east_m, float),
                                         np.asarray(down_m, float), lat0_deg, lon0_deg, alt0_m)
    return np.asarray(lat, float), np.asarray(lon, float), np.asarray(alt, float)
