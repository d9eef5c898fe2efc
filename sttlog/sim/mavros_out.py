"""Write a simulated flight as MAVROS records it: a ROS 1 bag, a ROS 2 Humble sqlite3 bag
without message definitions (as Humble's rosbag2 writes it), or a ROS 2 MCAP.

Topics (under ``/mavros``, REP-103 frames as MAVROS publishes them) and types: ``local_
position/odom`` nav_msgs/Odometry (ENU ``map``, twist FLU ``base_link``), ``local_position/
pose`` PoseStamped, ``local_position/velocity_local`` TwistStamped (ENU velocity with
``frame_id`` base_link, as MAVROS writes it), ``imu/data`` sensor_msgs/Imu, ``wind_estimation``
TwistWithCovarianceStamped (ENU), ``vfr_hud`` mavros_msgs VfrHud (ROS 1 VFR_HUD), ``rc/out``
RCOut (PWM; the rudder on ``channels[RC_INDEX]`` with servo range :data:`SERVO`),
``target_actuator_control`` ActuatorControl (group 0; the rudder on ``controls[CONTROL_INDEX]``,
normalized), ``mission/waypoints`` WaypointList (a takeoff item, the waypoints as
NAV_WAYPOINT in GLOBAL_RELATIVE_ALT, a return-to-launch item), ``home_position/home``
HomePosition, ``global_position/global`` NavSatFix, ``state``, ``battery``, plus ``/tf`` and
``/rosout``. The rudder is ``delta_r = FULL_THROW * normalized``.

The local frame's origin is not the home position: home sits at :data:`HOME_LOCAL` (north,
east, m) in it and at :data:`HOME_GEO` on the WGS-84 ellipsoid; every latitude/longitude is
computed from the local position about home (pymap3d). Message types and their definitions
are rosbags' typestores (Noetic for ROS 1, Humble for ROS 2) plus mavros_msgs from
``sttlog/io/ros/msgs``: the real interface definitions.
"""

from __future__ import annotations

import json
import os
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sttlog.atomic import atomic_output
from sttlog.errors import InputError
from sttlog.frames import body_to_world
from sttlog.geodetic import ned_to_geodetic
from sttlog.io.ros.typestore import shipped
from sttlog.io.surface import ServoRange
from sttlog.sim.mcap_out import truth_path
from sttlog.sim.result import SimResult
from sttlog.sim.ros_fields import RosSamples, ros_samples
from sttlog.sim.rosbag_out import _atomic_target

NS = "/mavros"
HOME_GEO = (47.397742, 8.545594, 488.0)  # lat, lon deg, ellipsoidal altitude m
HOME_LOCAL = (-7.0, 12.0)  # home in the local frame: north, east, m
RC_INDEX = 3  # rc/out channels[3]: SERVO4, the rudder
CONTROL_INDEX = 2  # target_actuator_control controls[2]: yaw (PX4 mixer group 0)
SERVO = ServoRange(1100.0, 1900.0, 1520.0, False, "simulated servo")
FULL_THROW = 0.4  # rad at normalized +1 (beyond delta_max: the command never saturates)
#: The [rudder] config that reads each rudder topic back (with the topic named).
RUDDER_CONFIG: dict[str, dict[str, Any]] = {
    "rc/out": {"servo_index": RC_INDEX, "full_throw": FULL_THROW, "pwm_min": SERVO.min_us,
               "pwm_max": SERVO.max_us, "pwm_trim": SERVO.trim_us},
    "target_actuator_control": {"servo_index": CONTROL_INDEX, "full_throw": FULL_THROW},
}

