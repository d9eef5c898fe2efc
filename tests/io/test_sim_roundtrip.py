"""A simulated log written to MCAP and read back recovers the simulated states within the noise."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from sttlog.io import read_flightlog, summarize
from sttlog.sim import SimConfig, simulate, truth_path, write_mcap


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    res = simulate(SimConfig(seed=21, duration=90.0, wind=(4.0, 2.5), lag_tau=0.1))
    path = write_mcap(res, tmp_path_factory.mktemp("sim") / "flight.mcap")
    return res, path


@pytest.fixture(scope="module")
def log(flight):
    return read_flightlog(flight[1])


def test_read_back_recovers_truth_within_noise(flight, log):
    res, _ = flight
    tab, tr, nz = log.table, res.truth, res.config.noise
    assert len(tab) == len(tr.t)
    np.testing.assert_allclose(tab["t"], tr.t, atol=1e-9)
    for col, std in (("x", nz.position), ("y", nz.position), ("psi", nz.heading),
                     ("vx", nz.velocity), ("vy", nz.velocity), ("airspeed", nz.airspeed),
                     ("delta_r", nz.deflection), ("r", nz.yaw_rate)):
        err = tab[col].to_numpy() - getattr(tr, col)
        assert np.isfinite(err).all(), col
        assert abs(np.mean(err)) < 4 * std / np.sqrt(len(err)) + 1e-9, col  # unbiased
        assert np.std(err) == pytest.approx(std, rel=0.08), col  # spread = the sensor noise
    # the wind topic is written at 10 Hz: interpolated noisy samples, still within the noise
    for col in ("wx", "wy"):
        err = tab[col].to_numpy() - getattr(tr, col)
        assert np.nanstd(err) < 1.2 * nz.wind
        assert np.isnan(err).sum() == 0


def test_read_back_equals_the_in_memory_flightlog(flight, log):
    res, _ = flight
    mem = res.flightlog().table
    for col in ("x", "y", "psi", "vx", "vy", "airspeed", "delta_r", "r"):
        np.testing.assert_allclose(log.table[col], mem[col], atol=1e-9, err_msg=col)


def test_waypoints_and_read_record(flight, log):
    res, _ = flight
    np.testing.assert_allclose(log.waypoints, res.waypoints, atol=1e-9)
    role = log.read.role
    assert role("pose").topic == "/odom" and role("velocity").how == "pose"
    assert role("rudder").clock == "log" and role("pose").clock == "header"
    assert role("wind").rate_hz == pytest.approx(10.0)
    assert log.read.time_base.t0_unix_ns == round(res.config.t0 * 1e9)
    assert log.read.warnings == ()


def test_both_engines_give_the_same_flightlog(flight, log):
    ref = read_flightlog(flight[1], engine="mcap_ros2")
    pd.testing.assert_frame_equal(log.table, ref.table, check_exact=False, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log.waypoints, ref.waypoints)
    assert ref.read.role("pose").decoder == "mcap_ros2"
    assert log.read.role("pose").decoder.startswith("mcap index")  # the default, "auto"
    rust = read_flightlog(flight[1], engine="rerun")
    assert rust.read.role("pose").decoder.startswith("rerun")
    pd.testing.assert_frame_equal(log.table, rust.table, check_exact=True)


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_every_chunk_compression_reads_the_same(flight, log, tmp_path, compression):
    res, _ = flight
    path = write_mcap(res, tmp_path / f"f_{compression}.mcap", compression=compression,
                      truth_json=False)
    assert summarize(path).compression == (compression,)
    pd.testing.assert_frame_equal(read_flightlog(path).table, log.table)


def test_truth_json_beside_the_log(flight):
    res, path = flight
    doc = json.loads(truth_path(path).read_text())
    assert doc["model"] == pytest.approx({**doc["model"], "a_psi": 1.2, "a_beta": -0.8})
    assert doc["wind"]["wx"] == 4.0 and doc["lag_tau"] == 0.1
    assert doc["topics"]["/odom"] == "nav_msgs/msg/Odometry"
    assert len(doc["waypoints"]) == len(res.config.waypoints)


def test_truth_is_also_an_mcap_metadata_record(flight):
    from mcap.reader import make_reader

    with open(flight[1], "rb") as fh:
        recs = list(make_reader(fh).iter_metadata())
    doc = json.loads(next(r for r in recs if r.name == "sttlog_truth").metadata["json"])
    assert doc["model"]["a_beta"] == -0.8 and doc["seed"] == 21


def test_read_truth_from_the_json_or_the_metadata(flight, tmp_path):
    from sttlog.errors import InputError
    from sttlog.sim import read_truth

    res, path = flight
    assert read_truth(path)["wind"]["wy"] == 2.5
    alone = write_mcap(res, tmp_path / "alone.mcap", truth_json=False)
    assert not truth_path(alone).exists()
    assert read_truth(alone)["seed"] == 21
    other = tmp_path / "other.mcap"
    other.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(InputError, match="no truth JSON beside it"):
        read_truth(other)
