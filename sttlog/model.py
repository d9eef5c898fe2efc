"""The skid-to-turn vehicle model (paper eqs. 17, 24-26) and its derived constants.

    psi_dot = a_psi * delta_r                                   (17)
    x_dot   = V cos(psi + a_beta delta_r) + w_x                 (24)
    y_dot   = V sin(psi + a_beta delta_r) + w_y                 (25)
    |delta_r| <= delta_r_max                                    (26)

Frame: x north, y east, psi from x toward y (clockwise seen from above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sttlog.errors import InputError


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return v


@dataclass(frozen=True)
class VehicleModel:
    """Kinematic model parameters.

    Parameters
    ----------
    airspeed : float
        V, m/s, > 0.
    a_psi : float
        Heading-rate effectiveness of the side-force surface, 1/s, non-zero (eq. 17).
    a_beta : float
        Sideslip effectiveness, rad/rad (eq. 18). 0 gives the bank-to-turn model (eqs. 1-4).
    delta_max : float
        delta_r_max, rad, > 0 (eq. 26).
    """

    airspeed: float
    a_psi: float
    a_beta: float
    delta_max: float

    def __post_init__(self) -> None:
        v = _finite("airspeed", self.airspeed)
        a = _finite("a_psi", self.a_psi)
        _finite("a_beta", self.a_beta)
        d = _finite("delta_max", self.delta_max)
        if v <= 0.0:
            raise InputError(f"airspeed must be > 0 m/s, got {v}")
        if a == 0.0:
            raise InputError("a_psi must be non-zero: with a_psi = 0 the vehicle cannot turn")
        if d <= 0.0:
            raise InputError(f"delta_max must be > 0 rad, got {d}")

    @property
    def turn_rate(self) -> float:
        """Maximum heading rate |a_psi| delta_r_max, rad/s."""
        return abs(self.a_psi) * self.delta_max

    @property
    def rho(self) -> float:
        """Minimum turn radius rho = V / (|a_psi| delta_r_max), m (Nomenclature)."""
        return self.airspeed / self.turn_rate

    @property
    def beta_hat(self) -> float:
        """beta_hat = -a_beta delta_r_max, rad (Nomenclature): the kink angle of Fig. 4."""
        return -self.a_beta * self.delta_max

    @property
    def kink(self) -> float:
        """Offset kappa of the air-velocity direction from psi on a clockwise (R) arc, rad.

        On an R arc (psi increasing) the control is delta_r = sign(a_psi) delta_r_max, so
        the air velocity points along psi + a_beta delta_r = psi + kappa with
        kappa = a_beta delta_r_max sign(a_psi); on an L arc along psi - kappa; on S along psi.
        For a_psi > 0, kappa = -beta_hat. This is how any signs of a_psi and a_beta are
        handled with one geometry.
        """
        return self.a_beta * self.delta_max * math.copysign(1.0, self.a_psi)

    def delta_for_turn(self, direction: int) -> float:
        """delta_r (rad) that turns clockwise (+1), counter-clockwise (-1) or straight (0)."""
        return direction * self.delta_max * math.copysign(1.0, self.a_psi)