#: key -> (topic, ROS 2 type); relative topics are under NS.
TOPICS: dict[str, tuple[str, str]] = {
    "odom": ("local_position/odom", "nav_msgs/msg/Odometry"),
    "pose": ("local_position/pose", "geometry_msgs/msg/PoseStamped"),
    "velocity": ("local_position/velocity_local", "geometry_msgs/msg/TwistStamped"),
    "imu": ("imu/data", "sensor_msgs/msg/Imu"),
    "wind": ("wind_estimation", "geometry_msgs/msg/TwistWithCovarianceStamped"),
    "vfr": ("vfr_hud", "mavros_msgs/msg/VfrHud"),
    "rc_out": ("rc/out", "mavros_msgs/msg/RCOut"),
    "actuator": ("target_actuator_control", "mavros_msgs/msg/ActuatorControl"),
    "mission": ("mission/waypoints", "mavros_msgs/msg/WaypointList"),
    "home": ("home_position/home", "mavros_msgs/msg/HomePosition"),
    "global": ("global_position/global", "sensor_msgs/msg/NavSatFix"),
    "state": ("state", "mavros_msgs/msg/State"),
    "battery": ("battery", "sensor_msgs/msg/BatteryState"),
    "tf": ("/tf", "tf2_msgs/msg/TFMessage"),
    "rosout": ("/rosout", "rcl_interfaces/msg/Log"),
}
#: ROS 1 type names where they differ.
ROS1_TYPES = {"vfr": "mavros_msgs/msg/VFR_HUD", "rosout": "rosgraph_msgs/msg/Log"}
_TF_MSG = "geometry_msgs/TransformStamped[] transforms\n"

_DTYPES = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8,
           "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16, "int32": np.int32,
           "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64, "float32": np.float32,
           "float64": np.float64}


def topic_name(key: str, ns: str = NS) -> str:
    """The full topic name of ``key`` (:data:`TOPICS`)."""
    t = TOPICS[key][0]
    return t if t.startswith("/") else f"{ns}/{t}"


def typestore(ros1: bool) -> Any:
    """rosbags' Noetic (ROS 1) or Humble (ROS 2) typestore with mavros_msgs (and for Noetic
    tf2_msgs/TFMessage, which that store lacks) registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    extra = dict(shipped(ros1))
    if "tf2_msgs/msg/TFMessage" not in store.fielddefs:
        extra.update(get_types_from_msg(_TF_MSG, "tf2_msgs/msg/TFMessage"))
    store.register({k: v for k, v in extra.items() if k not in store.fielddefs})
    return store


class _Maker:
    """Messages of a typestore from keyword fields; every field not given gets its zero."""

    def __init__(self, store: Any) -> None:
        self.store = store
        self._zero: dict[str, dict[str, Any]] = {}

    def zeros(self, typ: str) -> dict[str, Any]:
        if typ not in self._zero:
            from rosbags.interfaces import Nodetype

            out: dict[str, Any] = {}
            for name, (kind, desc) in self.store.fielddefs[typ][1]:
                if kind == Nodetype.BASE:
                    out[name] = "" if desc[0] == "string" else _DTYPES[desc[0]](0).item()
                elif kind == Nodetype.NAME:
                    out[name] = self(desc)
                else:
                    (sub_kind, sub), n = desc
                    n = n if kind == Nodetype.ARRAY else 0
                    if sub_kind == Nodetype.BASE and sub[0] != "string":
                        out[name] = np.zeros(n, dtype=_DTYPES[sub[0]])
                    elif sub_kind == Nodetype.BASE:
                        out[name] = [""] * n
                    else:
                        out[name] = [self(sub) for _ in range(n)]
            self._zero[typ] = out
        return self._zero[typ]

    def __call__(self, typ: str, **fields: Any) -> Any:
        z = self._zero.get(typ) or self.zeros(typ)
        return self.store.types[typ](**{**z, **fields})


def _geo(s: RosSamples, north: np.ndarray, east: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude, altitude of local points (north, east, m; at the flight
    altitude) through the home position."""
    lat0, lon0, alt0 = HOME_GEO
    n, e = np.asarray(north, float) - HOME_LOCAL[0], np.asarray(east, float) - HOME_LOCAL[1]
    return ned_to_geodetic(n, e, np.full(n.shape, -s.altitude), lat0, lon0, alt0)


