"""`sttlog plan` and `sttlog plan-batch` as a user runs them."""

import json
import math

import pytest
from typer.testing import CliRunner

from sttlog.cli import app

runner = CliRunner()
MODEL = ["--airspeed", "10", "--a-psi", "1", "--a-beta", "-1",
         "--delta-max", str(math.pi / 18)]


def test_plan_json_has_the_documented_shape():
    res = runner.invoke(app, ["plan", "--start", "0,0,0", "--goal",
                              f"100,-100,{-math.pi / 4}", "--wind", "-2,-4", *MODEL, "--json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["case"]["wind"] == [-2.0, -4.0] and obj["case"]["a_beta"] == -1.0
    fast = obj["fast"]
    assert fast["path_type"] == "LSL" and fast["converged"] is True
    assert fast["time_s"] == pytest.approx(13.68, abs=0.01)
    assert sum(s["duration_s"] for s in fast["segments"]) == pytest.approx(fast["time_s"])
    assert {s["delta_r"] for s in fast["segments"]} <= {-math.pi / 18, 0.0}


def test_plan_summary_is_readable_and_negative_numbers_parse():
    res = runner.invoke(app, ["plan", "--start", "-5,-5,0", "--goal", "100,0,0",
                              "--wind", "0,-3", *MODEL])
    assert res.exit_code == 0, res.output
    assert "fast:" in res.stdout and " s" in res.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["--wind", "0,-12"], "below the airspeed"),
        (["--wind", "nan,0"], "finite"),
        (["--goal", "1,2"], "--goal needs 3"),
        (["--goal", "1,x,2"], "--goal needs 3"),
        (["--method", "slow"], "--method"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message):
    base = {"--start": "0,0,0", "--goal": "100,0,0", "--wind": "0,0"}
    for k, v in zip(args[::2], args[1::2], strict=True):
        base[k] = v
    flat = [x for kv in base.items() for x in kv if kv[0] != "--method"]
    if "--method" in base:
        flat += ["--method", base["--method"]]
    res = runner.invoke(app, ["plan", *flat, *MODEL])
    assert res.exit_code == 2
    assert message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.output


@pytest.mark.parametrize("flag, value, message", [
    ("--airspeed", "0", "airspeed"), ("--delta-max", "-1", "delta_max"),
    ("--a-psi", "0", "a_psi")])
def test_bad_model_is_one_line_and_exit_2(flag, value, message):
    args = list(MODEL)
    args[args.index(flag) + 1] = value
    res = runner.invoke(app, ["plan", "--start", "0,0,0", "--goal", "10,0,0", *args])
    assert res.exit_code == 2 and message in res.stderr


def test_plan_batch_plans_each_row_and_reports_bad_rows(tmp_path):
    csv = tmp_path / "cases.csv"
    csv.write_text("x0,y0,psi0,xf,yf,psif,wx,wy\n"
                   "0,0,0,100,0,0,0,-3\n"
                   "0,0,0,100,100,1.5707963267948966,-2,0\n"
                   "0,0,0,100,0,0,20,0\n")
    res = runner.invoke(app, ["plan-batch", str(csv), *MODEL])
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert res.exit_code == 1
    assert [ln.get("fast", {}).get("path_type") for ln in lines[:2]] == ["RSL", "RSR"]
    assert lines[2]["line"] == 4 and "airspeed" in lines[2]["error"]


def test_plan_batch_names_missing_columns(tmp_path):
    csv = tmp_path / "cases.csv"
    csv.write_text("x0,y0,xf,yf\n0,0,1,1\n")
    res = runner.invoke(app, ["plan-batch", str(csv), *MODEL])
    assert res.exit_code == 2 and "psi0" in res.stderr


def test_plan_in_plain_python_gives_the_compiled_plan_and_loads_no_numba():
    """`sttlog plan` runs the fast planner as plain Python (sttlog.jit): a new process gives
    bit for bit the plan the numba-compiled planner gives here, on Table 1's cases."""
    import subprocess
    import sys

    from sttlog.model import VehicleModel
    from sttlog.planning.fast import plan_fast

    model = VehicleModel(10.0, 1.0, -1.0, math.pi / 18)
    cases = [((0, 0, 0), (100, -100, -math.pi / 4), (-2, -4)),
             ((0, 0, 0), (20, 0, math.pi), (3, 3)),
             ((-5, -5, 1.0), (150, 40, -2.0), (0, -6))]
    probe = ("import json, sys; from sttlog.cli import main; sys.argv = ['sttlog', 'plan', "
             "*sys.argv[1:]]\ntry:\n    main()\nexcept SystemExit:\n    pass\n"
             "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'numba')))")
    for start, goal, wind in cases:
        args = ["--start", ",".join(map(str, start)), "--goal", ",".join(map(str, goal)),
                "--wind", ",".join(map(str, wind)), *MODEL, "--json"]
        out = subprocess.run([sys.executable, "-c", probe, *args], capture_output=True,
                             text=True, check=True).stdout.splitlines()
        fast = json.loads(out[0])["fast"]
        assert json.loads(out[1]) == []  # numba never imported
        ref = plan_fast(start, goal, wind, model)
        assert ref.converged and fast["converged"]
        assert fast["time_s"] == ref.time_s and fast["path_type"] == ref.path_type
        assert [s["duration_s"] for s in fast["segments"]] == [s.duration for s in ref.segments]
