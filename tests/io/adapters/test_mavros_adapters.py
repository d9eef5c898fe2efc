"""MAVROS adapters on hand-built columns: the mission's geo reference against hand-worked
WGS-84 values, PWM and normalized rudders, errors that name the setting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sttlog.errors import LogError
from sttlog.geodetic import ned_to_geodetic
from sttlog.io.adapters.base import RoleSignal
from sttlog.io.adapters.mavros import (
    ACTUATOR,
    RCOUT,
    TABLE,
    WPLIST,
    georeference,
    surface_mapping,
)
from sttlog.io.columns import Ragged, TopicColumns
from sttlog.io.config import ReadConfig

A, E2 = 6378137.0, 6.69437999014e-3  # WGS-84 semi-major axis, first eccentricity squared
LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0


def _sig(role: str, values: dict[str, np.ndarray], t: np.ndarray | None = None,
         topic: str = "/t") -> RoleSignal:
    n = len(next(iter(values.values())))
    t = np.arange(n, dtype=np.int64) * 100_000_000 if t is None else t
    return RoleSignal(role, topic, "", t, t, "header",
                      {k: np.asarray(v, float) for k, v in values.items()})


def _mission(lat: list[float], lon: list[float], alt: float = 0.0, rel: float = 1.0
             ) -> RoleSignal:
    n = len(lat)
    return _sig("waypoints", {"x": np.full(n, np.nan), "y": np.full(n, np.nan), "lat": lat,
                              "lon": lon, "alt": np.full(n, alt),
                              "relative_alt": np.full(n, rel)})


def _home(north: float, east: float) -> RoleSignal:
    return _sig("home", {"lat": [LAT0], "lon": [LON0], "alt": [ALT0], "x": [north],
                         "y": [east]})


def test_home_reference_against_the_ellipsoid_radii():
    """0.001 deg north of home is (M + h) * 0.001 deg, 0.001 deg east (N + h) cos(lat) *
    0.001 deg (meridional and prime-vertical radii of WGS-84, h the height of both above the
    ellipsoid), plus home's local position; second-order terms are below 1 mm here."""
    phi = math.radians(LAT0)
    m = A * (1 - E2) / (1 - E2 * math.sin(phi) ** 2) ** 1.5 + ALT0
    nv = A / math.sqrt(1 - E2 * math.sin(phi) ** 2) + ALT0
    d = math.radians(0.001)
    wp = _mission([LAT0 + 0.001, LAT0], [LON0, LON0 + 0.001])
    got = georeference(wp, _home(-7.0, 12.0), None, _sig("pose", {"x": [0.0], "y": [0.0]}))
    np.testing.assert_allclose(got.values["x"], [-7.0 + m * d, -7.0], atol=2e-3)
    np.testing.assert_allclose(got.values["y"], [12.0, 12.0 + nv * math.cos(phi) * d],
                               atol=2e-3)
    assert any("home position" in n for n in got.notes)


def test_ardupilot_item_zero_at_home_is_dropped():
    wp = _mission([LAT0, LAT0 + 0.001], [LON0, LON0])
    got = georeference(wp, _home(3.0, 4.0), None, _sig("pose", {"x": [0.0], "y": [0.0]}))
    assert len(got.values["x"]) == 1 and got.values["x"][0] > 100
    assert any("mission item 0" in n for n in got.notes)


def test_without_home_the_fixes_paired_with_the_pose_give_the_offset():
    """The local origin is 30 m north, 50 m west of the first fix: recovered from the pairs."""
    t = np.arange(50, dtype=np.int64) * 200_000_000
    px, py = 30.0 + 2.0 * np.arange(50), -50.0 + 1.0 * np.arange(50)  # the local track
    lat, lon, _ = ned_to_geodetic(px - 30.0, py + 50.0, np.zeros(50), LAT0, LON0, ALT0)
    fix = _sig("global", {"lat": lat, "lon": lon, "alt": np.full(50, ALT0)}, t, "/fix")
    pose = _sig("pose", {"x": px, "y": py}, t)
    wlat, wlon, _ = ned_to_geodetic(np.array([200.0]), np.array([-100.0]), np.zeros(1),
                                    LAT0, LON0, ALT0)
    # an absolute (AMSL-frame) altitude, that of the fixes
    got = georeference(_mission(list(wlat), list(wlon), alt=ALT0, rel=0.0), None, fix, pose)
    np.testing.assert_allclose([got.values["x"][0], got.values["y"][0]], [230.0, -150.0],
                               atol=1e-6)
    assert any("50 fixes paired" in n for n in got.notes)


def test_a_lat_lon_mission_without_any_reference_says_what_to_add():
    with pytest.raises(LogError, match=r"no home position.*no NavSatFix.*\[topics\] home"):
        georeference(_mission([LAT0], [LON0]), None, None, _sig("pose", {"x": [0.0],
                                                                        "y": [0.0]}))


