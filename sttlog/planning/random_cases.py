"""The paper's random test cases (eq. 83) and its vehicle parameters.

    x_f = 500 - 1000 z1,  y_f = 500 - 1000 z2,  psi_f = 2 pi z3,
    w_x = 9.5 z4 cos(2 pi z5),  w_y = 9.5 z4 sin(2 pi z5),   start (0, 0, 0)     (83)

with z1..z5 independent uniform on (0, 1); V = 10 m/s, a_psi = 1 1/s, a_beta = -1,
delta_max = pi/18 ("Numerical Examples").
"""

from __future__ import annotations

import math

import numpy as np

from sttlog.model import VehicleModel

PAPER_MODEL = VehicleModel(airspeed=10.0, a_psi=1.0, a_beta=-1.0, delta_max=math.pi / 18)


def eq83_cases(runs: int, seed: int) -> np.ndarray:
    """(runs, 8) array of x0, y0, psi0, xf, yf, psif, wx, wy drawn from eq. 83."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(size=(runs, 5))
    out = np.zeros((runs, 8))
    out[:, 3] = 500.0 - 1000.0 * z[:, 0]
    out[:, 4] = 500.0 - 1000.0 * z[:, 1]
    out[:, 5] = 2.0 * math.pi * z[:, 2]
    out[:, 6] = 9.5 * z[:, 3] * np.cos(2.0 * math.pi * z[:, 4])
    out[:, 7] = 9.5 * z[:, 3] * np.sin(2.0 * math.pi * z[:, 4])
    return out