def _messages(result: SimResult, store: Any, ros1: bool, home: bool, airspeed: bool
              ) -> Iterator[tuple[str, int, Any]]:
    """(key, log time ns, message) in time order."""
    mk = _Maker(store)
    s = ros_samples(result)
    T = {k: ROS1_TYPES.get(k, typ) if ros1 else typ for k, (_, typ) in TOPICS.items()}
    ts = s.t_ns.tolist()
    n = len(ts)
    v_world = body_to_world(s.q, s.v_body)
    lat, lon, alt = _geo(s, s.y, s.x)
    dr = np.asarray(s.delta_r, float)
    norm = dr / FULL_THROW
    pwm = np.where(norm >= 0, SERVO.trim_us + norm * (SERVO.max_us - SERVO.trim_us),
                   SERVO.trim_us + norm * (SERVO.trim_us - SERVO.min_us))
    pwm = np.clip(np.round(pwm), SERVO.min_us, SERVO.max_us).astype(np.uint16)
    psi_deg = np.degrees(np.asarray(result.measured.psi, float)) % 360.0
    every = s.wind_every
    second = max(1, round(result.config.rate_hz))

    def hdr(t: int, frame: str) -> Any:
        return mk("std_msgs/msg/Header", stamp=mk("builtin_interfaces/msg/Time",
                                                  sec=t // 1_000_000_000,
                                                  nanosec=t % 1_000_000_000), frame_id=frame)

    def vec(x: float, y: float, z: float) -> Any:
        return mk("geometry_msgs/msg/Vector3", x=x, y=y, z=z)

    def quat(i: int) -> Any:
        return mk("geometry_msgs/msg/Quaternion", x=float(s.q[i, 0]), y=float(s.q[i, 1]),
                  z=float(s.q[i, 2]), w=float(s.q[i, 3]))

    wlat, wlon, _ = _geo(s, s.wp_n, s.wp_e)
    items = [mk("mavros_msgs/msg/Waypoint", frame=3, command=22, is_current=True,
                autocontinue=True, x_lat=float(wlat[0]), y_long=float(wlon[0]),
                z_alt=float(s.altitude))]
    items += [mk("mavros_msgs/msg/Waypoint", frame=3, command=16, is_current=False,
                 autocontinue=True, x_lat=float(a), y_long=float(b), z_alt=float(s.altitude))
              for a, b in zip(wlat.tolist(), wlon.tolist(), strict=True)]
    items.append(mk("mavros_msgs/msg/Waypoint", frame=2, command=20, autocontinue=True))
    yield "mission", ts[0], mk(T["mission"], current_seq=0, waypoints=items)
    yield "rosout", ts[0], _log(mk, T["rosout"], ros1, ts[0], "mission: 1 of 1 received")
    for i, t in enumerate(ts):
        h_map, h_base = hdr(t, "map"), hdr(t, "base_link")
        pos = mk("geometry_msgs/msg/Point", x=float(s.x[i]), y=float(s.y[i]), z=s.altitude)
        pose = mk("geometry_msgs/msg/Pose", position=pos, orientation=quat(i))
        lin = vec(*(float(v) for v in s.v_body[i]))
        ang = vec(*(float(v) for v in s.w_body[i]))
        yield "odom", t, mk(T["odom"], header=h_map, child_frame_id="base_link",
                            pose=mk("geometry_msgs/msg/PoseWithCovariance", pose=pose,
                                    covariance=s.pose_cov),
                            twist=mk("geometry_msgs/msg/TwistWithCovariance",
                                     twist=mk("geometry_msgs/msg/Twist", linear=lin,
                                              angular=ang), covariance=s.twist_cov))
        yield "pose", t, mk(T["pose"], header=h_map, pose=pose)
        yield "velocity", t, mk(T["velocity"], header=h_base, twist=mk(
            "geometry_msgs/msg/Twist", linear=vec(*(float(v) for v in v_world[i])),
            angular=vec(0.0, 0.0, float(-s.w_body[i, 2]))))
        yield "imu", t, mk(T["imu"], header=h_base, orientation=quat(i), angular_velocity=ang,
                           linear_acceleration=vec(0.0, 0.0, 9.80665))
        yield "rc_out", t, mk(T["rc_out"], header=h_base, channels=np.array(
            [1500, 1500, 1100, int(pwm[i]), 1500, 1500, 1500, 1500], dtype=np.uint16))
        controls = np.zeros(8, dtype=np.float32)
        controls[CONTROL_INDEX] = norm[i]
        controls[3] = 0.6
        yield "actuator", t, mk(T["actuator"], header=h_base, group_mix=0, controls=controls)
        if i % every == 0:
            yield "wind", t, mk(T["wind"], header=hdr(t, ""), twist=mk(
                "geometry_msgs/msg/TwistWithCovariance", twist=mk(
                    "geometry_msgs/msg/Twist", linear=vec(float(s.wind_e[i]),
                                                          float(s.wind_n[i]), 0.0))))
            if airspeed:
                yield "vfr", t, mk(T["vfr"], header=h_base, airspeed=float(s.airspeed[i]),
                                   groundspeed=float(np.hypot(*v_world[i, :2])),
                                   heading=int(np.rint(psi_deg[i])) % 360, throttle=0.6,
                                   altitude=float(HOME_GEO[2] + s.altitude), climb=0.0)
            yield "global", t, mk(T["global"], header=hdr(t, "base_link"),
                                  status=mk("sensor_msgs/msg/NavSatStatus", status=0, service=1),
                                  latitude=float(lat[i]), longitude=float(lon[i]),
                                  altitude=float(alt[i]))
            yield "tf", t, mk(T["tf"], transforms=[mk(
                "geometry_msgs/msg/TransformStamped", header=h_map, child_frame_id="base_link",
                transform=mk("geometry_msgs/msg/Transform", translation=vec(
                    float(s.x[i]), float(s.y[i]), s.altitude), rotation=quat(i)))])
        if i % second == 0:
            if home:
                yield "home", t, mk(T["home"], header=hdr(t, "map"), geo=mk(
                    "geographic_msgs/msg/GeoPoint", latitude=HOME_GEO[0],
                    longitude=HOME_GEO[1], altitude=HOME_GEO[2]),
                    position=mk("geometry_msgs/msg/Point", x=HOME_LOCAL[1], y=HOME_LOCAL[0],
                                z=0.0),
                    orientation=mk("geometry_msgs/msg/Quaternion", w=1.0))
            yield "state", t, mk(T["state"], header=hdr(t, ""), connected=True, armed=True,
                                 guided=True, mode="AUTO.MISSION", system_status=4)
            yield "battery", t, mk(T["battery"], header=hdr(t, ""),
                                   voltage=float(16.4 - 2.0 * i / max(n, 1)), current=-12.0,
                                   percentage=float(1.0 - 0.5 * i / max(n, 1)), present=True)
    yield "rosout", ts[-1], _log(mk, T["rosout"], ros1, ts[-1], "mission finished")