def _wplist(cmds: list[int], frames: list[int], xs: list[float], ys: list[float]
            ) -> TopicColumns:
    n = len(cmds)
    offs = np.array([0, n], dtype=np.int64)
    arrays = {f"waypoints[].{k}": Ragged(np.asarray(v, float), offs)
              for k, v in (("frame", frames), ("command", cmds), ("x_lat", xs),
                           ("y_long", ys), ("z_alt", [50.0] * n))}
    return TopicColumns("/mavros/mission/waypoints", WPLIST, np.array([5]), arrays)


def test_mission_keeps_nav_waypoints_and_reads_local_frames():
    # takeoff, a global waypoint, a LOCAL_NED one (x north), a LOCAL_ENU one (x east), RTL
    c = _wplist([22, 16, 16, 16, 20], [3, 3, 1, 4, 2], [LAT0, LAT0, 10.0, 10.0, 0.0],
                [LON0, LON0, 20.0, 20.0, 0.0])
    sig = TABLE[("waypoints", WPLIST)].convert(c, ReadConfig(), "waypoints")
    np.testing.assert_allclose(sig.values["x"][1:], [10.0, 20.0])
    np.testing.assert_allclose(sig.values["y"][1:], [20.0, 10.0])
    assert np.isnan(sig.values["x"][0]) and sig.values["lat"][0] == LAT0
    assert "commands [20, 22]" in " ".join(sig.notes)


def _rudder(schema: str, name: str, rows: list[list[float]], groups: list[int] | None = None
            ) -> TopicColumns:
    n = len(rows)
    lens = [len(r) for r in rows]
    arrays = {"header.stamp.sec": np.arange(n), "header.stamp.nanosec": np.zeros(n, int),
              name: Ragged(np.concatenate([np.asarray(r, float) for r in rows]),
                           np.concatenate([[0], np.cumsum(lens)]).astype(np.int64))}
    if groups is not None:
        arrays["group_mix"] = np.asarray(groups)
    return TopicColumns("/r", schema, np.arange(n, dtype=np.int64), arrays)


PWM = ReadConfig(servo_index=1, full_throw=0.4, pwm_min=1100, pwm_max=1900, pwm_trim=1520)


def test_rc_out_pwm_about_the_trim_and_unused_channels():
    c = _rudder(RCOUT, "channels", [[1500, 1900], [1500, 1100], [1500, 1520], [1500, 1710],
                                    [1500, 0], [1500]])
    sig = TABLE[("rudder", RCOUT)].convert(c, PWM, "rudder")
    # 1900 -> +1, 1100 -> -1, trim -> 0, 1710 -> (1710-1520)/380 = 0.5; 0 unused; short: NaN
    np.testing.assert_allclose(sig.values["delta_r"], [0.4, -0.4, 0.0, 0.2, np.nan, np.nan])
    rev = TABLE[("rudder", RCOUT)].convert(c, ReadConfig(**{**PWM.__dict__,
                                                            "servo_reversed": True}), "rudder")
    np.testing.assert_allclose(rev.values["delta_r"][:4], [-0.4, 0.4, 0.0, -0.2])


def test_actuator_control_keeps_mixer_group_zero():
    c = _rudder(ACTUATOR, "controls", [[0, 0.5], [0, -0.9], [0, 0.25]], groups=[0, 1, 0])
    sig = TABLE[("rudder", ACTUATOR)].convert(c, ReadConfig(servo_index=1, full_throw=0.4),
                                              "rudder")
    np.testing.assert_allclose(sig.values["delta_r"], [0.2, 0.1])
    assert len(sig.t_ns) == 2 and "group 0 kept" in " ".join(sig.notes)


@pytest.mark.parametrize(("cfg", "match"), [
    (ReadConfig(servo_index=1), r"set \[rudder\] full_throw .* pwm_min, pwm_max, pwm_trim"),
    (ReadConfig(servo_index=1, full_throw=0.4), r"set the servo range \[rudder\] pwm_min"),
    (ReadConfig(servo_index=1, full_throw=0.4, rudder_scale=0.001), r"not both"),
    (ReadConfig(full_throw=0.4, pwm_min=1000, pwm_max=2000, pwm_trim=1500),
     r"channels\[2\].*set \[rudder\] servo_index"),
])
def test_missing_rudder_settings_are_named(cfg, match):
    c = _rudder(RCOUT, "channels", [[1500, 1600]])
    with pytest.raises(LogError, match=match):
        TABLE[("rudder", RCOUT)].convert(c, cfg, "rudder")


def test_scale_and_offset_still_map_a_pwm_rudder():
    m = surface_mapping(ReadConfig(rudder_scale=0.0007, rudder_offset=-1.05), "pwm", "x")
    assert m.to_rad(np.array([2000.0]))[0] == pytest.approx(0.35)


def test_the_blockwise_rotation_gives_the_rotation_of_all_rows_bit_for_bit():
    import numpy as np

    from sttlog import frames
    from sttlog.io.adapters import base

    rng = np.random.default_rng(5)
    n = 2 * base.ROTATE_ROWS + 123
    q = rng.normal(size=(n, 4))
    v = rng.normal(size=(n, 3)) * 30.0
    got = base.body_to_world(q, v)
    want = frames.body_to_world(q, v)
    assert got.shape == want.shape
    assert got.tobytes() == want.tobytes()
