"""Fly a waypoint mission with the skid-to-turn model (paper eqs. 17, 24-26).

    psi_dot   = a_psi delta_r
    x_dot     = V cos(psi + a_beta delta_r) + w_x
    y_dot     = V sin(psi + a_beta delta_r) + w_y
    delta_dot = (delta_cmd - delta_r) / tau          (optional actuator lag)

Integrated by RK4 at ``sim_hz`` with the command and wind held over each step. Guidance:
point the ground track at the active waypoint (wind triangle gives the air course), command
a heading rate proportional to the heading error, add a random piecewise-constant
perturbation for excitation, saturate at delta_max. Frame: x north, y east, psi clockwise.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from sttlog.errors import InputError
from sttlog.sim.config import SimConfig
from sttlog.sim.result import SimResult, SimSignals, WaypointPass

_TWO_PI = 2.0 * math.pi


def _normals(rng: np.random.Generator, block: int = 65536) -> Iterator[tuple[float, float]]:
    """Endless pairs of standard normal numbers, drawn in blocks."""
    while True:
        yield from rng.standard_normal((block, 2)).tolist()


def _max_duration(cfg: SimConfig) -> float:
    wp = np.asarray(cfg.waypoints)
    legs = float(np.hypot(*np.diff(wp, axis=0).T).sum())
    w = max(math.hypot(*cfg.wind),
            math.hypot(cfg.wind[0] + cfg.wind_step[0], cfg.wind[1] + cfg.wind_step[1]))
    ground = cfg.model.airspeed - w - 3.0 * cfg.gust_std
    return 3.0 * legs / max(ground, 0.1 * cfg.model.airspeed) + 60.0 * len(wp) + 60.0


def simulate(cfg: SimConfig) -> SimResult:
    """Simulate one flight.

    Parameters
    ----------
    cfg : SimConfig
        Vehicle, mission, wind, lag, noise and seed.

    Returns
    -------
    SimResult
        Truth and noisy measured signals at ``cfg.rate_hz``, the commanded deflection and the
        waypoint passes (closest approach within ``cfg.acceptance_radius``).

    Raises
    ------
    InputError
        If the mission (duration None) is not completed in a generous time limit, which
        means waypoints are too close together for the turn radius.
    """
    m = cfg.model
    V, a_psi, a_beta, dmax = m.airspeed, m.a_psi, m.a_beta, m.delta_max
    tau = cfg.lag_tau
    dt = 1.0 / cfg.sim_hz
    sub = cfg.substeps
    wps = cfg.waypoints
    n_wp = len(wps)
    cyclic = cfg.duration is not None
    t_end = cfg.duration if cfg.duration is not None else _max_duration(cfg)
    n_out_max = math.floor(t_end * cfg.rate_hz + 1e-9) + 1

    ss = np.random.SeedSequence(cfg.seed)
    rng_gust, rng_exc, rng_noise = (np.random.default_rng(s) for s in ss.spawn(3))
    gusts = _normals(rng_gust)
    phi = math.exp(-dt / cfg.gust_tau)
    g_scale = cfg.gust_std * math.sqrt(1.0 - phi * phi)
    gx, gy = (cfg.gust_std * v for v in rng_gust.standard_normal(2))
    w0x, w0y = cfg.wind
    step_x, step_y = cfg.wind_step
    t_step = math.inf if cfg.wind_step_t is None else cfg.wind_step_t
    k_gain = cfg.guidance_gain / a_psi
    exc_amp = cfg.excitation * dmax
    hold_lo, hold_hi = cfg.excitation_hold
    exc_level, exc_next = 0.0, 0.0

    x, y = wps[0]
    if cfg.start_heading is None:
        psi = math.atan2(wps[1][1] - y, wps[1][0] - x)
    else:
        psi = float(cfg.start_heading)
    delta = 0.0
    target = 1
    d_prev = math.inf
    passes: list[WaypointPass] = [WaypointPass(0, 0.0, 0.0)]
    done_at: float | None = None

    out = np.empty((n_out_max, 7))  # x, y, psi, delta, delta_cmd, wx, wy
    n_out = 0
    step = 0
    delta_cmd = 0.0
    while True:
        t = step * dt
        if t >= t_step:
            wx, wy = w0x + step_x + gx, w0y + step_y + gy
        else:
            wx, wy = w0x + gx, w0y + gy
        # --- guidance (every step) ---
        tx, ty = wps[target]
        dx, dy = tx - x, ty - y
        d = math.hypot(dx, dy)
        if done_at is None or cyclic:
            passed = d < cfg.acceptance_radius and d > d_prev
        else:
            passed, d = False, 0.0  # mission flown: hold the heading until the end
        if passed:
            passes.append(WaypointPass(target, t - dt, d_prev))
            if target == n_wp - 1 and done_at is None:
                done_at = t
            target = (target + 1) % n_wp if cyclic or target < n_wp - 1 else target
            d_prev = math.inf
            tx, ty = wps[target]
            dx, dy = tx - x, ty - y
            d = math.hypot(dx, dy)
        else:
            d_prev = d
        if d > 1e-6 and (done_at is None or cyclic):
            ux, uy = dx / d, dy / d
            uw = ux * wx + uy * wy
            g = uw + math.sqrt(max(V * V - wx * wx - wy * wy + uw * uw, 0.0))
            theta_d = math.atan2(g * uy - wy, g * ux - wx)
        else:
            theta_d = psi
        err = (theta_d - psi + math.pi) % _TWO_PI - math.pi
        if t >= exc_next:
            u = rng_exc.random(3)  # 1 in 4 levels is 0 (straight), else uniform in +-amp
            exc_level = 0.0 if u[0] < 0.25 else (2.0 * float(u[2]) - 1.0) * exc_amp
            exc_next = t + hold_lo + (hold_hi - hold_lo) * float(u[1])
        fade = min(1.0, max(0.0, (d - 60.0) / 150.0))
        delta_cmd = k_gain * err + fade * exc_level
        delta_cmd = dmax if delta_cmd > dmax else (-dmax if delta_cmd < -dmax else delta_cmd)
        if tau <= 0.0:
            delta = delta_cmd
        # --- output sample ---
        if step % sub == 0:
            if n_out >= n_out_max:
                break
            out[n_out] = (x, y, psi, delta, delta_cmd, wx, wy)
            n_out += 1
            if not cyclic and done_at is not None and t >= done_at + 5.0:
                break
        # --- RK4 step, command and wind held ---
        if tau > 0.0:
            k1d = (delta_cmd - delta) / tau
            d2 = delta + 0.5 * dt * k1d
            k2d = (delta_cmd - d2) / tau
            d3 = delta + 0.5 * dt * k2d
            k3d = (delta_cmd - d3) / tau
            d4 = delta + dt * k3d
            k4d = (delta_cmd - d4) / tau
        else:
            k1d = k2d = k3d = k4d = 0.0
            d2 = d3 = d4 = delta
        p1 = psi
        p2 = psi + 0.5 * dt * a_psi * delta
        p3 = psi + 0.5 * dt * a_psi * d2
        p4 = psi + dt * a_psi * d3
        c1, s1 = math.cos(p1 + a_beta * delta), math.sin(p1 + a_beta * delta)
        c2, s2 = math.cos(p2 + a_beta * d2), math.sin(p2 + a_beta * d2)
        c3, s3 = math.cos(p3 + a_beta * d3), math.sin(p3 + a_beta * d3)
        c4, s4 = math.cos(p4 + a_beta * d4), math.sin(p4 + a_beta * d4)
        x += dt * (V * (c1 + 2.0 * c2 + 2.0 * c3 + c4) / 6.0 + wx)
        y += dt * (V * (s1 + 2.0 * s2 + 2.0 * s3 + s4) / 6.0 + wy)
        psi += dt * a_psi * (delta + 2.0 * d2 + 2.0 * d3 + d4) / 6.0
        delta += dt * (k1d + 2.0 * k2d + 2.0 * k3d + k4d) / 6.0
        na, nb = next(gusts)
        gx = phi * gx + g_scale * na
        gy = phi * gy + g_scale * nb
        step += 1

    if not cyclic and done_at is None:
        raise InputError(
            f"the simulated vehicle did not pass every waypoint within {t_end:.0f} s: "
            f"space waypoints well beyond the turn radius rho = {m.rho:.0f} m"
        )
    return _assemble(cfg, out[:n_out], passes, rng_noise)


def _assemble(
    cfg: SimConfig, out: np.ndarray, passes: list[WaypointPass], rng: np.random.Generator
) -> SimResult:
    """Turn the recorded states into truth and measured signals (vectorised)."""
    m = cfg.model
    n = len(out)
    t = np.arange(n) / cfg.rate_hz
    x, y, psi, delta, delta_cmd, wx, wy = out.T
    course = psi + m.a_beta * delta
    vx = m.airspeed * np.cos(course) + wx
    vy = m.airspeed * np.sin(course) + wy
    truth = SimSignals(
        t=t, x=x.copy(), y=y.copy(), psi=psi.copy(), vx=vx, vy=vy, wx=wx.copy(), wy=wy.copy(),
        airspeed=np.full(n, m.airspeed), delta_r=delta.copy(), r=m.a_psi * delta,
    )
    nz = cfg.noise
    e = rng.standard_normal((10, n))
    measured = SimSignals(
        t=t,
        x=x + nz.position * e[0],
        y=y + nz.position * e[1],
        psi=psi + nz.heading * e[2],
        vx=vx + nz.velocity * e[3],
        vy=vy + nz.velocity * e[4],
        wx=wx + nz.wind * e[5],
        wy=wy + nz.wind * e[6],
        airspeed=m.airspeed + nz.airspeed * e[7],
        delta_r=delta + nz.deflection * e[8],
        r=m.a_psi * delta + nz.yaw_rate * e[9],
    )
    return SimResult(
        config=cfg, truth=truth, measured=measured, delta_cmd=delta_cmd.copy(),
        passes=tuple(passes),
    )