def _log(mk: _Maker, typ: str, ros1: bool, t: int, text: str) -> Any:
    stamp = mk("builtin_interfaces/msg/Time", sec=t // 1_000_000_000,
               nanosec=t % 1_000_000_000)
    if ros1:
        return mk(typ, header=mk("std_msgs/msg/Header", stamp=stamp), level=2,
                  name="/mavros", msg=text)
    return mk(typ, stamp=stamp, level=20, name="mavros", msg=text)


def _keys(home: bool, airspeed: bool, only: Iterable[str] | None = None) -> list[str]:
    keep = set(TOPICS if only is None else only)
    bad = sorted(keep - set(TOPICS))
    if bad:
        raise InputError(f"unknown MAVROS topic key(s) {bad}; known: {list(TOPICS)}")
    return [k for k in TOPICS if k in keep and (home or k != "home")
            and (airspeed or k != "vfr")]


def _truth(result: SimResult, path: Path, keys: list[str], ros1: bool) -> None:
    data: dict[str, Any] = result.truth_dict()
    data["topics"] = {topic_name(k): (ROS1_TYPES.get(k, TOPICS[k][1]) if ros1
                                      else TOPICS[k][1]) for k in keys}
    data["mavros"] = {"home_geo": list(HOME_GEO), "home_local_north_east": list(HOME_LOCAL),
                      "full_throw": FULL_THROW, "rudder_config": RUDDER_CONFIG,
                      "servo_range_us": [SERVO.min_us, SERVO.max_us, SERVO.trim_us]}
    data["frames"] = ("MAVROS: ENU map / FLU base_link (odom twist body, velocity_local ENU "
                      "with frame_id base_link), wind ENU, lat/lon about home")
    with atomic_output(truth_path(path), "w") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")


