"""Format-specific role defaults applied before :func:`sttlog.io.roles.choose_roles`.

A PX4 ULog names its topics by uORB name, and some roles have several candidates of one
type (``wind`` and ``estimator_wind``; ``vehicle_odometry`` and the joined local position)
or of types that differ by PX4 generation (``wind_estimate`` up to 1.11): there the first
PX4 topic of the role's list that the log has is taken (:data:`ulog_source.DEFAULT_TOPICS`),
unless a flag or the config file names one. The rudder channel of actuator_servos /
actuator_controls / actuator_outputs is proposed from the log's parameters (or, for mixer-era
outputs, from the data) when ``[rudder] servo_index`` is not set, and the PWM of
actuator_outputs is mapped by the log's own PWM parameters (:mod:`sttlog.io.ulog.channels`).
Other formats are left as they are.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from sttlog.io.adapters.base import surface_mapping
from sttlog.io.adapters.px4 import CONTROLS, INDEX_YAW, OUTPUTS, SERVOS
from sttlog.io.config import ReadConfig
from sttlog.io.readinfo import RudderChannel
from sttlog.io.roles import RoleChoice
from sttlog.io.summary import LogSummary


@dataclass(frozen=True)
class FormatDefaults:
    """The config to choose roles with, and the roles defaulted here (role -> why)."""

    cfg: ReadConfig
    defaulted: tuple[str, ...]
    why: tuple[tuple[str, str], ...] = ()


def format_defaults(summary: LogSummary, cfg: ReadConfig) -> FormatDefaults:
    """PX4 ULog: preferred topic per role; other formats: ``cfg`` unchanged."""
    if summary.fmt != "ulog":
        return FormatDefaults(cfg, ())
    from sttlog.io.ulog.source import DEFAULT_TOPICS

    have = {c.topic for c in summary.channels if c.count > 0}
    prop = summary.extra.get("rudder_proposal")
    topics, done, why = dict(cfg.topics), [], []
    for role, prefs in DEFAULT_TOPICS.items():
        if role in topics:
            continue
        present = [t for t in prefs if t in have]
        if not present:
            continue
        pick = present[0]
        if (role == "rudder" and pick == "actuator_outputs" and prop is not None
                and prop.output_topic in have):
            pick = prop.output_topic  # the output instance the parameters or data name
        topics[role] = pick
        done.append(role)
        others = [t for t in present if t != pick]
        why.append((role, "PX4 topic" + (f"; preferred over {', '.join(others)}"
                                          if others else "")))
    return FormatDefaults(replace(cfg, topics=topics), tuple(done), tuple(why))


def relabel(choices: dict[str, RoleChoice], defaulted: tuple[str, ...],
            why: tuple[tuple[str, str], ...] = ()) -> dict[str, RoleChoice]:
    """Mark the roles filled by :func:`format_defaults` as detected (and why)."""
    reasons = dict(why)
    return {r: (replace(c, how=f"detected ({reasons.get(r, 'PX4 topic')})")
                if r in defaulted else c) for r, c in choices.items()}


def _servo_for(summary: LogSummary, topic: str, channel: int, prop: Any
               ) -> tuple[Any, str]:
    """The PWM range of ``output[channel]`` of ``topic`` from the log's parameters."""
    from sttlog.io.ulog.channels import DRIVER_TOPICS, servo_range

    params = summary.extra.get("parameters", {})
    if prop is not None and prop.driver and prop.output_topic == topic and prop.output == channel:
        driver = prop.driver
    else:
        driver = next((d for d, t in DRIVER_TOPICS.items() if t == topic), None)
    if driver is None:
        return None, (f"{topic} is taken to be no PWM_MAIN/PWM_AUX output: no PWM range "
                      "from the parameters")
    rng = servo_range(params, driver, channel + 1)
    if rng is None:
        return None, (f"no {driver}_MIN{channel + 1}/MAX{channel + 1} (nor a global "
                      f"{driver}_MIN/MAX) in the log's parameters")
    return rng, rng.source


def rudder_channel(summary: LogSummary, choices: dict[str, RoleChoice], cfg: ReadConfig
                   ) -> tuple[ReadConfig, RudderChannel | None]:
    """Fill ``servo_index`` and the surface mapping from the ULog where the config leaves
    them unset.

    Returns the config and the channel read as the rudder, for ``ReadInfo.px4`` and
    ``sttlog info`` (None: not a ULog, or the rudder is not a servo/control/output topic).
    """
    prop = summary.extra.get("rudder_proposal")
    ch = choices.get("rudder")
    if summary.fmt != "ulog" or ch is None or ch.schema not in (SERVOS, OUTPUTS, CONTROLS):
        return cfg, None
    field = "output" if ch.schema == OUTPUTS else "control"
    rec: dict[str, Any] = {"rudder_topic": ch.topic, "field": field,
                           "proposal": prop.why if prop is not None else None}
    if cfg.servo_index is not None:
        rec.update(channel=cfg.servo_index, source="config",
                   why=f"{field}[{cfg.servo_index}] from [rudder] servo_index"
                       + (f"; the log proposes {prop.why}" if prop is not None else ""))
    elif ch.schema == CONTROLS:
        rec.update(channel=INDEX_YAW, source="message",
                   why=f"control[{INDEX_YAW}]: the yaw command (ActuatorControls.INDEX_YAW), "
                       "which the mixer sends to the rudder")
        cfg = replace(cfg, servo_index=INDEX_YAW)
    else:
        idx = None
        if prop is not None:
            idx = prop.servo if ch.schema == SERVOS else (
                prop.output if prop.output_topic in (None, ch.topic) else None)
        if idx is None:
            why = prop.why if prop is not None else "no proposal"
            if (ch.schema == OUTPUTS and prop is not None and prop.output is not None):
                why += f"; that is not {ch.topic}: set [rudder] servo_index"
            rec.update(channel=None, source=None, why=why)
            return cfg, RudderChannel(**rec)
        assert prop is not None
        src = prop.source if ch.schema == OUTPUTS else "parameters"
        rec.update(channel=idx, source=src, why=f"{field}[{idx}]: {prop.why}")
        cfg = replace(cfg, servo_index=idx)
    if ch.schema == OUTPUTS:
        assert cfg.servo_index is not None
        rng, where = _servo_for(summary, ch.topic, cfg.servo_index, prop)
        m = surface_mapping(cfg, "pwm", rng, where)
        if m is None and cfg.full_throw is not None:
            rec["surface"] = (f"[rudder] full_throw is set but {where}: set [rudder] scale "
                              "and offset (rad = scale * PWM + offset)")
            return cfg, RudderChannel(**rec)
        missing = (f"not set: give [rudder] full_throw (rad at the PWM max); {where}"
                   if rng is not None else f"not set: {where}; give [rudder] scale and offset")
    else:
        m = surface_mapping(cfg, "normalized")
        missing = "not set: give [rudder] full_throw (rad at normalized +1)"
    rec["surface"] = m.describe() if m is not None else missing
    return (replace(cfg, surface=m) if m is not None else cfg), RudderChannel(**rec)
