"""Format-specific role defaults applied before :func:`sttlog.io.roles.choose_roles`.

A PX4 ULog names its topics by uORB name, and some roles have several candidates of one
type (``wind`` and ``estimator_wind``; ``vehicle_odometry`` and the joined local position):
there the PX4 topic preferred for the role is taken (:data:`ulog_source.DEFAULT_TOPICS`),
unless a flag or the config file names one. The rudder channel of actuator_servos /
actuator_outputs is proposed from the log's parameters when ``[rudder] servo_index`` is
not set. Other formats are left as they are.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from sttlog.io.adapters.px4 import OUTPUTS, SERVOS
from sttlog.io.config import ReadConfig
from sttlog.io.readinfo import RudderChannel
from sttlog.io.roles import RoleChoice
from sttlog.io.summary import LogSummary


@dataclass(frozen=True)
class FormatDefaults:
    """The config to choose roles with and the roles defaulted here."""

    cfg: ReadConfig
    defaulted: tuple[str, ...]


def format_defaults(summary: LogSummary, cfg: ReadConfig) -> FormatDefaults:
    """PX4 ULog: preferred topic per role; other formats: ``cfg`` unchanged."""
    if summary.fmt != "ulog":
        return FormatDefaults(cfg, ())
    from sttlog.io.ulog.source import DEFAULT_TOPICS

    have = {c.topic for c in summary.channels if c.count > 0}
    topics, done = dict(cfg.topics), []
    for role, prefs in DEFAULT_TOPICS.items():
        if role in topics:
            continue
        pick = next((t for t in prefs if t in have), None)
        if pick is not None:
            topics[role] = pick
            done.append(role)
    return FormatDefaults(replace(cfg, topics=topics), tuple(done))


def relabel(choices: dict[str, RoleChoice], defaulted: tuple[str, ...]) -> dict[str, RoleChoice]:
    """Mark the roles filled by :func:`format_defaults` as detected (PX4 topic name)."""
    return {r: (replace(c, how="detected (PX4 topic)") if r in defaulted else c)
            for r, c in choices.items()}


def rudder_channel(summary: LogSummary, choices: dict[str, RoleChoice], cfg: ReadConfig
                   ) -> tuple[ReadConfig, RudderChannel | None]:
    """Fill ``servo_index`` from the ULog's parameters where the config leaves it unset.

    Returns the config and the channel read as the rudder (for ``ReadInfo.px4`` and
    ``sttlog info``; None: no proposal, or the rudder is not actuator_servos/outputs).
    """
    prop = summary.extra.get("rudder_proposal")
    ch = choices.get("rudder")
    if prop is None or ch is None or ch.schema not in (SERVOS, OUTPUTS):
        return cfg, None
    field = "control" if ch.schema == SERVOS else "output"
    if cfg.servo_index is not None:
        return cfg, RudderChannel(
            ch.topic, field, prop.why, cfg.servo_index, "config",
            f"{field}[{cfg.servo_index}] from [rudder] servo_index; the parameters propose "
            f"{prop.why}")
    idx = prop.servo if ch.schema == SERVOS else prop.output
    if idx is None:
        return cfg, RudderChannel(ch.topic, field, prop.why, None, None, prop.why)
    return (replace(cfg, servo_index=idx),
            RudderChannel(ch.topic, field, prop.why, idx, "parameters",
                          f"{field}[{idx}]: {prop.why}"))
