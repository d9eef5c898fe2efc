"""Independent brute-force oracle for minimum-time paths of the fast planner's words.

For each of the six words (RSR, LSL, RSL, LSR, RLR, LRL) the three endpoint equations
(x_e = x_f, y_e = y_f, sin((psi_e - psi_f)/2) = 0, cf. eq. 36) are solved for the three
durations from many starting points (scipy least_squares, bounded: arcs shorter than a
full turn, straight >= 0), in the inertial frame with the wind, integrating the controls
in closed form. Nothing of the planner's geometry (centres, virtual target, splits) is used.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from sttlog.model import VehicleModel

WORDS = ("RSR", "LSL", "RSL", "LSR", "RLR", "LRL")
_DIR = {"R": 1, "L": -1, "S": 0}


def _end_state(start, word, durs, model, wind):
    x, y, psi = start
    v = model.airspeed
    for ch, t in zip(word, durs, strict=True):
        d = model.delta_for_turn(_DIR[ch])
        om = model.a_psi * d
        th = psi + model.a_beta * d
        if ch == "S":
            x += v * math.cos(th) * t
            y += v * math.sin(th) * t
        else:
            x += v / om * (math.sin(th + om * t) - math.sin(th))
            y -= v / om * (math.cos(th + om * t) - math.cos(th))
        x += wind[0] * t
        y += wind[1] * t
        psi += om * t
    return x, y, psi


def brute_force_time(start, goal, wind, model: VehicleModel, starts_per_word: int = 40,
                     seed: int = 0) -> tuple[float, str]:
    """Smallest time (s) found over all six words and all starting points, and its word."""
    rng = np.random.default_rng(seed)
    turn = 2.0 * math.pi / model.turn_rate
    dist = math.hypot(goal[0] - start[0], goal[1] - start[1])
    t_line = (dist + 4 * model.rho) / (model.airspeed - math.hypot(*wind)) * 1.5
    best = (math.inf, "")
    for word in WORDS:
        hi = np.array([turn if c != "S" else t_line for c in word])
        hi_open = hi * (1 - 1e-12)

        def res(t, word=word):
            xe, ye, pe = _end_state(start, word, t, model, wind)
            return [xe - goal[0], ye - goal[1], 2 * model.rho * math.sin((pe - goal[2]) / 2)]

        for _ in range(starts_per_word):
            t0 = rng.uniform(0, 1, 3) * hi_open
            try:
                sol = least_squares(res, t0, bounds=(np.zeros(3), hi_open), xtol=1e-14,
                                    ftol=1e-14, gtol=1e-14, max_nfev=400)
            except ValueError:
                continue
            if np.max(np.abs(sol.fun)) < 1e-7:
                tt = float(np.sum(sol.x))
                if tt < best[0]:
                    best = (tt, word)
    return best
