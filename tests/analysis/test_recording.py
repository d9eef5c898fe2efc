"""The recording plots the yaw rate the identification used, named for what it is."""

from __future__ import annotations

import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sttlog.flightlog import FlightLog
from sttlog.identify import identify
from sttlog.identify.regressors import sg_derivative
from sttlog.io.readinfo import Derived
from sttlog.report.recording import psi_dot_series, save_recording, signal_regressors
from sttlog.sim import SimConfig, simulate

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


@pytest.fixture(scope="module")
def flights():
    """A simulated flight read as measured (gyro r) and as a log without a yaw rate (there
    ``r`` is what the reader puts in, the plain derivative of psi, and ``read`` says so),
    with the identification of the latter."""
    log = simulate(SimConfig(seed=4, duration=120.0)).flightlog()
    table = log.table.copy()
    table["r"] = np.gradient(table["psi"].to_numpy(), table["t"].to_numpy())
    derived = FlightLog(table, log.waypoints,
                        replace(log.read, derived=(Derived.YAW_RATE_DERIVED,)))
    return log, derived, identify(derived)


def test_the_recording_gets_the_regressors_identification_used(flights):
    log, derived, ident = flights
    reg = signal_regressors(derived, ident)
    assert reg is ident.data.regressors
    assert reg.psi_dot_source == "SG derivative of psi"
    # the Savitzky-Golay derivative of psi, not the table's r
    dt = float(np.median(np.diff(derived.table["t"])))
    np.testing.assert_allclose(reg.psi_dot, sg_derivative(derived.table["psi"].to_numpy(), dt))
    assert psi_dot_series(reg) == ("derived", "derived: d psi/dt (no measured yaw rate)")
    # without an identification the same rule decides
    assert signal_regressors(derived, None).psi_dot_source == "SG derivative of psi"
    measured = signal_regressors(log, None)
    assert measured.psi_dot_source == "measured r"
    np.testing.assert_array_equal(measured.psi_dot, log.table["r"].to_numpy())
    assert psi_dot_series(measured) == ("measured", "measured r")


@pytest.mark.skipif(RERUN is None, reason="the rerun CLI ships with rerun-sdk; not on PATH")
def test_a_log_without_yaw_rate_is_not_plotted_as_measured(flights, tmp_path):
    _, derived, ident = flights
    rrd = save_recording(tmp_path / "r.rrd", derived, [], ident)
    printed = subprocess.run([RERUN, "rrd", "print", "-vv", str(rrd)], check=True,
                             capture_output=True, text=True).stdout
    assert " - /signals/psi_dot/derived " in printed
    assert "/signals/psi_dot/measured" not in printed
    assert " - /signals/psi_dot/predicted " in printed