def write_mavros_bag(result: SimResult, path: str | os.PathLike[str], *, home: bool = True,
                     airspeed: bool = True, truth_json: bool = True,
                     only: Iterable[str] | None = None) -> Path:
    """Write ``result`` as a MAVROS ROS 1 bag (.bag; Noetic types, definitions stored).

    ``home``/``airspeed``: write home_position/home and vfr_hud; ``only``: the topic keys
    (:data:`TOPICS`) to write (default all).
    """
    from rosbags.rosbag1 import Writer

    out = Path(path)
    store = typestore(ros1=True)
    keys = _keys(home, airspeed, only)
    with _atomic_target(out) as tmp:
        with Writer(tmp) as w:
            conns = {k: w.add_connection(topic_name(k), ROS1_TYPES.get(k, TOPICS[k][1]),
                                         typestore=store) for k in keys}
            for k, t, msg in _messages(result, store, True, home, airspeed):
                if k in conns:
                    w.write(conns[k], t, store.serialize_ros1(msg, conns[k].msgtype))
    if truth_json:
        _truth(result, out, keys, True)
    return out


def write_mavros_mcap(result: SimResult, path: str | os.PathLike[str], *, home: bool = True,
                      airspeed: bool = True, truth_json: bool = True,
                      compression: str = "zstd", only: Iterable[str] | None = None) -> Path:
    """Write ``result`` as a MAVROS ROS 2 MCAP (.mcap; Humble types, ``ros2msg`` schemas as
    rosbag2's MCAP storage writes them)."""
    from mcap.writer import CompressionType, Writer

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}
    if compression not in comp:
        raise InputError(f"compression must be one of {sorted(comp)}, got {compression!r}")
    out = Path(path)
    store = typestore(ros1=False)
    keys = _keys(home, airspeed, only)
    with atomic_output(out) as fh:
        w = Writer(fh, compression=comp[compression])
        w.start(profile="ros2", library="sttlog simulate --stack mavros")
        chans = {}
        for k in keys:
            typ = TOPICS[k][1]
            sid = w.register_schema(typ, "ros2msg",
                                    store.generate_msgdef(typ, ros_version=2)[0].encode())
            chans[k] = w.register_channel(topic_name(k), "cdr", sid)
        seq: dict[str, int] = {}
        for k, t, msg in _messages(result, store, False, home, airspeed):
            if k not in chans:
                continue
            seq[k] = seq.get(k, -1) + 1
            w.add_message(chans[k], log_time=t, publish_time=t, sequence=seq[k],
                          data=store.serialize_cdr(msg, TOPICS[k][1]))
        w.finish()
    if truth_json:
        _truth(result, out, keys, False)
    return out


