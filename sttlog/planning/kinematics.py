"""Closed-form integration of the skid-to-turn kinematics under constant controls.

For a constant delta_r over a segment starting at state (x_k, y_k, psi_k) (paper frame:
x north, y east, psi clockwise from north), with omega = a_psi delta_r and the air
velocity direction theta = psi + a_beta delta_r (eqs. 17, 24, 25):

    psi(t) = psi_k + omega t                                                 (46)
    x(t)   = x_k + V/omega [sin(theta_k + omega t) - sin theta_k] + w_x t    (43)
    y(t)   = y_k - V/omega [cos(theta_k + omega t) - cos theta_k] + w_y t    (44)

and the straight-line limit omega -> 0. Set the wind to zero for the air-mass frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sttlog.model import VehicleModel


def _phi(omega_t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """sin(z)/omega-style helpers without cancellation: returns (s, c) with
    s = sin(z)/z, c = (1 - cos z)/z for z = omega t, stable as z -> 0."""
    z = omega_t
    small = np.abs(z) < 1e-4
    zs = np.where(small, 1.0, z)
    s = np.where(small, 1.0 - z * z / 6.0, np.sin(zs) / zs)
    c = np.where(small, z / 2.0 - z**3 / 24.0, (1.0 - np.cos(zs)) / zs)
    return s, c


def propagate(
    state: tuple[float, float, float],
    delta_r: float,
    t: NDArray[np.float64] | float,
    model: VehicleModel,
    wind: tuple[float, float] = (0.0, 0.0),
) -> NDArray[np.float64]:
    """States after time(s) ``t`` (s) under constant ``delta_r`` (rad).

    Returns an array of shape (..., 3) with columns x, y, psi (m, m, rad).
    """
    tt = np.asarray(t, dtype=float)
    x0, y0, psi0 = state
    omega = model.a_psi * delta_r
    theta0 = psi0 + model.a_beta * delta_r
    s, c = _phi(omega * tt)
    v = model.airspeed
    # displacement = V t [cos th0 * s - sin th0 * c, sin th0 * s + cos th0 * c]
    ct, st = math.cos(theta0), math.sin(theta0)
    dx = v * tt * (ct * s - st * c) + wind[0] * tt
    dy = v * tt * (st * s + ct * c) + wind[1] * tt
    out = np.empty((*tt.shape, 3))
    out[..., 0] = x0 + dx
    out[..., 1] = y0 + dy
    out[..., 2] = psi0 + omega * tt
    return out


def integrate_schedule(
    start: tuple[float, float, float],
    schedule: list[tuple[float, float]] | tuple[tuple[float, float], ...],
    model: VehicleModel,
    wind: tuple[float, float] = (0.0, 0.0),
) -> tuple[float, float, float]:
    """End state (x, y, psi) after a piecewise-constant schedule of (delta_r, duration)."""
    state = (float(start[0]), float(start[1]), float(start[2]))
    for delta_r, dur in schedule:
        s = propagate(state, delta_r, float(dur), model, wind)
        state = (float(s[0]), float(s[1]), float(s[2]))
    return state


def _end_state(state: tuple[float, float, float], delta_r: float, t: float,
               model: VehicleModel, wind: tuple[float, float]) -> tuple[float, float, float]:
    """:func:`propagate` of one state over one duration in scalar arithmetic (the same
    formulas; no arrays for three numbers)."""
    x0, y0, psi0 = state
    omega = model.a_psi * delta_r
    theta0 = psi0 + model.a_beta * delta_r
    z = omega * t
    if abs(z) < 1e-4:
        s, c = 1.0 - z * z / 6.0, z / 2.0 - z**3 / 24.0
    else:
        s, c = math.sin(z) / z, (1.0 - math.cos(z)) / z
    v = model.airspeed
    ct, st = math.cos(theta0), math.sin(theta0)
    return (x0 + (v * t * (ct * s - st * c) + wind[0] * t),
            y0 + (v * t * (st * s + ct * c) + wind[1] * t),
            psi0 + omega * t)


def sample_schedule(
    start: tuple[float, float, float],
    schedule: list[tuple[float, float]] | tuple[tuple[float, float], ...],
    model: VehicleModel,
    times: NDArray[np.float64],
    wind: tuple[float, float] = (0.0, 0.0),
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Sample a piecewise-constant schedule at ``times`` (s from the start).

    Returns (states (n, 3) as x, y, psi; delta_r (n,)). Times past the end hold the
    end state reached by the last segment's extrapolation; on a switching instant the
    control of the segment that starts there is reported.
    """
    times = np.asarray(times, dtype=float).ravel()
    n = len(schedule)
    if n == 0:
        states = np.empty((times.size, 3))
        states[:] = start
        return states, np.zeros(times.size)
    # each segment's start time, state and constants (a few scalars), then every sample at
    # once: the segment holding it (the later one on a switching instant; times before 0
    # hold the start, past the end extrapolate the last segment)
    seg = np.empty((n, 7))  # t0, x0, y0, psi0, delta_r, cos theta0, sin theta0
    state = (float(start[0]), float(start[1]), float(start[2]))
    t0 = 0.0
    for i, (d, dur) in enumerate(schedule):
        theta0 = state[2] + model.a_beta * d
        seg[i] = (t0, *state, d, math.cos(theta0), math.sin(theta0))
        state = _end_state(state, d, float(dur), model, wind)
        t0 = t0 + float(dur)
    k = np.clip(np.searchsorted(seg[:, 0], times, side="right") - 1, 0, n - 1)
    t0k, x0, y0, psi0, delta, ct, st = seg[k].T
    tt = np.clip(times - t0k, 0.0, None)
    omega = model.a_psi * seg[:, 4]
    om = omega[k]
    sphi, cphi = _phi(om * tt)
    v = model.airspeed
    states = np.empty((times.size, 3))
    states[:, 0] = x0 + (v * tt * (ct * sphi - st * cphi) + wind[0] * tt)
    states[:, 1] = y0 + (v * tt * (st * sphi + ct * cphi) + wind[1] * tt)
    states[:, 2] = psi0 + om * tt
    return states, np.ascontiguousarray(delta)


