"""Bags without stored definitions: the distro's typestore, the user's folders, the shipped
mavros_msgs; which is used is said, and a type none defines is an error naming the fix."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.errors import InputError, LogError
from sttlog.io import read_flightlog
from sttlog.io.config import load_config
from sttlog.io.reader import summarize
from sttlog.io.readinfo import Derived
from sttlog.io.ros.msgdefs import MSG
from sttlog.io.ros.typestore import definitions_in, resolve, shipped, store_of_distro
from sttlog.io.rosbag.definitions import recorded_distro
from sttlog.sim import SimConfig, simulate
from sttlog.sim.mavros_out import write_humble_sqlite3, write_mavros_db3

runner = CliRunner()


def test_distro_names_map_to_stores():
    assert store_of_distro("humble") == "ros2_humble"
    assert store_of_distro(" Foxy ") == "ros2_foxy"
    assert store_of_distro("rosbags") is None  # what rosbags' own writer records
    assert store_of_distro("") is None and store_of_distro(None) is None


def test_probe_takes_humble_first_and_the_shipped_mavros_msgs():
    r = resolve(["nav_msgs/msg/Odometry", "mavros_msgs/msg/HomePosition"])
    assert r.store == "ros2_humble"
    assert r.distro_from.startswith("no ros_distro recorded")
    assert r.sources["mavros_msgs/msg/HomePosition"] == "sttlog's mavros_msgs 2.12.0"
    assert r.sources["geographic_msgs/msg/GeoPoint"] == "sttlog's geographic_msgs"
    assert r.sources["geometry_msgs/msg/Point"] == "typestore ros2_humble"
    assert r.unresolved == ()
    # every dependency is there: HomePosition -> GeoPoint, Point, Quaternion, Vector3, Header
    assert {"std_msgs/msg/Header", "builtin_interfaces/msg/Time",
            "geometry_msgs/msg/Vector3"} <= set(r.fielddefs)


def test_the_recorded_distro_is_used_and_said():
    r = resolve(["std_msgs/msg/String"], "foxy", "metadata.yaml")
    assert r.store == "ros2_foxy" and r.distro_from == "ros_distro 'foxy' from metadata.yaml"
    assert r.how.startswith("typestore ros2_foxy (ros_distro 'foxy' from metadata.yaml)")


def test_a_type_none_defines_is_listed():
    r = resolve(["std_msgs/msg/String", "acme_msgs/msg/Fin"])
    assert r.unresolved == ("acme_msgs/msg/Fin",)
    assert "no definition for acme_msgs/msg/Fin" in r.how


def test_shipped_definitions_are_the_mavros_fields():
    d = shipped()
    fields = [f for f, _ in d["mavros_msgs/msg/ActuatorControl"][1]]
    assert fields == ["header", "group_mix", "controls"]
    assert [f for f, _ in d["mavros_msgs/msg/WaypointList"][1]] == ["current_seq", "waypoints"]
    assert [f for f, _ in d["mavros_msgs/msg/VfrHud"][1]] == [
        "header", "airspeed", "groundspeed", "heading", "throttle", "altitude", "climb"]
    assert "mavros_msgs/msg/VFR_HUD" in shipped(ros1=True)


def test_user_folders_of_msg_and_idl_files(tmp_path):
    (tmp_path / "acme_msgs" / "msg").mkdir(parents=True)
    (tmp_path / "acme_msgs" / "msg" / "Fin.msg").write_text("std_msgs/Header header\n"
                                                            "float64 angle\n")
    (tmp_path / "flat_msgs").mkdir()
    (tmp_path / "flat_msgs" / "Tab.msg").write_text("float32 value\n")
    (tmp_path / "idl").mkdir()
    (tmp_path / "idl" / "Probe.idl").write_text(
        "module probe_msgs { module msg { struct Probe { double pressure; }; }; };\n")
    defs = definitions_in(tmp_path)
    assert {"acme_msgs/msg/Fin", "flat_msgs/msg/Tab", "probe_msgs/msg/Probe"} <= set(defs)
    r = resolve(["acme_msgs/msg/Fin", "probe_msgs/msg/Probe"], user_paths=[tmp_path])
    assert r.unresolved == ()
    assert r.sources["acme_msgs/msg/Fin"] == f"user folder {tmp_path}"
    assert r.sources["std_msgs/msg/Header"] == "typestore ros2_humble"


def test_a_user_definition_wins_over_the_shipped_one(tmp_path):
    (tmp_path / "mavros_msgs" / "msg").mkdir(parents=True)
    (tmp_path / "mavros_msgs" / "msg" / "RCOut.msg").write_text(
        "std_msgs/Header header\nuint16[] channels\nuint8 extra\n")
    r = resolve(["mavros_msgs/msg/RCOut"], user_paths=[tmp_path])
    assert r.sources["mavros_msgs/msg/RCOut"].startswith("user folder")
    assert [f for f, _ in r.fielddefs["mavros_msgs/msg/RCOut"][1]][-1] == "extra"


def test_bad_folders_are_clear_errors(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        definitions_in(tmp_path / "nope")
    with pytest.raises(InputError, match=r"no \.msg or \.idl file"):
        definitions_in(tmp_path)
    (tmp_path / "Bad.msg").write_text("float64\n")  # a type without a field name
    with pytest.raises(InputError, match=r"Bad\.msg: not a ROS \.msg definition"):
        definitions_in(tmp_path)


# ------------------------------------------------------------------ bags on disk
@pytest.fixture(scope="module")
def short():
    return simulate(SimConfig(seed=2, duration=6.0))


def test_ros_distro_from_metadata_yaml_first(short, tmp_path):
    """A version 8 metadata.yaml's ros_distro is used before the .db3 schema table's."""
    bag = write_mavros_db3(short, tmp_path / "b", only=("odom", "rc_out"))
    assert recorded_distro(bag) == ("humble", "the .db3 schema table")
    meta = bag / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["ros_distro"] = "galactic"
    meta.write_text(yaml.safe_dump(doc))
    assert recorded_distro(bag) == ("galactic", "metadata.yaml")
    s = summarize(bag)
    assert s.extra["types"]["store"] == "ros2_galactic"


def test_the_first_store_that_resolves_when_no_distro_is_recorded(short, tmp_path):
    bag = write_mavros_db3(short, tmp_path / "b", only=("odom", "rc_out"))
    con = sqlite3.connect(next(bag.glob("*.db3")))
    con.execute("DROP TABLE schema")  # Humble before 0.15.4, Foxy, Galactic
    con.commit()
    con.close()
    assert recorded_distro(bag) == (None, "")
    t = summarize(bag).extra["types"]
    assert t["store"] == "ros2_humble" and t["distro_from"].startswith("no ros_distro")


def _px4_bag(folder: Path, short) -> Path:
    """A Humble sqlite3 bag of px4_msgs (no definitions; px4_msgs is in no typestore)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for t in ("px4_msgs/msg/VehicleOdometry", "px4_msgs/msg/ActuatorServos"):
        store.register(get_types_from_msg(MSG[t], t))
    Odo, Servo = (store.types[t] for t in ("px4_msgs/msg/VehicleOdometry",
                                           "px4_msgs/msg/ActuatorServos"))
    me = short.measured
    t_ns = np.round((short.config.t0 + me.t) * 1e9).astype(np.int64)
    rows = []
    f32 = np.float32
    for i, t in enumerate(t_ns.tolist()):
        us = t // 1000
        q = np.array([np.cos(me.psi[i] / 2), 0, 0, np.sin(me.psi[i] / 2)], dtype=f32)
        odo = Odo(timestamp=us, timestamp_sample=us, pose_frame=1,
                  position=np.array([me.x[i], me.y[i], -100], dtype=f32), q=q,
                  velocity_frame=1, velocity=np.array([me.vx[i], me.vy[i], 0], dtype=f32),
                  angular_velocity=np.array([0, 0, me.r[i]], dtype=f32),
                  position_variance=np.zeros(3, f32), orientation_variance=np.zeros(3, f32),
                  velocity_variance=np.zeros(3, f32), reset_counter=0, quality=0)
        ctl = np.zeros(15, dtype=f32)
        ctl[3] = me.delta_r[i] / 0.35
        rows.append(("/fmu/out/vehicle_odometry", t,
                     store.serialize_cdr(odo, "px4_msgs/msg/VehicleOdometry")))
        rows.append(("/fmu/out/actuator_servos", t, store.serialize_cdr(
            Servo(timestamp=us, timestamp_sample=us, control=ctl),
            "px4_msgs/msg/ActuatorServos")))
    return write_humble_sqlite3(folder, [("/fmu/out/vehicle_odometry",
                                          "px4_msgs/msg/VehicleOdometry"),
                                         ("/fmu/out/actuator_servos",
                                          "px4_msgs/msg/ActuatorServos")], rows)


