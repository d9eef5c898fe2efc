"""Simulator inputs: frozen dataclasses, validated on construction.

Frame: the paper's (x north, y east, psi clockwise from north), SI units, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sttlog.errors import InputError
from sttlog.model import VehicleModel

#: The demo mission: 7 waypoints (x north, y east), m, legs of 400-700 m.
DEFAULT_WAYPOINTS: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (600.0, 150.0),
    (750.0, 750.0),
    (250.0, 1050.0),
    (-250.0, 700.0),
    (-150.0, 150.0),
    (300.0, -300.0),
)

#: The demo vehicle: V = 18 m/s, a_psi = 1.2 1/s, a_beta = -0.8, delta_max = 0.35 rad.
DEFAULT_MODEL = VehicleModel(airspeed=18.0, a_psi=1.2, a_beta=-0.8, delta_max=0.35)


@dataclass(frozen=True)
class NoiseConfig:
    """Standard deviations of the white Gaussian sensor noise added to each signal.

    Parameters
    ----------
    position : float
        Horizontal position, m (each axis).
    heading : float
        Heading psi (yaw), rad.
    velocity : float
        Ground velocity, m/s (each axis).
    wind : float
        Wind estimate, m/s (each axis).
    deflection : float
        Measured deflection delta_r, rad.
    airspeed : float
        Airspeed, m/s.
    yaw_rate : float
        Gyro yaw rate, rad/s.
    """

    position: float = 0.5
    heading: float = 0.01
    velocity: float = 0.1
    wind: float = 0.2
    deflection: float = 0.005
    airspeed: float = 0.2
    yaw_rate: float = 0.01

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not math.isfinite(value) or value < 0.0:
                raise InputError(f"noise {name} must be a finite number >= 0, got {value!r}")

    def scaled(self, factor: float) -> NoiseConfig:
        """Return every standard deviation multiplied by ``factor`` (>= 0)."""
        return NoiseConfig(**{k: v * factor for k, v in self.__dict__.items()})


@dataclass(frozen=True)
class SimConfig:
    """Everything a simulated flight depends on; the same config and seed give the same flight.

    Parameters
    ----------
    model : VehicleModel
        True coefficients (V, a_psi, a_beta, delta_max).
    waypoints : tuple of (x, y)
        Mission, m, flown in order from the first; at least 2.
    wind : (float, float)
        Constant wind (w_x north, w_y east), m/s; |w| + 3 gust_std must stay below V.
    wind_step : (float, float)
        Change of the constant wind (north, east), m/s, from ``wind_step_t`` on: the wind is
        ``wind`` before and ``wind + wind_step`` after (a front passing); |w + step| +
        3 gust_std must stay below V too.
    wind_step_t : float or None
        Time of the wind step, s from the start; None: no step.
    gust_std, gust_tau : float
        Gusts: first-order Gauss-Markov per axis, standard deviation m/s, correlation time s.
        gust_std = 0 gives constant wind.
    lag_tau : float
        First-order actuator lag time constant, s (0: delta_r follows the command at once).
    duration : float or None
        Flight length, s. None: stop 5 s after the last waypoint is passed. With a value the
        mission is flown cyclically (after the last waypoint, back to the first) until then.
    rate_hz : float
        Output sample rate of pose, velocity, deflection and airspeed, Hz.
    sim_hz : float
        Internal integration rate (RK4, guidance updated each step), Hz; an integer multiple
        of rate_hz.
    wind_rate_hz : float
        Rate of the wind estimate topic written to MCAP, Hz (divides rate_hz).
    acceptance_radius : float
        A waypoint is passed at the closest approach within this distance, m.
    guidance_gain : float
        Heading-error gain, 1/s: commanded heading rate = gain * heading error.
    excitation : float
        Amplitude of the random piecewise-constant perturbation of the command, as a fraction
        of delta_max (gives turns of many rates for identification); 0 turns it off.
    excitation_hold : (float, float)
        Range of the hold time of each perturbation level, s.
    start_heading : float or None
        Initial psi, rad; None: pointing at the second waypoint.
    altitude : float
        Constant altitude written to the log, m above the origin.
    pitch : float
        Constant pitch attitude written to the log, rad (exercises the quaternion maths).
    noise : NoiseConfig
        Sensor noise.
    seed : int
        Seed of the numpy Generator driving gusts, excitation and noise.
    t0 : float
        Unix time of the first sample, s (header stamps and log times).
    """

    model: VehicleModel = DEFAULT_MODEL
    waypoints: tuple[tuple[float, float], ...] = DEFAULT_WAYPOINTS
    wind: tuple[float, float] = (3.0, -2.0)
    wind_step: tuple[float, float] = (0.0, 0.0)
    wind_step_t: float | None = None
    gust_std: float = 0.3
    gust_tau: float = 8.0
    lag_tau: float = 0.08
    duration: float | None = None
    rate_hz: float = 50.0
    sim_hz: float = 200.0
    wind_rate_hz: float = 10.0
    acceptance_radius: float = 15.0
    guidance_gain: float = 0.6
    excitation: float = 0.35
    excitation_hold: tuple[float, float] = (1.0, 4.0)
    start_heading: float | None = None
    altitude: float = 100.0
    pitch: float = 0.04
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    seed: int = 0
    t0: float = 1_760_000_000.0

    def __post_init__(self) -> None:
        wp = tuple((float(a), float(b)) for a, b in self.waypoints)
        if len(wp) < 2:
            raise InputError("a mission needs at least 2 waypoints")
        if not all(math.isfinite(v) for p in wp for v in p):
            raise InputError("waypoints must be finite numbers (x north, y east, m)")
        object.__setattr__(self, "waypoints", wp)
        wx, wy = (float(v) for v in self.wind)
        object.__setattr__(self, "wind", (wx, wy))
        sx, sy = (float(v) for v in self.wind_step)
        object.__setattr__(self, "wind_step", (sx, sy))
        if self.wind_step_t is not None and not (
                math.isfinite(self.wind_step_t) and self.wind_step_t >= 0.0):
            raise InputError(f"wind_step_t must be a time >= 0 s, got {self.wind_step_t!r}",
                             setting="wind_step_t")
        w = max(math.hypot(wx, wy), math.hypot(wx + sx, wy + sy)) + 3.0 * self.gust_std
        if not w < self.model.airspeed:
            raise InputError(
                f"wind |w| + 3 gust_std = {w:.2f} m/s must stay below the airspeed "
                f"{self.model.airspeed} m/s (the paper's Assumption 1); lower wind or gust_std",
                setting=("wind", "gust_std"),
            )
        for name in ("gust_std", "lag_tau", "excitation", "altitude", "acceptance_radius"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"{name} must be a finite number >= 0, got {v!r}", setting=name)
        if self.gust_tau <= 0.0 or self.guidance_gain <= 0.0:
            raise InputError("gust_tau and guidance_gain must be > 0")
        if self.duration is not None and not (self.duration > 0.0):
            raise InputError(f"duration must be > 0 s, got {self.duration!r}")
        if self.rate_hz <= 0.0 or self.wind_rate_hz <= 0.0:
            raise InputError("rate_hz and wind_rate_hz must be > 0")
        if not _is_multiple(self.sim_hz, self.rate_hz):
            raise InputError(f"sim_hz {self.sim_hz} must be an integer multiple of rate_hz")
        if not _is_multiple(self.rate_hz, self.wind_rate_hz):
            raise InputError(f"wind_rate_hz {self.wind_rate_hz} must divide rate_hz")
        lo, hi = self.excitation_hold
        if not 0.0 < lo <= hi:
            raise InputError("excitation_hold must be (min, max) with 0 < min <= max, s")

    @property
    def substeps(self) -> int:
        """Integration steps per output sample."""
        return round(self.sim_hz / self.rate_hz)

    @property
    def wind_every(self) -> int:
        """Output samples per wind-topic sample."""
        return round(self.rate_hz / self.wind_rate_hz)


def _is_multiple(a: float, b: float) -> bool:
    q = a / b
    return q >= 1.0 and abs(q - round(q)) < 1e-9
