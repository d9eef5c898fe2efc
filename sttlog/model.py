"""The skid-to-turn vehicle model (paper eqs. 17, 24-26) and its derived constants.

    psi_dot = a_psi * delta_r                                   (17)
    x_dot   = V cos(psi + a_beta delta_r) + w_x                 (24)
    y_dot   = V sin(psi + a_beta delta_r) + w_y                 (25)
    |delta_r| <= delta_r_max                                    (26)

Frame: x north, y east, psi from x toward y (clockwise seen from above).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from sttlog.errors import InputError
from sttlog.inputs import A_BETA, A_PSI, AIRSPEED, DELTA_MAX, Limit, number


def _checked(name: str, value: float, limit: Limit) -> float:
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise InputError(f"{name} must be a number ({limit.unit}), got {value!r}",
                         setting=name)
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} must be a finite number, got {value!r}", setting=name)
    if v == 0.0 and name == "a_psi":
        raise InputError("a_psi must be non-zero: with a_psi = 0 the vehicle cannot turn",
                         setting=name)
    return number(name, v, limit)


@dataclass(frozen=True)
class VehicleModel:
    """Kinematic model parameters.

    Parameters
    ----------
    airspeed : float
        V, m/s, 0.1 to 1000.
    a_psi : float
        Heading-rate effectiveness of the side-force surface, 1/s, 1e-3 <= |a_psi| <= 1e3
        (eq. 17).
    a_beta : float
        Sideslip effectiveness, rad/rad, |a_beta| <= 100 (eq. 18). 0 gives the bank-to-turn
        model (eqs. 1-4).
    delta_max : float
        delta_r_max, rad, 1e-3 to pi/2 (eq. 26).

    The ranges (:mod:`sttlog.inputs`) hold every real vehicle and keep the planners'
    arithmetic far from overflow and division by zero (docs/cli.md, "Input limits").
    """

    airspeed: float
    a_psi: float
    a_beta: float
    delta_max: float

    def __post_init__(self) -> None:
        _checked("airspeed", self.airspeed, AIRSPEED)
        _checked("a_psi", self.a_psi, A_PSI)
        _checked("a_beta", self.a_beta, A_BETA)
        _checked("delta_max", self.delta_max, DELTA_MAX)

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
