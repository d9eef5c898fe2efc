"""Frame conversions: the one module that knows ENU, NED, FLU, FRD and the paper's frame.

Frames
------
paper : x north, y east, psi clockwise from north (from x toward y), seen from above.
ENU   : ROS world (REP-103): x east, y north, z up; yaw counter-clockwise from east.
NED   : PX4 world: x north, y east, z down; yaw clockwise from north (= psi).
FLU   : ROS body: x forward, y left, z up.       FRD : PX4 body: x forward, y right, z down.

Quaternions map body to world. ROS orders them (x, y, z, w); px4_msgs ``q`` is (w, x, y, z).
Every function is vectorised over leading array dimensions; angles in radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

F = NDArray[np.float64]

HALF_PI = 0.5 * np.pi


def enu_to_paper(x_enu: ArrayLike, y_enu: ArrayLike) -> tuple[F, F]:
    """World ENU horizontal vector or position -> paper (x north, y east): (y_enu, x_enu)."""
    return np.asarray(y_enu, dtype=float), np.asarray(x_enu, dtype=float)


def paper_to_enu(x: ArrayLike, y: ArrayLike) -> tuple[F, F]:
    """Paper (x north, y east) -> ENU (x east, y north); its own inverse's mirror."""
    return np.asarray(y, dtype=float), np.asarray(x, dtype=float)


def ned_to_paper(north: ArrayLike, east: ArrayLike) -> tuple[F, F]:
    """World NED horizontal vector or position -> paper: the same numbers (x = N, y = E)."""
    return np.asarray(north, dtype=float), np.asarray(east, dtype=float)


def yaw_enu_to_psi(yaw_enu: ArrayLike) -> F:
    """ENU yaw (counter-clockwise from east) -> psi (clockwise from north): pi/2 - yaw."""
    out: F = HALF_PI - np.asarray(yaw_enu, dtype=float)  # typed: numpy's stubs say Any
    return out


def psi_to_yaw_enu(psi: ArrayLike) -> F:
    """psi (clockwise from north) -> ENU yaw (counter-clockwise from east): pi/2 - psi."""
    out: F = HALF_PI - np.asarray(psi, dtype=float)  # typed: numpy's stubs say Any
    return out


def yaw_ned_to_psi(yaw_ned: ArrayLike) -> F:
    """NED yaw (clockwise from north) -> psi: identical."""
    return np.asarray(yaw_ned, dtype=float)


def flu_to_frd(v: ArrayLike) -> F:
    """Body FLU vector(s) (..., 3) -> FRD: (x, -y, -z). Also FRD -> FLU (an involution)."""
    a = np.array(v, dtype=float)
    a[..., 1:] *= -1.0
    return a


frd_to_flu = flu_to_frd


def wxyz_to_xyzw(q: ArrayLike) -> F:
    """px4 quaternion order (w, x, y, z) -> ROS order (x, y, z, w), shape (..., 4)."""
    a = np.asarray(q, dtype=float)
    return np.concatenate([a[..., 1:4], a[..., 0:1]], axis=-1)


