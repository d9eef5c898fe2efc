"""Frame conversions against hand-worked examples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sttlog import frames


def qmul(a, b):
    """Hamilton product of (x, y, z, w) quaternions, written out independently."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def axis_angle(axis, angle):
    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.array([*(ax * math.sin(angle / 2)), math.cos(angle / 2)])


def test_enu_position_to_paper_swaps_axes():
    # 10 m east, 20 m north -> x (north) 20, y (east) 10.
    x, y = frames.enu_to_paper(10.0, 20.0)
    assert (x, y) == (20.0, 10.0)
    assert frames.paper_to_enu(20.0, 10.0) == (10.0, 20.0)


def test_ned_position_is_paper_position():
    x, y = frames.ned_to_paper([5.0], [-7.0])
    assert x.tolist() == [5.0] and y.tolist() == [-7.0]


@pytest.mark.parametrize(
    ("yaw_enu_deg", "psi_deg"),
    [(0.0, 90.0), (90.0, 0.0), (180.0, -90.0), (-90.0, 180.0), (30.0, 60.0)],
)
def test_enu_yaw_to_psi(yaw_enu_deg, psi_deg):
    # Facing east (ENU yaw 0) is psi 90 deg; facing north (ENU yaw 90) is psi 0.
    got = math.degrees(frames.yaw_enu_to_psi(math.radians(yaw_enu_deg)))
    assert got == pytest.approx(psi_deg)
    back = math.degrees(frames.psi_to_yaw_enu(math.radians(psi_deg)))
    assert back == pytest.approx(yaw_enu_deg)


def test_quaternion_yaw_of_pure_yaw():
    q = [0.0, 0.0, math.sin(math.radians(15)), math.cos(math.radians(15))]  # 30 deg about z
    assert math.degrees(frames.quaternion_yaw(q)) == pytest.approx(30.0)
    assert math.degrees(frames.psi_from_enu_quaternion(q)) == pytest.approx(60.0)


@pytest.mark.parametrize(("roll", "pitch"), [(40.0, 20.0), (-70.0, 10.0), (170.0, -60.0)])
def test_quaternion_yaw_right_for_any_roll_and_pitch(roll, pitch):
    yaw = 30.0
    q = qmul(axis_angle([0, 0, 1], math.radians(yaw)),
             qmul(axis_angle([0, 1, 0], math.radians(pitch)),
                  axis_angle([1, 0, 0], math.radians(roll))))
    assert math.degrees(frames.quaternion_yaw(q)) == pytest.approx(yaw)
    # The naive 2 atan2(z, w) is wrong once the vehicle banks or pitches.
    assert abs(math.degrees(2 * math.atan2(q[2], q[3])) - yaw) > 1.0
    np.testing.assert_allclose(frames.quaternion_from_euler(math.radians(yaw),
                                                            math.radians(pitch),
                                                            math.radians(roll)), q, atol=1e-12)


def test_px4_quaternion_facing_east_is_psi_90():
    q_wxyz = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]  # 90 deg about down
    assert math.degrees(frames.psi_from_ned_quaternion(q_wxyz)) == pytest.approx(90.0)
    np.testing.assert_allclose(frames.wxyz_to_xyzw(q_wxyz), [0, 0, q_wxyz[3], q_wxyz[0]])


def test_flu_frd_flip_y_and_z():
    assert frames.flu_to_frd([1.0, 2.0, 3.0]).tolist() == [1.0, -2.0, -3.0]
    assert frames.frd_to_flu(frames.flu_to_frd([1.0, 2.0, 3.0])).tolist() == [1.0, 2.0, 3.0]


def test_flu_body_twist_to_paper():
    q_north = axis_angle([0, 0, 1], math.pi / 2)  # ENU yaw 90: nose north
    vn, ve = frames.flu_twist_to_paper(q_north, [10.0, 0.0, 0.0])
    assert (float(vn), float(ve)) == pytest.approx((10.0, 0.0), abs=1e-12)
    vn, ve = frames.flu_twist_to_paper(q_north, [0.0, 2.0, 0.0])  # sliding left = west
    assert (float(vn), float(ve)) == pytest.approx((0.0, -2.0), abs=1e-12)


def test_frd_body_twist_to_paper():
    q_east = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]  # nose east (w, x, y, z)
    vn, ve = frames.frd_twist_to_paper(q_east, [10.0, 0.0, 0.0])
    assert (float(vn), float(ve)) == pytest.approx((0.0, 10.0), abs=1e-12)
    vn, ve = frames.frd_twist_to_paper(q_east, [0.0, 3.0, 0.0])  # sliding right = south
    assert (float(vn), float(ve)) == pytest.approx((-3.0, 0.0), abs=1e-12)


def test_pitched_body_velocity_rotates_with_attitude():
    # Nose east, pitched 10 deg nose-up (negative FLU pitch): forward 10 m/s climbs.
    q = frames.quaternion_from_euler(0.0, math.radians(-10.0), 0.0)
    v = frames.body_to_world(q, [10.0, 0.0, 0.0])
    np.testing.assert_allclose(v, [10 * math.cos(math.radians(10)), 0.0,
                                   10 * math.sin(math.radians(10))], atol=1e-12)
    np.testing.assert_allclose(frames.world_to_body(q, v), [10.0, 0.0, 0.0], atol=1e-12)


def test_vectorised_attitude_round_trip():
    rng = np.random.default_rng(0)
    psi = rng.uniform(-4, 4, 50)
    q = frames.enu_attitude_from_psi(psi, rng.uniform(-0.5, 0.5, 50), rng.uniform(-1, 1, 50))
    err = np.angle(np.exp(1j * (frames.psi_from_enu_quaternion(q) - psi)))
    assert np.max(np.abs(err)) < 1e-12
    assert frames.rotation_matrix(q).shape == (50, 3, 3)


def test_yaw_rate_sign():
    # Counter-clockwise (ENU +z) rotation at 0.1 rad/s is psi decreasing.
    assert float(frames.enu_yaw_rate_to_psi_rate(0.1)) == pytest.approx(-0.1)


def test_ardupilot_euler_degrees_give_the_frd_to_ned_attitude():
    # yaw 90 deg (east): body x (forward) points east; pitch 10 deg nose up: forward rises
    # (NED z negative); roll 30 deg right wing down: body y (right) dips by cos(pitch) sin(roll)
    q = frames.ned_attitude_from_euler_deg(30.0, 10.0, 90.0)
    fwd = frames.body_to_world(q, [1.0, 0.0, 0.0])
    right = frames.body_to_world(q, [0.0, 1.0, 0.0])
    c10, s10 = math.cos(math.radians(10)), math.sin(math.radians(10))
    np.testing.assert_allclose(fwd, [0.0, c10, -s10], atol=1e-12)
    assert right[2] == pytest.approx(c10 * math.sin(math.radians(30)), abs=1e-12)
    # the same as the product of the three elementary rotations, written out
    ref = qmul(qmul(axis_angle([0, 0, 1], math.radians(90)), axis_angle([0, 1, 0],
                                                                       math.radians(10))),
               axis_angle([1, 0, 0], math.radians(30)))
    assert abs(float(np.dot(q, ref))) == pytest.approx(1.0, abs=1e-12)
    assert frames.psi_from_ned_yaw_deg(270.0) == pytest.approx(1.5 * math.pi)
