"""Write a simulated flight as a ROS 2 MCAP bag with standard message types, plus truth JSON.

Topics (REP-103 frames): ``/odom`` nav_msgs/msg/Odometry (pose in ENU ``map``, twist in the
FLU body ``base_link``), ``/wind`` geometry_msgs/msg/Vector3Stamped (ENU, m/s), ``/rudder``
std_msgs/msg/Float64 (delta_r, rad), ``/airspeed`` std_msgs/msg/Float64 (m/s) and
``/waypoints`` nav_msgs/msg/Path (ENU), written once at the start. The truth is also kept
in the file as an MCAP metadata record ``sttlog_truth`` (key ``json``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap_ros2.writer import Writer

from sttlog.atomic import atomic_output
from sttlog.errors import InputError
from sttlog.io.ros.msgdefs import schema_text
from sttlog.sim.result import SimResult
from sttlog.sim.ros_fields import ros_samples

TOPICS: dict[str, tuple[str, str]] = {
    "pose": ("/odom", "nav_msgs/msg/Odometry"),
    "wind": ("/wind", "geometry_msgs/msg/Vector3Stamped"),
    "rudder": ("/rudder", "std_msgs/msg/Float64"),
    "airspeed": ("/airspeed", "std_msgs/msg/Float64"),
    "waypoints": ("/waypoints", "nav_msgs/msg/Path"),
}

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def write_mcap(
    result: SimResult,
    path: str | os.PathLike[str],
    *,
    compression: str = "zstd",
    chunk_size: int = 1 << 20,
    airspeed: bool = True,
    rudder: bool = True,
    wind: bool = True,
    truth_json: bool = True,
) -> Path:
    """Write ``result`` to ``path`` (.mcap), atomically, and its truth JSON beside it.

    Parameters
    ----------
    result : SimResult
        The flight; its measured signals are written.
    path : path-like
        Output file; replaced atomically (a temp file in the same folder, then os.replace).
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int
        Target uncompressed chunk size, bytes.
    airspeed : bool
        Also write the ``/airspeed`` Float64 topic.
    rudder : bool
        Also write the ``/rudder`` Float64 topic (without it: a log to re-plan with given
        coefficients only).
    wind : bool
        Also write the ``/wind`` topic (without it: a log whose autopilot estimates no wind;
        the analysis then estimates it from the flight).
    truth_json : bool
        Also write ``<path stem>.truth.json`` (see :meth:`SimResult.truth_dict`).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    if compression not in _COMPRESSION:
        raise InputError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
    out = Path(path)
    s = ros_samples(result)
    n = len(s.t_ns)
    pose_cov_l, twist_cov_l = s.pose_cov.tolist(), s.twist_cov.tolist()

    # Plain Python lists: fast element access inside the message loop.
    cols = [a.tolist() for a in (s.t_ns, s.x, s.y, *s.q.T, *s.v_body.T, *s.w_body.T,
                                 s.delta_r, s.airspeed, s.wind_e, s.wind_n)]
    (ts, xs, ys, qx, qy, qz, qw, vbx, vby, vbz, wbx, wby, wbz, dr, air, we, wn) = cols
    alt = s.altitude
    every = s.wind_every

    with atomic_output(out) as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        sch = {role: w.register_msgdef(typ, schema_text(typ)) for role, (_, typ) in TOPICS.items()}
        tp = {role: topic for role, (topic, _) in TOPICS.items()}
        hdr0 = {"stamp": _stamp(ts[0]), "frame_id": "map"}
        poses = [
            {"header": hdr0, "pose": {"position": {"x": a, "y": b, "z": alt},
                                      "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}
            for a, b in zip(s.wp_e.tolist(), s.wp_n.tolist(), strict=True)
        ]
        w.write_message(tp["waypoints"], sch["waypoints"], {"header": hdr0, "poses": poses},
                        log_time=ts[0])
        for i in range(n):
            stamp = _stamp(ts[i])
            hdr = {"stamp": stamp, "frame_id": "map"}
            odom = {
                "header": hdr,
                "child_frame_id": "base_link",
                "pose": {
                    "pose": {"position": {"x": xs[i], "y": ys[i], "z": alt},
                             "orientation": {"x": qx[i], "y": qy[i], "z": qz[i], "w": qw[i]}},
                    "covariance": pose_cov_l,
                },
                "twist": {
                    "twist": {"linear": {"x": vbx[i], "y": vby[i], "z": vbz[i]},
                              "angular": {"x": wbx[i], "y": wby[i], "z": wbz[i]}},
                    "covariance": twist_cov_l,
                },
            }
            w.write_message(tp["pose"], sch["pose"], odom, log_time=ts[i])
            if rudder:
                w.write_message(tp["rudder"], sch["rudder"], {"data": dr[i]}, log_time=ts[i])
            if airspeed:
                w.write_message(tp["airspeed"], sch["airspeed"], {"data": air[i]},
                                log_time=ts[i])
            if wind and i % every == 0:
                wmsg = {"header": hdr, "vector": {"x": we[i], "y": wn[i], "z": 0.0}}
                w.write_message(tp["wind"], sch["wind"], wmsg, log_time=ts[i])
        w.add_metadata("sttlog_truth", {"json": json.dumps(result.truth_dict())})
        w.finish()
    if truth_json:
        write_truth(result, truth_path(out), topics={
            tp[r]: TOPICS[r][1] for r in TOPICS
            if (airspeed or r != "airspeed") and (rudder or r != "rudder")
            and (wind or r != "wind")})
    return out


def truth_path(mcap_path: str | os.PathLike[str]) -> Path:
    """Where the truth JSON of ``mcap_path`` goes: ``<stem>.truth.json`` beside it."""
    p = Path(mcap_path)
    return p.with_name(p.stem + ".truth.json")


def write_truth(result: SimResult, path: str | os.PathLike[str],
                topics: dict[str, str] | None = None) -> Path:
    """Write :meth:`SimResult.truth_dict` (plus the topics written) as JSON, atomically."""
    data: dict[str, Any] = result.truth_dict()
    if topics is not None:
        data["topics"] = topics
        data["frames"] = ("odom pose ENU (frame map), twist FLU body (base_link), wind ENU, "
                          "rudder rad, airspeed m/s, waypoints ENU")
    with atomic_output(path, "w") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")
    return Path(path)


def read_truth(mcap_path: str | os.PathLike[str]) -> dict[str, Any]:
    """The truth of a simulated log: ``<stem>.truth.json`` beside it, else the file's
    ``sttlog_truth`` metadata record.

    Raises
    ------
    InputError
        If the log has neither (it was not written by :func:`write_mcap`).
    """
    p = Path(mcap_path)
    side = truth_path(p)
    if side.is_file():
        return json.loads(side.read_text())
    from mcap.reader import make_reader

    try:
        with open(p, "rb") as fh:
            for rec in make_reader(fh).iter_metadata():
                if rec.name == "sttlog_truth":
                    return json.loads(rec.metadata["json"])
    except Exception as err:  # not an MCAP, or cut short before its summary
        raise InputError(f"{p}: no truth JSON beside it and no readable metadata ({err})") \
            from err
    raise InputError(f"{p}: no {side.name} beside it and no sttlog_truth metadata record: "
                     "not a log written by sttlog simulate")