def _unit(q: ArrayLike) -> F:
    a = np.asarray(q, dtype=float)
    n = np.sqrt(np.einsum("...i,...i->...", a, a))[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        unit: F = a / n
    return unit


def rotation_matrix(q_xyzw: ArrayLike) -> F:
    """Body -> world rotation matrices (..., 3, 3) of quaternions (..., 4) ordered x, y, z, w.

    Quaternions are normalised first; a zero quaternion gives NaN.
    """
    x, y, z, w = np.moveaxis(_unit(q_xyzw), -1, 0)
    r = np.empty((*np.shape(x), 3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def quaternion_yaw(q_xyzw: ArrayLike) -> F:
    """Yaw of the body x axis in the world frame, rad: atan2(R10, R00) (Z-Y-X Euler yaw).

    It is the direction of the body x axis projected on the world horizontal plane, so it is
    right for any roll and any pitch short of +-90 deg. Measured from world x toward world y:
    counter-clockwise from east in ENU, clockwise from north in NED. Written with
    w^2 + x^2 - y^2 - z^2 for R00 it needs no normalisation (both arguments scale by |q|^2).
    """
    a = np.asarray(q_xyzw, dtype=float)
    x, y, z, w = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    yaw: F = np.arctan2(2 * (x * y + w * z), w * w + x * x - y * y - z * z)
    return yaw


def quaternion_from_euler(yaw: ArrayLike, pitch: ArrayLike = 0.0, roll: ArrayLike = 0.0) -> F:
    """Quaternion(s) (..., 4) x, y, z, w of Z-Y-X Euler angles (yaw, then pitch, then roll)."""
    hy, hp, hr = (0.5 * np.asarray(a, dtype=float) for a in (yaw, pitch, roll))
    cy, sy, cp, sp, cr, sr = np.cos(hy), np.sin(hy), np.cos(hp), np.sin(hp), np.cos(hr), np.sin(hr)
    return np.stack(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ],
        axis=-1,
    )


def ned_attitude_from_euler_deg(roll_deg: ArrayLike, pitch_deg: ArrayLike,
                                yaw_deg: ArrayLike) -> F:
    """Body FRD -> NED quaternion(s) (x, y, z, w) of Z-Y-X Euler angles in degrees, as
    ArduPilot logs them (ATT, XKF1): yaw about down, clockwise from north; pitch nose up;
    roll right wing down."""
    return quaternion_from_euler(np.radians(np.asarray(yaw_deg, dtype=float)),
                                 np.radians(np.asarray(pitch_deg, dtype=float)),
                                 np.radians(np.asarray(roll_deg, dtype=float)))


def psi_from_ned_yaw_deg(yaw_deg: ArrayLike) -> F:
    """NED yaw in degrees (clockwise from north; ArduPilot's 0..360 heading) -> psi, rad."""
    return yaw_ned_to_psi(np.radians(np.asarray(yaw_deg, dtype=float)))


def _rotate(q_xyzw: ArrayLike, v: ArrayLike, inverse: bool) -> F:
    """v' = v + w t + q_v x t with t = 2 q_v x v (unit q); the inverse uses the conjugate."""
    q = _unit(q_xyzw)
    a = np.asarray(v, dtype=float)
    qx, qy, qz, qw = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    if inverse:
        qx, qy, qz = -qx, -qy, -qz
    vx, vy, vz = a[..., 0], a[..., 1], a[..., 2]
    tx = 2 * (qy * vz - qz * vy)
    ty = 2 * (qz * vx - qx * vz)
    tz = 2 * (qx * vy - qy * vx)
    return np.stack(
        [vx + qw * tx + (qy * tz - qz * ty),
         vy + qw * ty + (qz * tx - qx * tz),
         vz + qw * tz + (qx * ty - qy * tx)],
        axis=-1,
    )


def body_to_world(q_xyzw: ArrayLike, v_body: ArrayLike) -> F:
    """Rotate body-frame vectors (..., 3) into the world frame by body -> world quaternions."""
    return _rotate(q_xyzw, v_body, inverse=False)


def world_to_body(q_xyzw: ArrayLike, v_world: ArrayLike) -> F:
    """Rotate world-frame vectors (..., 3) into the body frame (inverse of body_to_world)."""
    return _rotate(q_xyzw, v_world, inverse=True)


def psi_from_enu_quaternion(q_xyzw: ArrayLike) -> F:
    """psi (paper) of a ROS body(FLU) -> world(ENU) quaternion (x, y, z, w)."""
    return yaw_enu_to_psi(quaternion_yaw(q_xyzw))


def psi_from_ned_quaternion(q_wxyz: ArrayLike) -> F:
    """psi (paper) of a px4 body(FRD) -> world(NED) quaternion (w, x, y, z)."""
    return yaw_ned_to_psi(quaternion_yaw(wxyz_to_xyzw(q_wxyz)))


def enu_yaw_rate_to_psi_rate(omega_world_enu_z: ArrayLike) -> F:
    """World-z angular rate in ENU (counter-clockwise positive) -> psi_dot: its negative."""
    return -np.asarray(omega_world_enu_z, dtype=float)


def flu_twist_to_paper(q_xyzw: ArrayLike, v_flu: ArrayLike) -> tuple[F, F]:
    """Body FLU velocity (..., 3) with body(FLU) -> ENU attitude -> paper (v_north, v_east)."""
    v = body_to_world(q_xyzw, v_flu)
    return enu_to_paper(v[..., 0], v[..., 1])


def frd_twist_to_paper(q_wxyz: ArrayLike, v_frd: ArrayLike) -> tuple[F, F]:
    """Body FRD velocity (..., 3) with px4 body(FRD) -> NED attitude -> paper (v_north, v_east)."""
    v = body_to_world(wxyz_to_xyzw(q_wxyz), v_frd)
    return ned_to_paper(v[..., 0], v[..., 1])


def enu_attitude_from_psi(psi: ArrayLike, pitch: ArrayLike = 0.0, roll: ArrayLike = 0.0) -> F:
    """ROS body(FLU) -> ENU quaternion (x, y, z, w) for heading psi and FLU pitch/roll, rad.

    FLU pitch is positive nose-down (right-hand about +y left); roll positive right-wing-up.
    """
    return quaternion_from_euler(psi_to_yaw_enu(psi), pitch, roll)