def sample_schedules(
    starts: Sequence[tuple[float, float, float]],
    schedules: Sequence[Sequence[tuple[float, float]]],
    models: Sequence[VehicleModel],
    times: Sequence[NDArray[np.float64]],
    winds: Sequence[tuple[float, float]],
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """:func:`sample_schedule` of many schedules at once (one array pass for all of them).

    Entry i of every argument belongs to schedule i (its start, control schedule, model,
    sample times in s and wind). Returns (states (n_i, 3), delta_r (n_i,)) per schedule,
    the same numbers as ``sample_schedule(starts[i], schedules[i], models[i], times[i],
    winds[i])``.
    """
    n_plans = len(starts)
    if n_plans == 0:
        return []
    n_seg = max(1, max(len(s) for s in schedules))
    t0s = np.full((n_plans, n_seg), np.inf)
    rows: list[tuple[float, ...]] = []
    base = np.zeros(n_plans, dtype=np.intp)
    for p in range(n_plans):
        model, wind = models[p], winds[p]
        state = (float(starts[p][0]), float(starts[p][1]), float(starts[p][2]))
        base[p] = len(rows)
        t0 = 0.0
        sched = schedules[p] or [(0.0, 0.0)]  # no segment: hold the start (zero speed below)
        v = model.airspeed if schedules[p] else 0.0
        wx, wy = (float(wind[0]), float(wind[1])) if schedules[p] else (0.0, 0.0)
        for j, (d, dur) in enumerate(sched):
            theta0 = state[2] + model.a_beta * d
            t0s[p, j] = t0
            rows.append((*state, d, math.cos(theta0), math.sin(theta0), v, model.a_psi,
                         wx, wy))
            state = _end_state(state, d, float(dur), model, wind)
            t0 = t0 + float(dur)
    seg = np.array(rows)
    sizes = [np.asarray(t).size for t in times]
    tt_all = np.concatenate([np.asarray(t, dtype=float).ravel() for t in times])
    plan = np.repeat(np.arange(n_plans), sizes)
    # the segment holding each sample: how many of its plan's segment starts are <= t
    # (searchsorted "right"), at least the first
    k = np.zeros(tt_all.size, dtype=np.intp)
    for j in range(1, n_seg):
        k += tt_all >= np.repeat(t0s[:, j], sizes)
    row = np.repeat(base, sizes) + k
    x0, y0, psi0, delta, ct, st, v, a_psi, wx, wy = seg[row].T
    tt = np.clip(tt_all - t0s[plan, k], 0.0, None)
    om = a_psi * delta
    sphi, cphi = _phi(om * tt)
    states = np.empty((tt.size, 3))
    states[:, 0] = x0 + (v * tt * (ct * sphi - st * cphi) + wx * tt)
    states[:, 1] = y0 + (v * tt * (st * sphi + ct * cphi) + wy * tt)
    states[:, 2] = psi0 + om * tt
    cuts = np.cumsum(sizes)[:-1]
    return list(zip(np.split(states, cuts), np.split(delta, cuts), strict=True))
