"""The simulated flight as ROS message fields, shared by the MCAP and the bag writers.

Frames per REP-103: ENU world (``map``), FLU body (``base_link``); Unix time in ns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sttlog.frames import enu_attitude_from_psi, paper_to_enu, world_to_body
from sttlog.sim.result import SimResult


@dataclass(frozen=True)
class RosSamples:
    """The measured flight as ROS message fields (ENU world, FLU body), one row per sample.

    ``t_ns``: Unix ns; ``x, y`` ENU m; ``q`` (n, 4) x, y, z, w; ``v_body``, ``w_body``
    (n, 3) FLU m/s, rad/s; ``wind_e, wind_n`` m/s; ``delta_r`` rad; ``airspeed`` m/s;
    ``wp_e, wp_n`` waypoints ENU m; ``pose_cov``, ``twist_cov`` (36,).
    """

    t_ns: np.ndarray
    x: np.ndarray
    y: np.ndarray
    q: np.ndarray
    v_body: np.ndarray
    w_body: np.ndarray
    wind_e: np.ndarray
    wind_n: np.ndarray
    delta_r: np.ndarray
    airspeed: np.ndarray
    wp_e: np.ndarray
    wp_n: np.ndarray
    pose_cov: np.ndarray
    twist_cov: np.ndarray
    altitude: float
    wind_every: int


def ros_samples(result: SimResult) -> RosSamples:
    """The ROS message fields (ENU world, FLU body, REP-103) of every sample of ``result``."""
    cfg, me = result.config, result.measured
    n = len(me.t)
    t_ns = np.round((cfg.t0 + me.t) * 1e9).astype(np.int64)
    q = enu_attitude_from_psi(me.psi, cfg.pitch)
    x_e, y_e = paper_to_enu(me.x, me.y)
    ve_x, ve_y = paper_to_enu(me.vx, me.vy)
    v_body = world_to_body(q, np.stack([ve_x, ve_y, np.zeros(n)], axis=-1))
    w_body = world_to_body(q, np.stack([np.zeros(n), np.zeros(n), -me.r], axis=-1))
    wind_e, wind_n = paper_to_enu(me.wx, me.wy)
    nz = cfg.noise
    pose_cov = np.zeros(36)
    pose_cov[[0, 7]] = nz.position**2
    pose_cov[14] = 1.0
    pose_cov[[21, 28]] = 1e-4
    pose_cov[35] = nz.heading**2
    twist_cov = np.zeros(36)
    twist_cov[[0, 7, 14]] = nz.velocity**2
    twist_cov[[21, 28, 35]] = nz.yaw_rate**2
    wp_e, wp_n = paper_to_enu(result.waypoints[:, 0], result.waypoints[:, 1])
    return RosSamples(t_ns, x_e, y_e, q, v_body, w_body, wind_e, wind_n,
                      np.asarray(me.delta_r, float), np.asarray(me.airspeed, float), wp_e, wp_n,
                      pose_cov, twist_cov, float(cfg.altitude), cfg.wind_every)
