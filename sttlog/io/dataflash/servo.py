"""Which servo output is the rudder, and its PWM range, from ArduPilot's parameters.

ArduPilot (3.8 and later) gives every servo output n (1-based) a function,
``SERVOn_FUNCTION`` (21 = rudder, 4 = aileron, 19 = elevator, 70 = throttle, ...), and a
calibration ``SERVOn_MIN``, ``SERVOn_MAX``, ``SERVOn_TRIM`` (us) and ``SERVOn_REVERSED``
(0/1). The RCOU message logs output n as its column ``C<n>`` (PWM us, n = 1..14). The
config may name the channel itself (``[rudder] servo_index``: 0-based, so servo_index 3
is SERVO4 and RCOU C4) or another surface function (``[rudder] servo_function``).
"""

from __future__ import annotations

from dataclasses import dataclass

from sttlog.errors import InputError, LogError
from sttlog.io.config import ReadConfig
from sttlog.io.surface import ServoRange, SurfaceMapping

RUDDER_FUNCTION = 21
#: SERVOn_FUNCTION values named in messages (ArduPilot SRV_Channel::Aux_servo_function_t).
FUNCTION_NAMES: dict[int, str] = {
    0: "disabled", 1: "RC passthrough", 2: "flap", 4: "aileron", 19: "elevator",
    21: "rudder", 26: "ground steering", 70: "throttle", 77: "elevon left",
    78: "elevon right", 79: "V-tail left", 80: "V-tail right",
}
#: RCOU logs outputs 1..14 (RCO2 and RCO3 the others).
RCOU_CHANNELS = 14
#: ArduPilot's defaults of SERVOn_MIN/MAX/TRIM/REVERSED.
DEFAULT_RANGE = {"MIN": 1100.0, "MAX": 1900.0, "TRIM": 1500.0, "REVERSED": 0.0}


def function_name(f: int) -> str:
    """``21 (rudder)``: a SERVOn_FUNCTION value with its name where known."""
    return f"{f} ({FUNCTION_NAMES[f]})" if f in FUNCTION_NAMES else str(f)


@dataclass(frozen=True)
class RudderServo:
    """The rudder's servo output and calibration.

    ``servo``: n of SERVOn and RCOU ``C<n>`` (None: not found); ``source``: "parameters"
    (from SERVOn_FUNCTION) or "config" (``[rudder] servo_index``); ``why``: one sentence;
    ``servo_range``: from SERVOn_MIN/MAX/TRIM/REVERSED (None when ``servo`` is None);
    ``range_source``: where those came from.
    """

    servo: int | None
    source: str | None
    why: str
    servo_range: ServoRange | None = None
    range_source: str = ""

    @property
    def column(self) -> str | None:
        """The RCOU column of the servo, ``C<n>``."""
        return None if self.servo is None else f"C{self.servo}"


def _functions(params: dict[str, float]) -> dict[int, int]:
    out = {}
    for k, v in params.items():
        if k.startswith("SERVO") and k.endswith("_FUNCTION"):
            num = k[5:-9]
            if num.isdigit():
                out[int(num)] = int(v)
    return dict(sorted(out.items()))


def _range(params: dict[str, float], n: int, changed: dict[str, list[float]]
           ) -> tuple[ServoRange, str]:
    keys = {k: f"SERVO{n}_{k}" for k in DEFAULT_RANGE}
    have = {k: params[p] for k, p in keys.items() if p in params}
    missing = [keys[k] for k in DEFAULT_RANGE if k not in have]
    vals = {k: have.get(k, d) for k, d in DEFAULT_RANGE.items()}
    src = f"SERVO{n}_MIN/MAX/TRIM/REVERSED (log parameters)"
    if missing:
        src = (f"SERVO{n}_* (log parameters; {', '.join(missing)} not in the log: "
               "ArduPilot's defaults)")
    moved = [p for p in keys.values() if p in changed]
    if moved:
        src += f"; {', '.join(moved)} changed during the log: the first value is used"
    try:
        rng = ServoRange(vals["MIN"], vals["MAX"], vals["TRIM"], vals["REVERSED"] != 0, src)
    except InputError as err:
        raise LogError(f"SERVO{n} calibration in the log cannot be used: {err}") from err
    return rng, src


