"""The Rerun recording of an analysis, read back with Rerun's own .rrd reader
(rerun.chunk.RrdReader): the documented entity paths, every finite flown sample as a point
of the flown path, in the view mapping (east, -north), and the planned paths from each leg's
start to its end."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sttlog.analysis.pipeline import AnalyzeOptions, analyze
from sttlog.report.recording import save_recording
from sttlog.sim import SimConfig, simulate

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
CONFIG = SimConfig(seed=3, waypoints=((0.0, 0.0), (250.0, 60.0), (300.0, 330.0), (60.0, 380.0)))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    log = simulate(CONFIG).flightlog()
    a = analyze(log, AnalyzeOptions(acceptance_radius=15.0, rigorous=False))
    path = tmp_path_factory.mktemp("rec") / "recording.rrd"
    got = save_recording(path, log, a.results, a.identification, waypoints=a.cut.waypoints,
                         uncertainty=a.uncertainty, mission=a.mission)
    assert got == path and path.is_file()
    assert not list(path.parent.glob(".*.tmp"))  # written atomically, nothing left over
    from rerun.chunk import RrdReader

    static: dict[str, list] = {}
    temporal: dict[str, list] = {}
    for ch in RrdReader(path).stream():
        (static if ch.is_static else temporal).setdefault(ch.entity_path, []).append(
            ch.to_record_batch())
    return a, path, static, temporal


def _col(batches: list, name: str) -> list:
    out: list = []
    for b in batches:
        if name in b.schema.names:
            out.extend(b.column(name).to_pylist())
    return out


def _view(x, y) -> np.ndarray:
    """The documented map mapping: right = east, down = south."""
    return np.column_stack([np.asarray(y, float), -np.asarray(x, float)])


def test_the_documented_entities_are_there(recorded):
    a, _, static, temporal = recorded
    paths = set(static) | set(temporal)
    want = {"/world/flown", "/world/flown/vehicle", "/world/flown/heading", "/world/flown/wind",
            "/world/waypoints", "/world/wind", "/signals/delta_r", "/signals/psi_dot/measured",
            "/signals/psi_dot/predicted", "/signals/beta/measured", "/signals/beta/predicted",
            "/signals/speed/airspeed", "/signals/speed/ground", "/signals/speed/wind",
            "/description", "/world/mission", "/world/mission/vehicle"}
    for r in a.results:
        for kind in ("fast", "optimal", "dubins"):
            want |= {f"/world/legs/{r.leg.index}/{kind}",
                     f"/world/legs/{r.leg.index}/{kind}/vehicle"}
        want.add(f"/world/legs/{r.leg.index}/band")
    assert want <= paths, sorted(want - paths)
    assert not {p for p in paths if p.startswith("/world/legs/")
                and int(p.split("/")[3]) >= len(a.results)}


def test_the_flown_path_has_every_finite_sample_in_the_view_mapping(recorded):
    a, _, static, temporal = recorded
    tab = a.log.table
    ok = tab[["t", "x", "y"]].notna().all(axis=1).to_numpy()
    want = _view(tab["x"][ok], tab["y"][ok])
    (strips,) = _col(static["/world/flown"], "LineStrips2D:strips")
    assert len(strips) == 1 and len(strips[0]) == ok.sum() > 1000
    np.testing.assert_allclose(np.array(strips[0]), want, atol=1e-3)  # float32 in the file
    # the vehicle moves along it on the flight_time timeline, one point per sample
    pos = _col(temporal["/world/flown/vehicle"], "Points2D:positions")
    t = _col(temporal["/world/flown/vehicle"], "flight_time")
    assert len(pos) == ok.sum()
    np.testing.assert_allclose(np.array([p[0] for p in pos]), want, atol=1e-3)
    secs = np.array([v.total_seconds() for v in t])
    np.testing.assert_allclose(np.sort(secs), tab["t"][ok].to_numpy(), atol=1e-6)


def test_waypoints_and_planned_paths_sit_where_the_legs_are(recorded):
    a, _, static, temporal = recorded
    (wp,) = _col(static["/world/waypoints"], "Points2D:positions")
    np.testing.assert_allclose(np.array(wp), _view(a.cut.waypoints[:, 0], a.cut.waypoints[:, 1]),
                               atol=1e-3)
    assert _col(static["/world/waypoints"], "Points2D:labels") == [
        [f"WP{i}" for i in range(len(a.cut.waypoints))]]
    for r in a.results:
        lg = r.leg
        (strip,) = _col(static[f"/world/legs/{lg.index}/fast"], "LineStrips2D:strips")[0]
        pts = np.array(strip)
        # the fast path starts at the flown state at the passage and ends at the next one
        np.testing.assert_allclose(pts[0], _view([lg.start[0]], [lg.start[1]])[0], atol=0.01)
        np.testing.assert_allclose(pts[-1], _view([lg.end[0]], [lg.end[1]])[0], atol=0.01)
        t = _col(temporal[f"/world/legs/{lg.index}/fast/vehicle"], "flight_time")
        secs = np.array([v.total_seconds() for v in t])
        assert secs.min() == pytest.approx(lg.t_start, abs=1e-6)
        assert secs.max() == pytest.approx(lg.t_start + r.fast.time_s, abs=1e-6)


def test_the_mission_path_joins_the_passages_on_the_timeline_of_the_flight(recorded):
    a, _, static, temporal = recorded
    (strip,) = _col(static["/world/mission"], "LineStrips2D:strips")[0:1]
    pts = np.array(strip[0])
    legs = [r.leg for r in a.results]
    np.testing.assert_allclose(pts[0], _view([legs[0].start[0]], [legs[0].start[1]])[0],
                               atol=0.01)
    np.testing.assert_allclose(pts[-1], _view([legs[-1].end[0]], [legs[-1].end[1]])[0],
                               atol=0.01)
    for lg in legs[:-1]:  # it passes every waypoint passage on the way
        d = np.hypot(*(pts - _view([lg.end[0]], [lg.end[1]])[0]).T)
        assert d.min() < 0.01
    t = _col(temporal["/world/mission/vehicle"], "flight_time")
    secs = np.array([v.total_seconds() for v in t])
    assert secs.min() == pytest.approx(legs[0].t_start, abs=1e-6)
    assert secs.max() == pytest.approx(legs[0].t_start + a.mission.time_s, abs=1e-6)


@pytest.mark.skipif(RERUN is None, reason="the rerun CLI ships with rerun-sdk; not on PATH")
def test_rerun_verifies_the_file(recorded):
    _, path, _, _ = recorded
    subprocess.run([RERUN, "rrd", "verify", str(path)], check=True, capture_output=True)


def test_each_band_holds_20_drawn_paths_labelled_with_the_interval(recorded):
    a, _, static, _ = recorded
    for r, li in zip(a.results, a.uncertainty.legs, strict=True):
        batches = static[f"/world/legs/{r.leg.index}/band"]
        (strips,) = _col(batches, "LineStrips2D:strips")  # one row of 20 strips
        assert len(strips) == 20
        lo, hi = li.optimal_time_ci95
        (labels,) = _col(batches, "LineStrips2D:labels")
        label = labels[0]
        assert f"95 %: {lo:.2f} to {hi:.2f} s" in label
        # each drawn path ends at the leg's end state (view mapping)
        end = _view([r.leg.end[0]], [r.leg.end[1]])[0]
        for s in strips:
            assert np.hypot(*(np.array(s[-1]) - end)) < 0.05


def test_wind_speed_is_beside_airspeed_and_ground_speed(recorded):
    a, _, _, temporal = recorded
    tab = a.log.table
    wind = np.hypot(tab["wx"], tab["wy"]).to_numpy()
    got = np.array(_col(temporal["/signals/speed/wind"], "Scalars:scalars"), float).ravel()
    np.testing.assert_allclose(np.sort(got), np.sort(wind[np.isfinite(wind)]), rtol=1e-6)
    ground = _col(temporal["/signals/speed/ground"], "Scalars:scalars")
    assert len(ground) == np.isfinite(np.hypot(tab["vx"], tab["vy"])).sum()


def _secs(values: list) -> np.ndarray:
    return np.array([v.total_seconds() for v in values])


def test_every_legs_plans_are_there_with_their_samples(recorded):
    """Each drawable plan of every leg: its line holds the plan sampled at 10 Hz
    (sample_arrays, ends included) in the view mapping, and its vehicle the same points at
    the leg's start + the sample times; each band the drawn plans at 2 Hz."""
    from sttlog.report.recording_paths import BAND_RATE_HZ

    a, _, static, temporal = recorded
    seen = 0
    for k, r in enumerate(a.results):
        i = r.leg.index
        for kind, plan in (("fast", r.fast), ("optimal", r.optimal), ("dubins", r.dubins)):
            path = f"/world/legs/{i}/{kind}"
            if plan is None or not plan.converged or plan.time_s <= 0.0:
                assert path not in static
                continue
            ts, states, _ = plan.sample_arrays(10.0)
            want = _view(states[:, 0], states[:, 1])
            (strip,) = _col(static[path], "LineStrips2D:strips")[0]
            assert len(strip) == len(ts) >= 2
            np.testing.assert_allclose(np.array(strip), want, atol=1e-3)
            (label,) = _col(static[path], "LineStrips2D:labels")[0]
            assert label.startswith(f"leg {i} {'Dubins' if kind == 'dubins' else kind}")
            assert f"{plan.time_s:.2f} s" in label
            veh = temporal[f"{path}/vehicle"]
            secs = _secs(_col(veh, "flight_time"))
            np.testing.assert_allclose(secs, r.leg.t_start + ts, atol=1e-6)
            pos = np.array([p[0] for p in _col(veh, "Points2D:positions")])
            np.testing.assert_allclose(pos, want, atol=1e-3)
            seen += 1
        drawn = [p for p in a.uncertainty.band(k) if p.converged and p.time_s > 0.0]
        (strips,) = _col(static[f"/world/legs/{i}/band"], "LineStrips2D:strips")
        assert [len(s) for s in strips] == [len(p.sample_times(BAND_RATE_HZ)) for p in drawn]
        for s, p in zip(strips, drawn, strict=True):
            _, st, _ = p.sample_arrays(BAND_RATE_HZ)
            np.testing.assert_allclose(np.array(s), _view(st[:, 0], st[:, 1]), atol=1e-3)
    assert seen >= 2 * len(a.results)


