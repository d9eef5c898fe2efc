"""`sttlog analyze` over a time window, and with given coefficients on a log without rudder.

References: the simulator's own waypoint passages (its truth) for the legs of a window; the
same flight written with its rudder topic for the legs re-planned without it.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from sttlog.analysis.legs import cut_legs
from sttlog.analysis.pipeline import AnalyzeOptions, Coefficients, analyze
from sttlog.cli import app
from sttlog.errors import InputError
from sttlog.flightlog import FlightLog
from sttlog.io import read_flightlog
from sttlog.sim import SimConfig, simulate, write_mcap

runner = CliRunner()
GIVEN = ["--a-psi", "1.2", "--a-beta", "-0.8", "--delta-max", "0.35"]
FAST = ["--no-rigorous", "--no-recording", "--no-dubins", "--acceptance-radius", "15"]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """One pass of the default mission (7 waypoints), with and without its rudder topic."""
    d = tmp_path_factory.mktemp("given")
    sim = simulate(SimConfig(seed=9))
    return sim, write_mcap(sim, d / "with.mcap"), write_mcap(sim, d / "without.mcap",
                                                            rudder=False)


def _legs(out) -> list[dict]:
    return json.loads((out / "legs.json").read_text())


def test_a_window_gives_the_legs_between_the_passages_inside_it(flight, tmp_path):
    sim, with_rudder, _ = flight
    p = sim.passes
    start, end = p[2].t - 5.0, p[5].t + 5.0  # the passages of waypoints 2..5 inside
    res = runner.invoke(app, ["analyze", str(with_rudder), "--out", str(tmp_path / "w"),
                              "--start", f"{start}", "--end", f"{end}", *FAST])
    assert res.exit_code == 0, res.output
    legs = _legs(tmp_path / "w")
    assert [(lg["waypoint_from"], lg["waypoint_to"]) for lg in legs] == [
        (p[k].index, p[k + 1].index) for k in (2, 3, 4)]
    # the whole log's legs over the same passages, cut from the same measurements
    whole = {(lg.waypoint_from, lg.waypoint_to): lg
             for lg in cut_legs(read_flightlog(with_rudder), acceptance_radius=15).legs}
    for lg in legs:
        ref = whole[(lg["waypoint_from"], lg["waypoint_to"])]
        # t = 0 is the first sample of the window (to one 50 Hz sample)
        assert lg["t_start"] == pytest.approx(ref.t_start - start, abs=0.021)
        assert lg["flown_time_s"] == pytest.approx(ref.flown_time_s, abs=1e-9)
        assert lg["start"] == pytest.approx(list(ref.start), abs=1e-9)
    coef = json.loads((tmp_path / "w" / "coefficients.json").read_text())
    assert coef["window"]["start_s"] == pytest.approx(start)
    assert coef["a_psi"]["value"] == pytest.approx(sim.config.model.a_psi, rel=0.03)
    assert "window: " in res.stdout


def test_given_coefficients_replan_a_log_without_rudder_and_say_so(flight, tmp_path):
    _, with_rudder, without = flight
    res = runner.invoke(app, ["analyze", str(without), "--out", str(tmp_path / "n"),
                              *GIVEN, *FAST])
    assert res.exit_code == 0, res.output
    assert "identification skipped" in res.stdout
    ref = runner.invoke(app, ["analyze", str(with_rudder), "--out", str(tmp_path / "r"),
                              *GIVEN, *FAST])
    assert ref.exit_code == 0, ref.output
    got, want = _legs(tmp_path / "n"), _legs(tmp_path / "r")
    assert len(got) == len(want) == 6  # every leg of the mission
    for a, b in zip(got, want, strict=True):  # the same flight, the same model
        assert a["fast_time_s"] == pytest.approx(b["fast_time_s"], rel=1e-9)
        assert a["flown_time_s"] == b["flown_time_s"]
    coef = json.loads((tmp_path / "n" / "coefficients.json").read_text())
    assert "a_psi" not in coef  # no identification
    assert coef["identification_skipped"].startswith("identification skipped")
    assert coef["model_used"]["source"] == {"a_psi": "given", "a_beta": "given",
                                            "delta_max": "given",
                                            "airspeed": "median of the log"}
    html = (tmp_path / "n" / "report.html").read_text()
    assert "Identification skipped" in html and "Not identifiable" not in html


def test_without_rudder_and_without_coefficients_the_error_names_the_fix(flight, tmp_path):
    _, _, without = flight
    res = runner.invoke(app, ["analyze", str(without), "--out", str(tmp_path / "x"), *FAST])
    assert res.exit_code == 2
    assert "no topic for the required rudder role" in res.stderr
    assert "--rudder-topic, --a-psi, --a-beta, --delta-max" in res.stderr  # the CLI's flags
    # two of three given: identification is still needed, so is the rudder
    res = runner.invoke(app, ["analyze", str(without), "--out", str(tmp_path / "x"),
                              "--a-psi", "1.2", "--a-beta", "-0.8", *FAST])
    assert res.exit_code == 2 and "rudder role" in res.stderr


def _no_air_no_wind(sim) -> FlightLog:
    log = sim.flightlog()
    tab = log.table.copy()
    for c in ("wx", "wy", "airspeed", "delta_r"):
        tab[c] = np.nan
    return FlightLog(table=pd.DataFrame(tab), waypoints=log.waypoints, read=log.read)


def test_no_airspeed_and_no_wind_asks_for_the_airspeed(flight):
    sim, _, _ = flight
    opts = AnalyzeOptions(coefficients=Coefficients(1.2, -0.8, 0.35), rigorous=False,
                          dubins=False)
    with pytest.raises(InputError, match=r"no airspeed topic and no wind topic.*airspeed "
                       r"coefficient") as err:
        analyze(_no_air_no_wind(sim), opts)
    assert "airspeed" in err.value.settings and "--" not in str(err.value)
