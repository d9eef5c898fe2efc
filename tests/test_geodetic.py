"""Geodesy against independent references: Vincenty's inverse formula on WGS-84 (written
out here) for pymap3d's local NED, the sphere arithmetic for ArduPilot's projection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sttlog.geodetic import ardupilot_ne, ardupilot_offset, geodetic_to_ned, ned_to_geodetic

A, F = 6_378_137.0, 1 / 298.257223563  # WGS-84


def vincenty(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Geodesic distance on WGS-84, m (Vincenty 1975, inverse problem)."""
    b = A * (1 - F)
    u1, u2 = math.atan((1 - F) * math.tan(math.radians(lat1))), \
        math.atan((1 - F) * math.tan(math.radians(lat2)))
    big_l = math.radians(lon2 - lon1)
    lam = big_l
    for _ in range(200):
        sl, cl = math.sin(lam), math.cos(lam)
        ss = math.hypot(math.cos(u2) * sl,
                        math.cos(u1) * math.sin(u2) - math.sin(u1) * math.cos(u2) * cl)
        cs = math.sin(u1) * math.sin(u2) + math.cos(u1) * math.cos(u2) * cl
        sigma = math.atan2(ss, cs)
        sa = math.cos(u1) * math.cos(u2) * sl / ss
        c2a = 1 - sa * sa
        c2m = cs - 2 * math.sin(u1) * math.sin(u2) / c2a if c2a else 0.0
        c = F / 16 * c2a * (4 + F * (4 - 3 * c2a))
        prev = lam
        lam = big_l + (1 - c) * F * sa * (sigma + c * ss * (c2m + c * cs * (-1 + 2 * c2m ** 2)))
        if abs(lam - prev) < 1e-14:
            break
    u_sq = c2a * (A * A - b * b) / (b * b)
    ka = 1 + u_sq / 16384 * (4096 + u_sq * (-768 + u_sq * (320 - 175 * u_sq)))
    kb = u_sq / 1024 * (256 + u_sq * (-128 + u_sq * (74 - 47 * u_sq)))
    ds = kb * ss * (c2m + kb / 4 * (cs * (-1 + 2 * c2m ** 2)
                                    - kb / 6 * c2m * (-3 + 4 * ss ** 2) * (-3 + 4 * c2m ** 2)))
    return b * ka * (sigma - ds)


def test_one_arc_minute_of_latitude_at_47_north_is_the_geodesic():
    ref = vincenty(47.0, 8.0, 47.0 + 1 / 60, 8.0)
    assert 1852.0 < ref < 1853.0  # a nautical mile, near enough, at 47 deg
    n, e, _ = geodetic_to_ned(47.0 + 1 / 60, 8.0, 0.0, 47.0, 8.0, 0.0)
    # a tangent plane and the arc differ by L^3 / (6 R^2) = 2.5e-5 m over 1.85 km
    assert float(n) == pytest.approx(ref, abs=1e-3)
    assert abs(float(e)) < 1e-6


@pytest.mark.parametrize(("dlat", "dlon"), [(0.0, 1 / 60), (0.01, -0.02), (-0.03, 0.005)])
def test_horizontal_distance_matches_vincenty(dlat, dlon):
    lat0, lon0 = -35.363261, 149.165230
    n, e, _ = geodetic_to_ned(lat0 + dlat, lon0 + dlon, 0.0, lat0, lon0, 0.0)
    ref = vincenty(lat0, lon0, lat0 + dlat, lon0 + dlon)
    # the chord in the tangent plane is shorter than the geodesic by ~L^3 / (24 R^2) and
    # the plane drops away from the ellipsoid: a few mm over 3.5 km
    assert math.hypot(float(n), float(e)) == pytest.approx(ref, rel=2e-6)
    lat, lon, alt = ned_to_geodetic(n, e, _, lat0, lon0, 0.0)
    assert (float(lat), float(lon)) == pytest.approx((lat0 + dlat, lon0 + dlon), abs=1e-9)
    assert abs(float(alt)) < 1e-6


def test_ardupilot_projection_is_its_sphere_of_6378100_m():
    # 1 arc-minute of latitude on a sphere of radius 6378100 m: R * pi / 180 / 60
    n, e = ardupilot_ne(np.array([47.0 + 1 / 60]), np.array([8.0]), 47.0, 8.0)
    assert float(n[0]) == pytest.approx(6_378_100.0 * math.pi / 180 / 60, abs=1e-6)
    assert float(e[0]) == 0.0
    # longitude scaled by the cosine of the mean latitude (here the latitude itself)
    n, e = ardupilot_ne(np.array([47.0]), np.array([8.0 + 1 / 60]), 47.0, 8.0)
    assert float(e[0]) == pytest.approx(6_378_100.0 * math.pi / 180 / 60
                                        * math.cos(math.radians(47.0)), abs=1e-6)
    # it differs from WGS-84 by the ratio of the radii of curvature (0.34 % north at 35 S)
    wn, _, _ = geodetic_to_ned(-35.0 + 0.01, 149.0, 0.0, -35.0, 149.0, 0.0)
    an, _ = ardupilot_ne(np.array([-35.0 + 0.01]), np.array([149.0]), -35.0, 149.0)
    assert float(an[0]) / float(wn) - 1 == pytest.approx(0.0034, abs=2e-4)


def test_ardupilot_offset_inverts_the_projection():
    north, east = np.array([0.0, 1200.0, -850.0, 40_000.0]), np.array([0.0, -640.0, 2e3, 3e4])
    lat, lon = ardupilot_offset(north, east, -35.363261, 179.99)  # across the antimeridian
    assert lon[3] < -179.0
    n, e = ardupilot_ne(lat, lon, -35.363261, 179.99)
    np.testing.assert_allclose(n, north, atol=1e-6)
    np.testing.assert_allclose(e, east, atol=1e-6)
