"""Side inputs checked before use: numbers by type and range, text files by kind, size and
encoding, and every message on one line.

The limits are the one place for the range of each number sttlog takes from a user (the
planner's and the model's, the reader config's, the options'), each with its unit; they
are chosen to hold every real vehicle and log with a wide margin while keeping the
arithmetic far from overflow, underflow and lost precision (docs/cli.md, "Input limits").
"""

from __future__ import annotations

import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from sttlog.errors import InputError


@dataclass(frozen=True)
class Limit:
    """The accepted range of a number: ``lo <= value <= hi`` (of ``|value|`` when
    ``magnitude``), in ``unit``; ``integer``: a whole number (not a bool)."""

    lo: float
    hi: float
    unit: str = ""
    magnitude: bool = False
    integer: bool = False

    def text(self) -> str:
        """The range as the error message states it."""
        v = "|value|" if self.magnitude else "value"
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.lo:g} <= {v} <= {self.hi:g}{unit}"


# -- the vehicle model (sttlog.model.VehicleModel) and the planners ------------------------
#: V, m/s: a hovering-speed glider to a fast jet; with rho = V / (|a_psi| delta_max) at
#: most 1e6 / 1e-6 m the geometry stays within doubles' precision.
AIRSPEED = Limit(0.1, 1000.0, "m/s")
#: |a_psi|, 1/s (eq. 17): 5e-324 is not a vehicle but a division by zero.
A_PSI = Limit(1e-3, 1e3, "1/s", magnitude=True)
#: |a_beta|, rad/rad (eq. 18); 0 is the bank-to-turn model.
A_BETA = Limit(0.0, 100.0, "rad/rad", magnitude=True)
#: delta_r_max, rad (eq. 26): a surface deflects less than a quarter turn.
DELTA_MAX = Limit(1e-3, math.pi / 2, "rad")
#: A planner's position coordinate, m: 10,000 km, a local frame's reach on the Earth.
POSITION = Limit(0.0, 1e7, "m", magnitude=True)
#: A planner's heading, rad: beyond 1e4 rad (1,600 turns) a double's step exceeds 1e-12
#: rad, and at 1e308 no digit of the angle is left.
HEADING = Limit(0.0, 1e4, "rad", magnitude=True)
#: A wind component, m/s (the wind must also be slower than the airspeed).
WIND = Limit(0.0, 1000.0, "m/s", magnitude=True)

# -- the reader's config (sttlog.io.config) ------------------------------------------------
#: [timebase] rate_hz: the table's rate; a row per sample of a 1 kHz pose at most.
RATE_HZ = Limit(0.1, 1000.0, "Hz")
#: [timebase] max_gap_s, s.
MAX_GAP_S = Limit(1e-3, 3600.0, "s")
#: [rudder] scale, rad per unit of the topic's value (a microradian to 1000 rad per unit).
RUDDER_SCALE = Limit(1e-6, 1e3, "rad per unit", magnitude=True)
#: [rudder] offset, rad.
RUDDER_OFFSET = Limit(0.0, math.pi, "rad", magnitude=True)
#: [rudder] servo_index: an array element (ActuatorServos 8, RCOut 32 channels ...).
SERVO_INDEX = Limit(0, 1023, integer=True)
#: [rudder] pwm_min, pwm_max, pwm_trim: servo pulse widths, us.
PWM_US = Limit(100.0, 5000.0, "us")
#: [window] start/end in seconds from the log's start: 1e9 s (31 years) keeps ns in int64.
WINDOW_S = Limit(0.0, 1e9, "s")

# -- options --------------------------------------------------------------------------------
#: identify --lag: the actuator's first-order lag time constant, s.
LAG_S = Limit(0.0, 10.0, "s")
#: analyze --acceptance-radius, m.
ACCEPTANCE_RADIUS = Limit(0.01, 1e5, "m")

# -- text files -----------------------------------------------------------------------------
#: A --config TOML file, bytes.
CONFIG_BYTES = 1 << 20
#: A --waypoints file, bytes (about 200,000 CSV rows).
WAYPOINTS_BYTES = 8 << 20
#: Waypoints in a file: a mission of more is not flown (and each leg is planned).
MAX_WAYPOINTS = 10_000
#: A plan-batch CSV file, bytes.
CASES_BYTES = 64 << 20


