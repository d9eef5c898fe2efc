"""One surface mapping for every source: raw command -> normalized (-1..1) -> rad.

Two steps, each number with where it came from (for ``sttlog info`` and the reports):

1. PWM (us) -> normalized, from the log's own servo parameters (:class:`ServoRange`:
   ArduPilot ``SERVOn_MIN/MAX/TRIM/REVERSED``; PX4 ``PWM_MAIN_*``/``PWM_AUX_*`` or the
   output module's ``*_MIN``/``*_MAX``/``*_TRIM``). Piecewise linear about the trim, as the
   autopilots compute it: (pwm - trim) / (max - trim) above the trim, (pwm - trim) /
   (trim - min) below, negated when reversed.
2. normalized -> rad by one number, ``[rudder] full_throw``: the surface angle, rad, at
   normalized +1 (and -full_throw at -1).

Sources that give neither PWM nor a normalized command (a Float64 in rad, a joint angle)
keep ``[rudder] scale`` / ``offset``: rad = scale * value + offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sttlog.errors import InputError


@dataclass(frozen=True)
class ServoRange:
    """A PWM output's calibration, us, and where each number came from.

    ``source``: e.g. ``"SERVO4_MIN/MAX/TRIM/REVERSED (log parameters)"``.
    """

    min_us: float
    max_us: float
    trim_us: float
    reversed: bool = False
    source: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.min_us) and np.isfinite(self.max_us)
                and np.isfinite(self.trim_us)):
            raise InputError(f"servo range must be finite, got min {self.min_us}, "
                             f"trim {self.trim_us}, max {self.max_us} us")
        if not self.min_us < self.max_us:
            raise InputError(f"servo range: min {self.min_us} us must be below max "
                             f"{self.max_us} us ({self.source or 'servo parameters'})")
        if not self.min_us <= self.trim_us <= self.max_us:
            raise InputError(f"servo range: trim {self.trim_us} us outside [{self.min_us}, "
                             f"{self.max_us}] us ({self.source or 'servo parameters'})")


def pwm_to_normalized(pwm_us: np.ndarray, rng: ServoRange) -> np.ndarray:
    """PWM, us -> normalized surface command in [-1, 1] (piecewise about the trim).

    Values outside [min, max] are clipped to +-1; NaN stays NaN. A side of zero width
    (trim = min or trim = max) maps to 0 on that side.
    """
    p = np.asarray(pwm_us, dtype=float)
    up, down = rng.max_us - rng.trim_us, rng.trim_us - rng.min_us
    with np.errstate(invalid="ignore", divide="ignore"):
        hi = np.where(up > 0, (p - rng.trim_us) / (up if up > 0 else 1.0), 0.0)
        lo = np.where(down > 0, (p - rng.trim_us) / (down if down > 0 else 1.0), 0.0)
    n = np.clip(np.where(p >= rng.trim_us, hi, lo), -1.0, 1.0)
    n = np.where(np.isnan(p), np.nan, n)
    return -n if rng.reversed else n


@dataclass(frozen=True)
class SurfaceMapping:
    """How a rudder topic's raw values become delta_r, rad.

    ``kind``: ``"pwm"`` (servo range, then full_throw), ``"normalized"`` (full_throw) or
    ``"scaled"`` (scale and offset). ``sources``: number name -> where it came from.
    """

    kind: str
    full_throw: float | None = None
    servo: ServoRange | None = None
    scale: float | None = None
    offset: float = 0.0
    sources: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in ("pwm", "normalized", "scaled"):
            raise InputError(f"surface mapping kind must be pwm, normalized or scaled, got "
                             f"{self.kind!r}")
        if self.kind == "pwm" and self.servo is None:
            raise InputError("a PWM surface needs its servo range (min, max, trim)")
        if self.kind in ("pwm", "normalized") and self.full_throw is None:
            raise InputError("set [rudder] full_throw: the surface angle, rad, at normalized "
                             "+1 (the servo at its max)")
        if self.kind == "scaled" and self.scale is None:
            raise InputError("set [rudder] scale (rad per unit of the topic's value)")

    def to_rad(self, raw: np.ndarray) -> np.ndarray:
        """Raw topic values -> delta_r, rad."""
        r = np.asarray(raw, dtype=float)
        if self.kind == "scaled":
            assert self.scale is not None
            scaled: np.ndarray = r * self.scale + self.offset  # typed: numpy's stubs say Any
            return scaled
        assert self.full_throw is not None
        n = pwm_to_normalized(r, self.servo) if self.kind == "pwm" and self.servo else r
        rad: np.ndarray = n * self.full_throw
        return rad

    def describe(self) -> str:
        """One line for ``sttlog info`` and the reports."""
        src = "; ".join(f"{k} from {v}" for k, v in self.sources)
        if self.kind == "scaled":
            body = f"delta_r = {self.scale} * value + {self.offset} rad"
        elif self.kind == "normalized":
            body = f"delta_r = {self.full_throw} rad * normalized command"
        else:
            s = self.servo
            assert s is not None
            body = (f"PWM -> normalized about trim {s.trim_us:g} us (min {s.min_us:g}, max "
                    f"{s.max_us:g}{', reversed' if s.reversed else ''}), then "
                    f"delta_r = {self.full_throw} rad * normalized")
        return f"{body}{' (' + src + ')' if src else ''}"
