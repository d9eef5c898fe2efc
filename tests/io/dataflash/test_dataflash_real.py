"""A real ArduPlane log: pymavlink's own test log (tests/test.BIN in ArduPilot/pymavlink, an
ArduPlane V3.8.2 flight's first 64 KB: EKF2 NKF1/NKF2, no FMTU, cut short mid-message).

Not shipped: point ``STTLOG_REALDATA`` at a folder holding ``ardupilot/pymavlink_test.BIN``.
Every expected number here is computed from pymavlink's DFReader reading the same file
(an independent reader) or by hand from the values it gives.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sttlog.io import LogWarning, read_flightlog
from sttlog.io.config import ReadConfig

ROOT = os.environ.get("STTLOG_REALDATA")
LOG = Path(ROOT) / "ardupilot" / "pymavlink_test.BIN" if ROOT else None
pytestmark = pytest.mark.skipif(
    LOG is None or not LOG.is_file(),
    reason="real ArduPilot log not present: set STTLOG_REALDATA to a folder holding "
           "ardupilot/pymavlink_test.BIN (pymavlink's tests/test.BIN; not shipped with sttlog)")
THROW = 0.4
CFG = ReadConfig(full_throw=THROW)


def _dfreader(kind: str) -> list:
    from pymavlink import DFReader

    dfr = DFReader.DFReader_binary(str(LOG))
    out = []
    while (m := dfr.recv_match(type=kind)) is not None:
        out.append(m)
    dfr.close()
    return out


@pytest.fixture(scope="module")
def log():
    with pytest.warns(LogWarning, match="cut short"):
        return read_flightlog(LOG, config=CFG)


def test_roles_of_an_arduplane_3_8_log(log):
    assert log.read.to_json()["format"] == "dataflash"
    roles = {r: v["topic"] for r, v in log.read.to_json()["roles"].items()}
    assert roles == {"pose": "NKF1", "velocity": "NKF1", "wind": "NKF2", "rudder": "RCOU",
                     "waypoints": "CMD"}  # ARSPD_TYPE = 0: no airspeed sensor
    assert log.read.to_json()["ardupilot"]["units"].startswith("no FMTU messages")
    nkf1 = _dfreader("NKF1")
    t = (np.array([m.TimeUS for m in nkf1]) - nkf1[0].TimeUS) / 1e6  # jittery: 40 to 80 ms
    tab = log.table
    np.testing.assert_allclose(tab["x"], np.interp(tab["t"], t, [m.PN for m in nkf1]),
                               atol=1e-6)
    np.testing.assert_allclose(tab["y"], np.interp(tab["t"], t, [m.PE for m in nkf1]),
                               atol=1e-6)
    yaw = np.unwrap(np.radians([m.Yaw for m in nkf1]))  # centidegrees by DFReader's 'C'
    np.testing.assert_allclose(tab["psi"], np.interp(tab["t"], t, yaw), atol=1e-9)


def test_rudder_is_servo4_reversed_about_its_1200_us_trim(log):
    rud = log.read.to_json()["ardupilot"]["rudder"]
    assert (rud["column"], rud["range"]["trim_us"], rud["range"]["reversed"]) == ("C4", 1200.0,
                                                                                 True)
    rc, nk = _dfreader("RCOU"), _dfreader("NKF1")
    pwm = np.array([m.C4 for m in rc], dtype=float)
    # SERVO4 1100..1900 us, trim 1200, reversed: by hand, per side of the trim
    norm = -np.where(pwm >= 1200, (pwm - 1200) / 700, (pwm - 1200) / 100)
    t_rc = np.array([m.TimeUS for m in rc]) - nk[0].TimeUS
    want = np.interp(log.table["t"], t_rc / 1e6, norm * THROW)
    inside = (log.table["t"] >= t_rc[0] / 1e6) & (log.table["t"] <= t_rc[-1] / 1e6)
    np.testing.assert_allclose(log.table["delta_r"][inside], want[inside], atol=1e-9)
    assert pwm[0] == 1506 and log.table["delta_r"][inside].iloc[0] == pytest.approx(
        -306 / 700 * THROW, abs=5e-3)


def test_pos_about_the_ekf_origin_lands_on_the_ekf_position(log):
    with pytest.warns(LogWarning, match="cut short"):
        pos = read_flightlog(LOG, config=replace(CFG, topics={"pose": "POS"}))
    t0 = (pos.read.time_base.t0_unix_ns - log.read.time_base.t0_unix_ns) / 1e9
    for c in ("x", "y"):
        on_log = np.interp(pos.table["t"] + t0, log.table["t"], log.table[c])
        # the AHRS position is the EKF's (int32 1e-7 deg: 1.1 cm), on the ground at 0.2 m/s
        assert np.max(np.abs(pos.table[c] - on_log)) < 0.02, c


def test_mission_items_about_the_origin(log):
    cmd = [m for m in _dfreader("CMD")]
    org = next(m for m in _dfreader("ORGN") if m.Type == 0)
    wps = [m for m in cmd if m.CId == 16]
    assert len(log.waypoints) == len(wps) == 8  # home (CMD 0) and seven NAV_WAYPOINTs
    home = wps[0]
    # haversine on ArduPilot's sphere (R = 6378100 m): an independent formula, same sphere
    p1, p2 = math.radians(org.Lat), math.radians(home.Lat)
    dp, dl = p2 - p1, math.radians(home.Lng - org.Lng)
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    dist = 2 * 6_378_100.0 * math.asin(math.sqrt(h))
    assert math.hypot(*log.waypoints[0]) == pytest.approx(dist, abs=1e-3)
    assert log.waypoints[0][0] > 0 > log.waypoints[0][1]  # home is north-west of the origin


def test_utc_of_boot_agrees_with_pymavlinks_gps_clock(log):
    from pymavlink import DFReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dfr = DFReader.DFReader_binary(str(LOG))
        m = dfr.recv_match(type="NKF1")
        dfr.close()
    boot = log.read.to_json()["ardupilot"]["boot_unix_s"]
    assert boot + m.TimeUS / 1e6 == pytest.approx(m._timestamp, abs=0.02)
    assert log.read.to_json()["ardupilot"]["boot_utc"].startswith("2017-10-29T01:45:48")