def rudder_servo(params: dict[str, float], cfg: ReadConfig,
                 changed: dict[str, list[float]] | None = None) -> RudderServo:
    """The rudder servo: ``[rudder] servo_index`` if set, else the output whose
    ``SERVOn_FUNCTION`` is ``[rudder] servo_function`` (default 21, rudder)."""
    changed = changed or {}
    funcs = _functions(params)
    want = cfg.servo_function if cfg.servo_function is not None else RUDDER_FUNCTION
    listing = ", ".join(f"SERVO{n}_FUNCTION = {f}" for n, f in funcs.items() if f) or "none"
    if cfg.servo_index is not None:
        n = cfg.servo_index + 1
        said = (f"; the parameters say SERVO{n}_FUNCTION = {function_name(funcs[n])}"
                if n in funcs else "")
        why = f"SERVO{n} (RCOU C{n}) from [rudder] servo_index = {cfg.servo_index}{said}"
        source = "config"
    else:
        hits = [n for n, f in funcs.items() if f == want]
        named = ("from [rudder] servo_function" if cfg.servo_function is not None
                 else "the rudder function")
        if not funcs:
            return RudderServo(None, None, "no SERVOn_FUNCTION parameters in the log (PARM "
                               "messages): set [rudder] servo_index (0-based: SERVOn is n - 1) "
                               "in the config")
        if not hits:
            return RudderServo(None, None, f"no servo output has SERVOn_FUNCTION = "
                               f"{function_name(want)} ({named}); the log has {listing}: set "
                               "[rudder] servo_index (0-based: SERVOn is n - 1) or "
                               "servo_function in the config")
        n = hits[0]
        why = f"SERVO{n}_FUNCTION = {function_name(want)}, {named}"
        if len(hits) > 1:
            why += (f"; SERVO{hits} all have it: SERVO{n} is taken, [rudder] servo_index "
                    "picks another")
        if f"SERVO{n}_FUNCTION" in changed:
            why += f"; SERVO{n}_FUNCTION changed during the log"
        source = "parameters"
    if not 1 <= n <= RCOU_CHANNELS:
        raise LogError(f"the rudder is SERVO{n}: the RCOU message logs outputs 1 to "
                       f"{RCOU_CHANNELS} only (RCO2/RCO3 are not read); set [rudder] "
                       "servo_index to an output RCOU logs")
    rng, src = _range(params, n, changed)
    return RudderServo(n, source, why, rng, src)


def surface_mapping(rs: RudderServo, cfg: ReadConfig) -> SurfaceMapping:
    """RCOU PWM -> delta_r: the servo range and ``[rudder] full_throw`` (or, without
    full_throw, ``[rudder] scale``/``offset`` on the PWM value itself).

    Raises
    ------
    LogError
        No servo found, or neither full_throw nor scale is set (says which to set).
    """
    if rs.servo is None or rs.servo_range is None:
        raise LogError(f"RCOU rudder channel: {rs.why}")
    where = "config" if rs.source == "config" else "log parameters"
    channel = (f"RCOU C{rs.servo}", f"{rs.why} ({where})")
    if cfg.full_throw is not None:
        return SurfaceMapping("pwm", full_throw=cfg.full_throw, servo=rs.servo_range,
                              sources=(channel, ("min/max/trim/reversed", rs.range_source),
                                       ("full_throw", "[rudder] full_throw (config)")))
    if cfg.rudder_scale is not None:
        return SurfaceMapping("scaled", scale=cfg.rudder_scale, offset=cfg.rudder_offset,
                              sources=(channel, ("scale, offset",
                                                 "[rudder] scale/offset (config), on PWM us")))
    raise LogError(f"RCOU C{rs.servo} gives the rudder in PWM us ({rs.why}): set [rudder] "
                   "full_throw (the surface angle, rad, at the servo's max; the range comes "
                   f"from {rs.range_source}) in the config")