def test_the_constant_styles_are_static_beside_each_path(recorded):
    """Colours, radii and draw orders as the module's tables give them, on every leg's line
    and vehicle (static, one row each)."""
    import rerun as rr

    from sttlog.report.recording import COLORS, DRAW_ORDER

    def rgba(c):
        return rr.components.ColorBatch([c]).as_arrow_array().to_pylist()[0]

    _, _, static, _ = recorded
    legs = {p.split("/")[3] for p in static if p.startswith("/world/legs/")}
    assert legs
    for i in legs:
        for kind in ("fast", "optimal", "dubins"):
            line, veh = static[f"/world/legs/{i}/{kind}"], static[f"/world/legs/{i}/{kind}/vehicle"]
            assert _col(line, "LineStrips2D:colors") == [[rgba(COLORS[kind])]]
            assert _col(line, "LineStrips2D:radii") == [[-1.5]]
            assert _col(line, "LineStrips2D:draw_order") == [[DRAW_ORDER[kind]]]
            assert _col(line, "LineStrips2D:show_labels") == [[False]]
            assert _col(veh, "Points2D:colors") == [[rgba(COLORS[kind])]]
            assert _col(veh, "Points2D:radii") == [[-4.0]]
            assert _col(veh, "Points2D:draw_order") == [[DRAW_ORDER["points"]]]
        band = static[f"/world/legs/{i}/band"]
        assert _col(band, "LineStrips2D:colors") == [[rgba(COLORS["band"])]]
        assert _col(band, "LineStrips2D:draw_order") == [[DRAW_ORDER["band"]]]
