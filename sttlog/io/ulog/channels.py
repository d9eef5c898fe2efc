"""Which PX4 output is the rudder, and how its PWM maps to a normalized command.

Two generations of PX4 output configuration:

- Control allocation (PX4 >= 1.13 with ``SYS_CTRL_ALLOC`` = 1, always from 1.14):
  ``CA_SV_CS<i>_TYPE = 4`` marks servo i (0-based) as the rudder (``actuator_servos.control[i]``),
  ``<DRIVER>_FUNC<n> = 201 + i`` puts it on output n (1-based) of that driver
  (``PWM_MAIN``, ``PWM_AUX``, ...), and the driver's ``<DRIVER>_MIN<n>``, ``_MAX<n>``,
  ``_CENT<n>`` (servo centre, from PX4 1.15; used where 800..2200 us) and the bitmask
  ``<DRIVER>_REV`` give the PWM: -1 -> min, 0 -> centre, +1 -> max (piecewise linear; without a
  centre, linear from min to max).
- Mixer files (PX4 <= 1.13): the mixer, a file on the SD card, says which output carries the
  yaw control; no parameter does. sttlog proposes the output whose PWM follows
  ``actuator_controls_*.control[2]`` (yaw) in the log itself (:func:`output_following`). The
  PWM range: ``PWM_MAIN_MIN<n>``/``PWM_MAIN_MAX<n>`` (-1: the global ``PWM_MAIN_MIN``/
  ``PWM_MAIN_MAX``, called ``PWM_MIN``/``PWM_MAX`` up to PX4 1.11), ``PWM_MAIN_TRIM<n>`` (a
  normalized offset added by the mixer, -0.2..0.2) and ``PWM_MAIN_REV<n>`` (0/1); the AUX
  outputs the same with ``PWM_AUX_``. PX4 computes pwm = mid + u (max - min) / 2 with
  u = +-(control + trim) (- when reversed), so the command is recovered about
  trim_us = mid +- trim (max - min) / 2 with the half range on both sides.

Output topic instances: ``actuator_outputs`` (instance 0) is taken for ``PWM_MAIN`` and
``actuator_outputs.1`` for ``PWM_AUX`` (the order PX4 starts its output drivers in on a board
with an I/O processor); other drivers name no instance.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sttlog.errors import InputError
from sttlog.io.surface import ServoRange

#: Rudder type in CA_SV_CS<i>_TYPE (PX4 control allocation).
RUDDER_TYPE = 4
#: Output function value of servo i (0-based) in <DRIVER>_FUNC<n> parameters: 201 + i.
SERVO_FUNCTION_BASE = 201
#: actuator_controls index of the yaw command (ActuatorControls.INDEX_YAW).
INDEX_YAW = 2
#: Output driver parameter prefix -> the actuator_outputs topic (instance) it is taken to be.
DRIVER_TOPICS: dict[str, str] = {"PWM_MAIN": "actuator_outputs", "PWM_AUX": "actuator_outputs.1"}
#: |Pearson r| an output must reach with the yaw control to be proposed as the rudder.
MIN_CORRELATION = 0.99


@dataclass(frozen=True)
class RudderProposal:
    """The rudder channel proposed from the log's parameters (or data).

    ``servo``: 0-based index i of the servo whose ``CA_SV_CS<i>_TYPE`` is 4 (Rudder), the
    ``control[i]`` of actuator_servos; ``output``: 0-based index into ``output[]`` of
    ``output_topic`` (None: not found); ``driver``: the output driver's parameter prefix
    (``PWM_MAIN``); ``why``: one sentence for meta and ``sttlog info``; ``source``: what the
    output was found from, "parameters" or "data" (:func:`output_following`).
    """

    servo: int | None
    output: int | None
    why: str
    driver: str | None = None
    output_topic: str | None = None
    source: str = "parameters"


def propose_rudder(params: Mapping[str, float]) -> RudderProposal:
    """Which servo is the rudder, from ``CA_SV_CS*_TYPE`` (4 = Rudder) and ``*_FUNC*``."""
    types = {int(m.group(1)): int(v) for k, v in params.items()
             if (m := re.fullmatch(r"CA_SV_CS(\d+)_TYPE", k))}
    if not types:
        return RudderProposal(None, None, "no CA_SV_CS*_TYPE parameters in the log: set "
                              "[rudder] servo_index in the config")
    rud = sorted(i for i, t in types.items() if t == RUDDER_TYPE)
    if not rud:
        listing = ", ".join(f"CA_SV_CS{i}_TYPE={t}" for i, t in sorted(types.items()))
        return RudderProposal(None, None, f"no servo has type 4 (Rudder) ({listing}): set "
                              "[rudder] servo_index in the config")
    i = rud[0]
    why = f"servo {i} (CA_SV_CS{i}_TYPE = 4, Rudder)"
    if len(rud) > 1:
        why += f"; servos {rud} are all rudders: the first taken, [rudder] servo_index picks"
    funcs = sorted((m.group(1), int(m.group(2))) for k, v in params.items()
                   if (m := re.fullmatch(r"([A-Z0-9_]+?)_FUNC(\d+)", k))
                   and int(v) == SERVO_FUNCTION_BASE + i)
    if not funcs:
        return RudderProposal(i, None, why)
    drv, n = funcs[0]
    topic = DRIVER_TOPICS.get(drv)
    why += f"; on output[{n - 1}] ({drv}_FUNC{n} = {SERVO_FUNCTION_BASE + i})"
    if topic is None:
        why += f" of the {drv} driver, whose actuator_outputs instance is not known"
    else:
        why += f" of {topic}"
    return RudderProposal(i, n - 1, why, drv, topic)


def output_following(outputs: np.ndarray, t_out: np.ndarray, control: np.ndarray,
                     t_ctl: np.ndarray) -> tuple[int, float] | None:
    """The output channel whose values follow ``control`` (the yaw command), and its r.

    ``outputs``: (n, k) PWM at ``t_out``; ``control``: (m,) normalized at ``t_ctl`` (same
    clock), interpolated onto ``t_out``. A channel is a candidate when it varies and
    |Pearson r| >= :data:`MIN_CORRELATION`; the highest wins (None: no candidate).
    """
    t_out, t_ctl = np.asarray(t_out, dtype=float), np.asarray(t_ctl, dtype=float)
    ok = (t_out >= t_ctl.min()) & (t_out <= t_ctl.max()) if len(t_ctl) else t_out < 0
    if ok.sum() < 10:
        return None
    c = np.interp(t_out[ok], t_ctl, np.asarray(control, dtype=float))
    o = np.asarray(outputs, dtype=float)[ok]
    fin = np.isfinite(c) & np.all(np.isfinite(o), axis=1)
    c, o = c[fin], o[fin]
    if len(c) < 10 or np.std(c) == 0:
        return None
    best: tuple[int, float] | None = None
    for k in range(o.shape[1]):
        if np.std(o[:, k]) == 0:
            continue
        r = float(np.corrcoef(o[:, k], c)[0, 1])
        if abs(r) >= MIN_CORRELATION and (best is None or abs(r) > abs(best[1])):
            best = (k, r)
    return best


def _int(params: Mapping[str, float], name: str) -> int | None:
    v = params.get(name)
    return None if v is None else round(v)


def servo_range(params: Mapping[str, float], driver: str, n: int) -> ServoRange | None:
    """The PWM range of output ``n`` (1-based) of ``driver`` (``PWM_MAIN``) from parameters.

    Control allocation (``<driver>_FUNC<n>`` present): min/max, centre where set, the
    ``<driver>_REV`` bit. Mixer era: per-output min/max or the global ones, trim and
    reversal (module docstring). None when the parameters give no min and max.
    """
    if f"{driver}_FUNC{n}" in params:
        lo, hi = _int(params, f"{driver}_MIN{n}"), _int(params, f"{driver}_MAX{n}")
        if lo is None or hi is None:
            return None
        rev = bool((_int(params, f"{driver}_REV") or 0) >> (n - 1) & 1)
        names = f"{driver}_MIN{n} = {lo}, {driver}_MAX{n} = {hi}"
        if lo > hi:  # PX4 swaps them: a reversed range
            lo, hi, rev = hi, lo, not rev
            names += " (min > max: reversed)"
        cent = _int(params, f"{driver}_CENT{n}")
        if cent is not None and 800 <= cent <= 2200 and lo <= cent <= hi:
            trim, names = float(cent), names + f", {driver}_CENT{n} = {cent}"
        else:
            trim = (lo + hi) / 2.0
        if f"{driver}_REV" in params:
            names += f", {driver}_REV bit {n - 1} = {int(rev)}"
        return _range(lo, hi, trim, rev, names)
    lo, lo_name = _mixer_limit(params, driver, "MIN", n)
    hi, hi_name = _mixer_limit(params, driver, "MAX", n)
    if lo is None or hi is None:
        return None
    trim = float(params.get(f"{driver}_TRIM{n}", 0.0))
    rev = bool(_int(params, f"{driver}_REV{n}") or 0)
    half, mid = (hi - lo) / 2.0, (hi + lo) / 2.0
    trim_us = mid + (-trim if rev else trim) * half
    names = f"{lo_name} = {lo}, {hi_name} = {hi}"
    if f"{driver}_TRIM{n}" in params:
        names += f", {driver}_TRIM{n} = {trim:g} (normalized: trim at {trim_us:g} us)"
    if f"{driver}_REV{n}" in params:
        names += f", {driver}_REV{n} = {int(rev)}"
    return _range(trim_us - half, trim_us + half, trim_us, rev, names)


def _range(lo: float, hi: float, trim: float, rev: bool, names: str) -> ServoRange | None:
    try:
        return ServoRange(float(lo), float(hi), float(trim), rev, f"{names} (log parameters)")
    except InputError:
        return None


def _mixer_limit(params: Mapping[str, float], driver: str, which: str, n: int
                 ) -> tuple[int | None, str]:
    """Per-output ``<driver>_<which><n>``, or the global one where it is -1 or absent."""
    own = _int(params, f"{driver}_{which}{n}")
    if own is not None and own >= 0:
        return own, f"{driver}_{which}{n}"
    globals_ = [f"{driver}_{which}"] + ([f"PWM_{which}"] if driver == "PWM_MAIN" else [])
    for g in globals_:
        v = _int(params, g)
        if v is not None and v >= 0:
            return v, g
    return None, ""