def test_custom_types_need_their_folder_and_are_read_with_it(short, tmp_path):
    bag = _px4_bag(tmp_path / "px4", short)
    res = runner.invoke(app, ["info", str(bag), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["types"]["unresolved"] == ["px4_msgs/msg/ActuatorServos",
                                          "px4_msgs/msg/VehicleOdometry"]
    assert doc["stack"]["name"] == "px4_ros_com / uXRCE-DDS"
    assert any("pose topic /fmu/out/vehicle_odometry" in p and "[types] paths" in p
               for p in doc["problems"])
    with pytest.raises(LogError, match=r"does not define px4_msgs/msg/VehicleOdometry.*"
                                       r"\[types\] paths"):
        read_flightlog(bag, config=load_config(_conf(tmp_path, [])))
    # the px4_msgs .msg files in a folder named by the config, relative to it
    msgs = tmp_path / "defs" / "px4_msgs" / "msg"
    msgs.mkdir(parents=True)
    for t in ("VehicleOdometry", "ActuatorServos"):
        (msgs / f"{t}.msg").write_text(MSG[f"px4_msgs/msg/{t}"])
    log = read_flightlog(bag, config=load_config(_conf(tmp_path, ["defs"])))
    assert Derived.NO_AIRSPEED in log.read.derived
    me = short.measured
    n = min(len(log.table), len(me.t))
    np.testing.assert_allclose(log.table["x"][:n], me.x[:n], atol=1e-3)  # float32 positions
    np.testing.assert_allclose(log.table["delta_r"][:n], me.delta_r[:n], atol=1e-6)
    res = runner.invoke(app, ["info", str(bag), "--msg-path", str(tmp_path / "defs")])
    assert f"user folder {tmp_path / 'defs'} (2 types)" in res.output


def _conf(folder: Path, paths: list[str]) -> Path:
    p = folder / "sttlog.toml"
    p.write_text("[rudder]\nservo_index = 3\nscale = 0.35\n\n[types]\n"
                 f"paths = {json.dumps(paths)}\n")
    return p


def test_a_bag_storing_some_definitions_gets_the_rest(short, tmp_path):
    """rosbags' writer stores every definition; with one deleted, the bag is 'mixed' and
    the missing type comes from the typestore."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp_path / "mixed"
    F64, Odom = "std_msgs/msg/Float64", "nav_msgs/msg/Odometry"
    with Writer(path, version=9) as w:
        c1 = w.add_connection("/rudder", F64, typestore=store)
        for i in range(5):
            w.write(c1, 1_000_000_000 + i, store.serialize_cdr(store.types[F64](data=0.1 * i),
                                                                F64))
    db = next(path.glob("*.db3"))
    con = sqlite3.connect(db)
    con.execute("DELETE FROM message_definitions WHERE topic_type = ?", (F64,))
    con.commit()
    con.close()
    s = summarize(path)
    assert s.extra["types"]["store"] == "ros2_humble"
    assert list(s.extra["types"]["sources"]) == [F64]
    from sttlog.io.columns import FieldRequest
    from sttlog.io.reader import decode_topics

    out, _ = decode_topics(s, {"/rudder": FieldRequest(("data",))})
    np.testing.assert_allclose(out["/rudder"].get("data"), 0.1 * np.arange(5))
    assert Odom not in s.extra["types"]["sources"]


def test_foxy_type_names_without_msg_are_resolved_and_kept():
    r = resolve(["std_msgs/String", "acme/Fin"])
    assert r.sources["std_msgs/String"] == "typestore ros2_humble"
    assert r.fielddefs["std_msgs/String"] == r.fielddefs["std_msgs/msg/String"]
    assert r.unresolved == ("acme/Fin",)


def test_metadata_topics_that_do_not_match_the_database_are_read_from_it(short, tmp_path):
    """rosbags pairs metadata.yaml's topics with the .db3's by QoS too; a converted bag whose
    metadata.yaml QoS differ gave no message: now read from the .db3 file, and said."""
    from sttlog.io.columns import FieldRequest
    from sttlog.io.reader import decode_topics

    bag = write_mavros_db3(short, tmp_path / "b", only=("odom", "rc_out"))
    meta = bag / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    for t in doc["rosbag2_bagfile_information"]["topics_with_message_count"]:
        t["topic_metadata"]["offered_qos_profiles"] = ""
    meta.write_text(yaml.safe_dump(doc))
    s = summarize(bag)
    out, notes = decode_topics(s, {"/mavros/rc/out": FieldRequest(("channels",))})
    assert len(out["/mavros/rc/out"]) == len(short.measured.t)
    assert any("read from the .db3 files directly" in n for n in notes)