#: Humble's default QoS of a recorded topic, as its rosbag2 writes offered_qos_profiles.
_QOS = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: "
        "9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: "
        "854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    "
        "nsec: 854775807\n  avoid_ros_namespace_conventions: false")


def write_humble_sqlite3(folder: Path, topics: Sequence[tuple[str, str]],
                         rows: Iterable[tuple[str, int, bytes]]) -> Path:
    """A rosbag2 bag as Humble's sqlite3 storage writes it, into the new folder ``folder``:
    ``<name>_0.db3`` (schema version 3: tables ``schema`` with ros_distro 'humble',
    ``metadata``, ``topics`` without type_description_hash, ``messages``; no
    message_definitions) and a version 5 metadata.yaml (no ros_distro, no type hashes).

    ``topics``: (name, ROS 2 type); ``rows``: (topic name, timestamp ns, CDR bytes).
    """
    folder.mkdir()
    name = f"{folder.name}_0.db3"
    con = sqlite3.connect(folder / name)
    try:
        con.executescript(
            "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
            "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
            "metadata TEXT NOT NULL);"
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
            " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
            "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
            "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
            "CREATE INDEX timestamp_idx ON messages (timestamp ASC);")
        con.execute("INSERT INTO schema (schema_version, ros_distro) VALUES (3, 'humble')")
        ids = {t: i + 1 for i, (t, _) in enumerate(topics)}
        con.executemany("INSERT INTO topics VALUES (?, ?, ?, 'cdr', ?)",
                        [(ids[t], t, typ, _QOS) for t, typ in topics])
        counts = dict.fromkeys(ids, 0)
        batch = []
        for t, stamp, data in rows:
            counts[t] += 1
            batch.append((ids[t], int(stamp), bytes(data)))
        con.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                        batch)
        first = min((b[1] for b in batch), default=0)
        last = max((b[1] for b in batch), default=0)
        span = {"nanoseconds": int(last - first)}
        start = {"nanoseconds_since_epoch": int(first)}
        meta = {"rosbag2_bagfile_information": {
            "version": 5, "storage_identifier": "sqlite3", "duration": span,
            "starting_time": start, "message_count": len(batch),
            "topics_with_message_count": [
                {"topic_metadata": {"name": t, "type": typ, "serialization_format": "cdr",
                                    "offered_qos_profiles": _QOS},
                 "message_count": counts[t]} for t, typ in topics],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": start, "duration": span,
                       "message_count": len(batch)}],
        }}
        text = yaml.safe_dump(meta, sort_keys=False)
        con.execute("INSERT INTO metadata (metadata_version, metadata) VALUES (5, ?)", (text,))
        con.commit()
    finally:
        con.close()
    (folder / "metadata.yaml").write_text(text)
    return folder


def write_mavros_db3(result: SimResult, path: str | os.PathLike[str], *, home: bool = True,
                     airspeed: bool = True, truth_json: bool = True,
                     only: Iterable[str] | None = None) -> Path:
    """Write ``result`` as a MAVROS ROS 2 Humble sqlite3 bag: the folder ``path``, with no
    message definitions anywhere (:func:`write_humble_sqlite3`)."""
    out = Path(path)
    store = typestore(ros1=False)
    keys = _keys(home, airspeed, only)
    rows = ((topic_name(k), t, store.serialize_cdr(msg, TOPICS[k][1]))
            for k, t, msg in _messages(result, store, False, home, airspeed) if k in keys)
    with _atomic_target(out) as tmp:
        write_humble_sqlite3(tmp, [(topic_name(k), TOPICS[k][1]) for k in keys], rows)
    if truth_json:
        _truth(result, out, keys, False)
    return out


#: ``sttlog simulate --stack mavros --format`` -> writer.
MAVROS_WRITERS = {"bag": write_mavros_bag, "db3": write_mavros_db3, "mcap": write_mavros_mcap}