def number(name: str, value: object, limit: Limit, *, setting: str | None = None) -> float:
    """``value`` as a float, checked against ``limit``.

    Parameters
    ----------
    name : str
        How the message names the value (``"rudder.scale"``, ``"airspeed"``).
    value : object
        What the user gave (a TOML value, an option).
    limit : Limit
    setting : str, optional
        The setting the error names (sttlog.errors); default ``name``.

    Raises
    ------
    InputError
        Not a number (a bool, a string ...), NaN, inf, not whole (``limit.integer``) or
        outside the range; the message names ``name``, the range and its unit.
    """
    kind = "a whole number" if limit.integer else "a number"
    unit = f" ({limit.unit})" if limit.unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{name} must be {kind}{unit}, got {value!r}",
                         setting=setting or name)
    if limit.integer and not isinstance(value, int):
        raise InputError(f"{name} must be {kind}{unit}, got {value!r}", setting=setting or name)
    v = float(value)
    mag = abs(v) if limit.magnitude else v
    if not math.isfinite(v) or not limit.lo <= mag <= limit.hi:
        raise InputError(f"{name} must be {kind} with {limit.text()}, got {value!r}",
                         setting=setting or name)
    return v


def in_planner_range(s: tuple[float, ...], g: tuple[float, ...], w: tuple[float, ...]
                     ) -> bool:
    """Whether a planner case ``start``, ``goal`` (x, y, psi) and ``wind`` (w_x, w_y) is
    inside :data:`POSITION`, :data:`HEADING` and :data:`WIND` (NaN is not)."""
    p, h, v = POSITION.hi, HEADING.hi, WIND.hi
    return (abs(s[0]) <= p and abs(s[1]) <= p and abs(g[0]) <= p and abs(g[1]) <= p
            and abs(s[2]) <= h and abs(g[2]) <= h and abs(w[0]) <= v and abs(w[1]) <= v)


def check_planner_case(s: tuple[float, ...], g: tuple[float, ...], w: tuple[float, ...]
                       ) -> None:
    """Raise InputError naming the first coordinate of a planner case out of its range."""
    for name, seq in (("start", s), ("goal", g)):
        number(f"{name} x", seq[0], POSITION, setting=name)
        number(f"{name} y", seq[1], POSITION, setting=name)
        number(f"{name} psi", seq[2], HEADING, setting=name)
    number("wind w_x", w[0], WIND, setting="wind")
    number("wind w_y", w[1], WIND, setting="wind")


def read_text(path: str | os.PathLike[str], what: str, max_bytes: int) -> str:
    """The text of a small side-input file, checked before it is read.

    Only a regular file is opened (a folder, a FIFO or a device is refused before any
    read, so none can block or stream forever); one over ``max_bytes`` is refused; the
    bytes must be UTF-8 (a byte-order mark is allowed).

    Parameters
    ----------
    path : path
    what : str
        What the file is, for the message ("config file", "waypoints file").
    max_bytes : int

    Raises
    ------
    InputError
        Missing, not a regular file, too large, unreadable or not UTF-8 text; one line
        naming the file.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{what} {p} does not exist") from None
    except OSError as err:
        raise InputError(f"{what} {p} cannot be read: {err.strerror or err}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {p} is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {p} is not a regular file (a FIFO, a socket or a device); "
                         "give a file")
    if st.st_size > max_bytes:
        raise InputError(f"{what} {p} is {st.st_size:,} bytes; at most {max_bytes:,} are "
                         "read (is it the right file?)")
    try:
        with p.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as err:
        raise InputError(f"{what} {p} cannot be read: {err.strerror or err}") from None
    if len(data) > max_bytes:  # grew since the stat
        raise InputError(f"{what} {p} is over {max_bytes:,} bytes (is it the right file?)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {p} is not UTF-8 text (byte {err.start}: "
                         f"0x{data[err.start]:02x}); is it a binary file?") from None


def one_line(message: str) -> str:
    """``message`` on one line: its lines stripped and joined with "; ", lines of only
    markers (a YAML error's ``^``) and blank lines dropped."""
    parts = [ln.strip() for ln in str(message).splitlines()]
    parts = [ln for ln in parts if ln and set(ln) - set("^~ ")]
    return "; ".join(parts)
