"""Adapters for the px4_msgs types that PX4 ULogs carry beyond the ROS 2 bridge's, registered
in :data:`sttlog.io.adapters.ADAPTERS` on import (the reader imports this module).

- ``actuator_outputs`` (px4_msgs/msg/ActuatorOutputs): ``output[16]`` as the driver writes
  it (PWM us, or -1..1 for some drivers); ``[rudder] servo_index`` picks the channel and
  ``scale``/``offset`` give radians: delta_r = scale * output + offset (for PWM centred at
  1500 us and 0.35 rad at 2000 us: scale = 0.0007, offset = -1.05).
- ``navigator_mission_item`` (px4_msgs/msg/NavigatorMissionItem): mission waypoints, one per
  ``sequence_current`` in the order first seen; latitude/longitude projected onto the local
  NED frame of ``vehicle_local_position`` (its ``ref_lat``/``ref_lon``) by the ULog source,
  which hands them over as the fields ``north`` and ``east`` (m).
"""

from __future__ import annotations

import numpy as np

from sttlog.errors import LogError
from sttlog.io.adapters import (
    ADAPTERS,
    Adapter,
    RoleSignal,
    _f,
    _px4_time,
    _scaled,
    _signal,
)
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig

OUTPUTS = "px4_msgs/msg/ActuatorOutputs"
MISSION_ITEM = "px4_msgs/msg/NavigatorMissionItem"


def _outputs(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _px4_time(c, cfg)
    col = c.get("output")
    arr = np.asarray(col.uniform("output") if isinstance(col, Ragged) else col, dtype=float)
    if cfg.servo_index is None:
        raise LogError(
            f"{c.topic} (ActuatorOutputs) has {arr.shape[1]} channels: set [rudder] "
            "servo_index (the output whose <DRIVER>_FUNC<n> parameter is 201 + the rudder "
            "servo; index n - 1), scale and offset (rad = scale * output + offset) in the "
            "--config file"
        )
    if cfg.servo_index >= arr.shape[1]:
        raise LogError(f"{c.topic}: servo_index {cfg.servo_index} out of range: "
                       f"output[{arr.shape[1]}]")
    v, note = _scaled(c, cfg, arr[:, cfg.servo_index], "raw output units (PWM us)", None)
    return _signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"output[{cfg.servo_index}]", note])


def _mission(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _px4_time(c, cfg)
    seq = np.asarray(c.get("sequence_current"), dtype=np.int64)
    north, east = _f(c, "north"), _f(c, "east")
    _, first = np.unique(seq, return_index=True)
    keep = np.sort(first)
    notes.append(f"{len(keep)} mission items (one per sequence_current), lat/lon projected "
                 "onto the local NED frame (vehicle_local_position ref_lat/ref_lon)")
    return _signal(role, c, t[keep[-1:]] if len(keep) else t[:0], clock,
                   {"x": north[keep], "y": east[keep]}, notes)


ADAPTERS[("rudder", OUTPUTS)] = Adapter(
    FieldRequest(("timestamp", "timestamp_sample", "output")), _outputs)
ADAPTERS[("waypoints", MISSION_ITEM)] = Adapter(
    FieldRequest(("timestamp", "sequence_current", "north", "east")), _mission)
