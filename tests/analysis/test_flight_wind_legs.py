"""Legs without a wind topic: each gets the flight's own wind with its interval; a wind
that steps halfway is followed leg by leg and the legs after it are re-planned in it.

Truth: the simulator's wind over each leg's rows.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from sttlog.analysis.legs import WIND_FLIGHT_LEG, Leg
from sttlog.analysis.pipeline import AnalyzeOptions, analyze
from sttlog.cli import app
from sttlog.sim import SimConfig, simulate, write_mcap

STEP_T = 105.0  # about halfway through the 7-waypoint demo mission (~212 s)
STEP = (0.0, 3.0)  # m/s: the east wind goes from -2 to +1


@pytest.fixture(scope="module")
def stepped():
    res = simulate(SimConfig(seed=1, wind_step=STEP, wind_step_t=STEP_T))
    analysis = analyze(res.flightlog(wind=False), AnalyzeOptions(rigorous=False, dubins=False))
    return res, analysis


def test_the_simulator_steps_the_wind_and_can_leave_the_wind_topic_out(stepped):
    res, _ = stepped
    t, wy = res.truth.t, res.truth.wy
    before, after = wy[(t > STEP_T - 20) & (t < STEP_T)], wy[(t > STEP_T) & (t < STEP_T + 20)]
    assert after.mean() - before.mean() == pytest.approx(3.0, abs=0.4)
    log = res.flightlog(wind=False)
    assert np.isnan(log.table["wx"]).all() and np.isnan(log.table["wy"]).all()
    assert np.isfinite(res.flightlog().table["wy"]).all()


def test_per_leg_winds_follow_the_step_and_the_legs_after_it_are_replanned_in_it(stepped):
    res, analysis = stepped
    fw = analysis.identification.flight_wind
    assert fw is not None and fw.model == "per-window"
    assert not fw.constancy.constant and not analysis.cut.wind_test.constant
    after = 0
    for r in analysis.results:
        lg = r.leg
        sl = slice(lg.row_start, lg.row_end + 1)
        truth = (res.truth.wx[sl].mean(), res.truth.wy[sl].mean())
        assert lg.wind_source == WIND_FLIGHT_LEG
        (nlo, nhi), (elo, ehi) = lg.wind_estimate.ci95
        assert nlo < lg.wind[0] < nhi and elo < lg.wind[1] < ehi
        assert abs(lg.wind[0] - truth[0]) < 0.3 and abs(lg.wind[1] - truth[1]) < 0.3
        if lg.t_end < STEP_T:
            assert lg.wind[1] == pytest.approx(-2.0, abs=0.5)
        if lg.t_start > STEP_T:
            after += 1
            assert lg.wind[1] == pytest.approx(1.0, abs=0.5)
            # re-planned in the leg's own (new) wind
            assert r.fast.wind == pytest.approx(lg.wind)
            assert r.fast.converged
    assert after >= 2
    assert any("each leg is re-planned in its own wind" in w for w in analysis.warnings)


def test_a_hand_built_leg_has_an_unknown_wind_covariance():
    leg = Leg(0, 0, 1, 0.0, 10.0, (0, 0, 0), (100, 0, 0), (1.0, 2.0), (0.1, 0.1), 0, 10)
    assert leg.wind_source == "logged"
    assert np.isnan(leg.wind_estimate.ci95[0][0])


@pytest.mark.slow
def test_analyze_on_a_log_without_a_wind_topic_gives_every_leg_a_wind_and_interval(tmp_path):
    res = simulate(SimConfig(seed=2, duration=100.0))
    log = tmp_path / "nowind.mcap"
    write_mcap(res, log, wind=False)
    runner = CliRunner()
    out = tmp_path / "out"
    r = runner.invoke(app, ["analyze", str(log), "--out", str(out), "--no-rigorous",
                            "--no-dubins", "--acceptance-radius", "15"])
    assert r.exit_code == 0, r.output
    coef = json.loads((out / "coefficients.json").read_text())
    assert coef["wind_estimate"]["source"] == "flight"
    assert coef["a_beta"]["value"] == pytest.approx(-0.8, rel=0.06)
    assert coef["model_used"]["source"]["a_beta"] == "identified"
    legs = json.loads((out / "legs.json").read_text())
    passes = [p for p in res.passes if p.t <= res.truth.t[-1]]
    assert len(legs) == len(passes) - 1 >= 2
    for lg in legs:
        assert lg["wind_source"].startswith("flight")
        for c in (0, 1):
            lo, hi = lg["wind_ci95"][c]
            assert lo < lg["wind"][c] < hi and hi - lo < 1.0
        assert lg["fast_time_s"] is not None
    html = (out / "report.html").read_text()
    assert "the flight&#39;s own estimate" in html or "the flight's own estimate" in html
