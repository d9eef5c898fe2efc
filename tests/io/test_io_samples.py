"""The shipped sample logs: small, readable, and exactly what sample_logs/make_samples.py makes."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from sttlog.io import read_flightlog
from sttlog.sim import simulate

FOLDER = Path(__file__).resolve().parents[2] / "sample_logs"


def _samples():
    spec = importlib.util.spec_from_file_location("make_samples", FOLDER / "make_samples.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.SAMPLES


SAMPLES = _samples()


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_sample_log_is_small_and_matches_its_recipe_and_truth(name):
    path = FOLDER / f"{name}.mcap"
    assert path.stat().st_size < 5_000_000
    truth = json.loads((FOLDER / f"{name}.truth.json").read_text())
    cfg = SAMPLES[name]
    assert truth["model"]["a_psi"] == cfg.model.a_psi
    assert truth["model"]["a_beta"] == cfg.model.a_beta
    log = read_flightlog(path)
    assert log.read.warnings == ()
    np.testing.assert_allclose(log.waypoints, np.asarray(truth["waypoints"]), atol=1e-9)
    res = simulate(cfg)  # seeded: the same flight
    for col in ("x", "y", "psi", "delta_r"):
        np.testing.assert_allclose(log.table[col], getattr(res.measured, col), atol=1e-9)
    assert [p["index"] for p in truth["passes"]] == [p.index for p in res.passes]


def test_demo_sample_is_the_documented_mission():
    truth = json.loads((FOLDER / "demo.truth.json").read_text())
    assert len(truth["waypoints"]) == 7
    assert truth["model"] == pytest.approx({**truth["model"], "airspeed": 18.0, "a_psi": 1.2,
                                            "a_beta": -0.8, "delta_max": 0.35})
    assert 120.0 < truth["duration"] < 400.0
    assert max(p["distance"] for p in truth["passes"]) < 15.0
