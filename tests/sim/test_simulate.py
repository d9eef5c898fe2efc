"""The simulator flies the model it claims, passes its waypoints, and adds the noise it says."""

from __future__ import annotations

import numpy as np
import pytest

from sttlog.errors import InputError
from sttlog.flightlog import COLUMNS
from sttlog.model import VehicleModel
from sttlog.sim import NoiseConfig, SimConfig, simulate


@pytest.fixture(scope="module")
def demo():
    return simulate(SimConfig(seed=3))


def test_every_waypoint_is_passed_in_order_and_close(demo):
    idx = [p.index for p in demo.passes]
    assert idx == list(range(len(demo.config.waypoints)))
    assert max(p.distance for p in demo.passes) < 5.0
    times = [p.t for p in demo.passes]
    assert np.all(np.diff(times) > 10.0)


def test_truth_obeys_the_kinematic_model(demo):
    tr, m = demo.truth, demo.config.model
    dt = 1.0 / demo.config.rate_hz
    # psi_dot = a_psi delta_r: integrate r with the trapezoid rule against psi.
    psi_int = tr.psi[0] + np.concatenate([[0.0], np.cumsum(0.5 * (tr.r[1:] + tr.r[:-1]) * dt)])
    assert np.max(np.abs(psi_int - tr.psi)) < 0.02
    np.testing.assert_allclose(tr.r, m.a_psi * tr.delta_r)
    # x_dot = V cos(psi + a_beta delta) + w_x (the stated velocity is the derivative of x).
    vx_fd = np.gradient(tr.x, dt)
    vy_fd = np.gradient(tr.y, dt)
    assert np.percentile(np.abs(vx_fd - tr.vx), 99) < 0.05
    assert np.percentile(np.abs(vy_fd - tr.vy), 99) < 0.05
    air = np.hypot(tr.vx - tr.wx, tr.vy - tr.wy)
    np.testing.assert_allclose(air, m.airspeed, atol=1e-9)
    course = np.arctan2(tr.vy - tr.wy, tr.vx - tr.wx)
    err = np.angle(np.exp(1j * (course - tr.psi - m.a_beta * tr.delta_r)))
    assert np.max(np.abs(err)) < 1e-9


def test_constant_deflection_flies_the_exact_circle():
    # One waypoint far behind and a huge guidance gain: the command saturates at delta_max
    # for the first seconds, so the truth must follow the exact arc of radius rho.
    m = VehicleModel(airspeed=20.0, a_psi=1.0, a_beta=-0.5, delta_max=0.3)
    cfg = SimConfig(model=m, waypoints=((0.0, 0.0), (-3000.0, 1.0)), wind=(0.0, 0.0),
                    gust_std=0.0, lag_tau=0.0, excitation=0.0, start_heading=0.0,
                    guidance_gain=50.0, pitch=0.0, duration=4.0)
    tr = simulate(cfg).truth
    assert np.all(tr.delta_r == pytest.approx(0.3))
    w = m.a_psi * 0.3
    phase = tr.psi + m.a_beta * 0.3
    x_exact = (m.airspeed / w) * (np.sin(phase) - np.sin(m.a_beta * 0.3))
    y_exact = -(m.airspeed / w) * (np.cos(phase) - np.cos(m.a_beta * 0.3))
    np.testing.assert_allclose(tr.x, x_exact, atol=1e-6)
    np.testing.assert_allclose(tr.y, y_exact, atol=1e-6)
    np.testing.assert_allclose(tr.psi, w * tr.t, atol=1e-12)


def test_actuator_lag_is_first_order():
    res = simulate(SimConfig(seed=5, lag_tau=0.3, sim_hz=1000.0))
    dt = 1.0 / res.config.rate_hz
    d = res.truth.delta_r
    # delta_dot = (cmd - delta)/tau; the command is piecewise constant within a sample, so
    # compare over samples where the command did not move.
    steady = np.abs(np.diff(res.delta_cmd)) < 1e-4
    ddot = np.diff(d) / dt
    mid = 0.5 * (d[1:] + d[:-1])
    pred = (res.delta_cmd[:-1] - mid) / 0.3
    assert np.percentile(np.abs(ddot - pred)[steady], 95) < 2e-3
    assert np.max(np.abs(d)) <= res.config.model.delta_max + 1e-12


def test_noise_has_the_configured_spread(demo):
    nz, tr, me = demo.config.noise, demo.truth, demo.measured
    for sig, std in (("x", nz.position), ("psi", nz.heading), ("vy", nz.velocity),
                     ("wx", nz.wind), ("delta_r", nz.deflection), ("airspeed", nz.airspeed),
                     ("r", nz.yaw_rate)):
        got = np.std(getattr(me, sig) - getattr(tr, sig))
        assert got == pytest.approx(std, rel=0.05), sig


def test_excitation_gives_turns_of_many_rates(demo):
    r = np.abs(demo.truth.r)
    rmax = demo.config.model.turn_rate
    assert np.mean((r > 0.15 * rmax) & (r < 0.85 * rmax)) > 0.05
    assert np.mean(r > 0.99 * rmax) > 0.01  # and some saturated turns
    hist, _ = np.histogram(demo.truth.r, bins=10, range=(-rmax, rmax))
    assert np.count_nonzero(hist > 20) >= 8


def test_same_seed_same_flight_other_seed_other_noise():
    a = simulate(SimConfig(seed=11, duration=20.0))
    b = simulate(SimConfig(seed=11, duration=20.0))
    c = simulate(SimConfig(seed=12, duration=20.0))
    np.testing.assert_array_equal(a.measured.x, b.measured.x)
    assert not np.allclose(a.measured.x, c.measured.x)


def test_cyclic_mission_runs_for_the_duration():
    res = simulate(SimConfig(seed=1, duration=600.0))
    assert res.truth.t[-1] == pytest.approx(600.0)
    assert len(res.passes) > len(res.config.waypoints)
    assert max(p.distance for p in res.passes) < 15.0


def test_flightlog_view_has_every_column_and_the_truth(demo):
    log = demo.flightlog()
    assert list(log.table.columns[: len(COLUMNS)]) == list(COLUMNS)
    assert len(log.table) == len(demo.truth.t)
    np.testing.assert_allclose(log.table["x"], demo.measured.x)
    np.testing.assert_allclose(log.waypoints, np.asarray(demo.config.waypoints))
    assert log.read.sim.truth["model"]["a_beta"] == -0.8
    exact = demo.flightlog(truth=True)
    np.testing.assert_allclose(exact.table["delta_r"], demo.truth.delta_r)


def test_noise_free_config_gives_truth():
    res = simulate(SimConfig(seed=2, duration=10.0, noise=NoiseConfig().scaled(0.0)))
    np.testing.assert_array_equal(res.measured.psi, res.truth.psi)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"wind": (20.0, 0.0)}, "below the airspeed"),
        ({"waypoints": ((0.0, 0.0),)}, "at least 2 waypoints"),
        ({"sim_hz": 75.0}, "integer multiple"),
        ({"lag_tau": -1.0}, "lag_tau"),
    ],
)
def test_bad_configs_are_refused(kwargs, match):
    with pytest.raises(InputError, match=match):
        SimConfig(**kwargs)


def test_unflyable_mission_is_reported():
    cfg = SimConfig(waypoints=((0.0, 0.0), (2000.0, 0.0), (2000.0, 30.0)), start_heading=0.0,
                    excitation=0.0, gust_std=0.0, wind=(0.0, 0.0), acceptance_radius=1.0)
    with pytest.raises(InputError, match="turn radius"):
        simulate(cfg)
