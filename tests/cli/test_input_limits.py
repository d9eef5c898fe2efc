"""Numbers and options out of their range are one-line errors (exit 2) before any work;
plan-batch reports a bad row as that row's error and plans the rest; every JSON printed is
strict JSON."""

from __future__ import annotations

import json
import math
import warnings

import pytest
from typer.testing import CliRunner

from sttlog.cli import app, run, show_warning
from sttlog.planning.fast import plan_fast
from sttlog.planning.kinematics import integrate_schedule

runner = CliRunner()
MODEL = ["--airspeed", "18", "--a-psi", "1.2", "--a-beta", "-0.8", "--delta-max", "0.35"]


def strict(text: str):
    """json.loads that refuses NaN and Infinity (JSON has neither)."""
    def no(c):
        raise ValueError(f"not JSON: {c}")

    return json.loads(text, parse_constant=no)


def one_error(res, *words: str) -> str:
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert err.startswith("sttlog: error: ") and "\n" not in err, err
    for w in words:
        assert w in err, err
    return err


def _model(**over: str) -> list[str]:
    args = list(MODEL)
    for flag, value in over.items():
        args[args.index("--" + flag.replace("_", "-")) + 1] = value
    return args


@pytest.mark.parametrize("flag, value", [
    ("a_psi", "5e-324"), ("a_psi", "1e308"), ("delta_max", "1e308"), ("delta_max", "inf"),
    ("airspeed", "1e308"), ("a_beta", "1e300")])
@pytest.mark.parametrize("method", ["fast", "rigorous"])
def test_planner_model_numbers_out_of_range_are_one_line(flag, value, method):
    res = runner.invoke(app, ["plan", "--start", "0,0,0", "--goal", "100,0,0",
                              "--method", method, *_model(**{flag: value})])
    one_error(res, flag, "--" + flag.replace("_", "-"))


@pytest.mark.parametrize("start, goal, word", [
    ("0,0,0", "1e17,0,0", "goal x"), ("-1e17,0,0", "0,0,0", "start x"),
    ("0,0,1e308", "100,0,0", "start psi"), ("0,0,0", "100,0,-1e5", "goal psi")])
def test_planner_cases_out_of_range_are_one_line(start, goal, word):
    res = runner.invoke(app, ["plan", "--start", start, "--goal", goal, "--method", "rigorous",
                              *MODEL])
    one_error(res, word)


def test_plan_json_start_equal_to_goal_rigorous_is_strict_json():
    res = runner.invoke(app, ["plan", "--start", "5,5,1", "--goal", "5,5,1", "--method",
                              "rigorous", "--json", *MODEL])
    assert res.exit_code == 0, res.output
    obj = strict(res.stdout)
    assert obj["rigorous"]["converged"] and obj["rigorous"]["time_s"] == 0.0
    assert obj["rigorous"]["lambda_x"] is None  # no costates at start = goal: null, not NaN


def test_plan_batch_reports_each_bad_row_and_plans_the_rest_with_both_methods(tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("x0,y0,psi0,xf,yf,psif,wx,wy\n"
                     "0,0,0,300,100,0,0,-3\n"              # 2 good
                     "0,0,0,1e17,0,0,0,0\n"                # 3 far away
                     "0,0,1e308,300,0,0,0,0\n"             # 4 heading out of range
                     "0,0,x,300,0,0,0,0\n"                 # 5 not a number
                     "0,0,0,300,0,0,0\n"                   # 6 a column short
                     "0,0,0,-200,150,1.5,2,1\n")           # 7 good
    res = runner.invoke(app, ["plan-batch", str(cases), "--method", "both", *MODEL])
    assert res.exit_code == 1
    rows = [strict(x) for x in res.stdout.splitlines()]
    assert len(rows) == 6
    errors = {r["line"]: r["error"] for r in rows if "error" in r}
    assert sorted(errors) == [3, 4, 5, 6]
    assert "goal x" in errors[3] and "start psi" in errors[4] and "psi0" in errors[5]
    assert "wy" in errors[6]
    assert all("\n" not in e for e in errors.values())
    from sttlog.model import VehicleModel

    model = VehicleModel(18, 1.2, -0.8, 0.35)
    for r in (rows[0], rows[5]):  # the good rows are planned, and their plans reach the goal
        assert r["fast"]["converged"] and r["rigorous"]["converged"]
        c = r["case"]
        plan = plan_fast(c["start"], c["goal"], c["wind"], model)
        end = integrate_schedule(c["start"], plan.schedule, model, c["wind"])
        assert math.hypot(end[0] - c["goal"][0], end[1] - c["goal"][1]) < 1e-6
        assert r["fast"]["time_s"] == pytest.approx(plan.time_s)
    assert "4 row(s) could not be planned" in res.stderr


@pytest.mark.parametrize("body, says", [(b"\xff\xfe\x00", "not UTF-8"), (None, "a folder")])
def test_plan_batch_cases_file_is_checked(tmp_path, body, says):
    p = tmp_path / "cases.csv"
    if body is None:
        p.mkdir()
    else:
        p.write_bytes(body)
    one_error(runner.invoke(app, ["plan-batch", str(p), *MODEL]), says)


@pytest.fixture()
def log_file(tmp_path):
    """A file where a log belongs: the options are checked before it is read."""
    p = tmp_path / "flight.mcap"
    p.write_bytes(b"not read")
    return p


@pytest.mark.parametrize("lag", ["inf", "-1", "nan", "1e308"])
def test_identify_lag_out_of_range_is_one_line(log_file, lag):
    one_error(runner.invoke(app, ["identify", str(log_file), "--lag", lag]), "lag", "--lag")


@pytest.mark.parametrize("flag, value", [("--airspeed", "1e308"), ("--a-psi", "5e-324"),
                                         ("--delta-max", "inf"),
                                         ("--acceptance-radius", "1e308")])
def test_analyze_given_coefficients_out_of_range_are_one_line(log_file, flag, value):
    one_error(runner.invoke(app, ["analyze", str(log_file), flag, value]), flag)


@pytest.mark.parametrize("command", ["analyze", "identify", "fleet"])
def test_out_that_cannot_be_a_folder_is_one_line(log_file, tmp_path, command):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    for out, says in (("/dev/null", "is a file, not a folder"),
                      (str(a_file), "is a file, not a folder"),
                      (str(a_file / "sub"), "so no folder can be made inside it")):
        res = runner.invoke(app, [command, str(log_file), "--out", out])
        one_error(res, "--out", says)


def test_usage_errors_are_one_line_not_a_usage_block(capsys):
    code = run("sttlog", ["plan", "--start", "0,0,0", "--goal", "1,0,0", "--airspeed", "abc",
                          "--a-psi", "1", "--a-beta", "0", "--delta-max", "0.3"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert err.startswith("sttlog: error: Invalid value for '--airspeed': 'abc'")
    assert "sttlog plan --help" in err
    assert run("sttlog", ["nosuch"]) == 2
    assert "\n" not in capsys.readouterr().err.strip()
    assert run("sttlog", ["plan", "--help"]) == 0


def test_warnings_are_one_line(capsys):
    show_warning(UserWarning("a.mcap was cut short\n  loaded the complete part"), UserWarning,
                 "x.py", 3)
    assert capsys.readouterr().err == ("sttlog: warning: a.mcap was cut short; loaded the "
                                       "complete part\n")
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show_warning
        warnings.warn("once", stacklevel=1)
    assert capsys.readouterr().err == "sttlog: warning: once\n"


def test_a_multiline_domain_error_is_printed_on_one_line():
    from sttlog.cli._app import reports_errors
    from sttlog.errors import LogError

    @reports_errors
    def command() -> None:
        raise LogError('meta.yaml: not YAML: while parsing a flow sequence\n  in "<unicode '
                       'string>", line 2, column 9:\n      path: [a, b\n            ^\n'
                       "expected ',' or ']'")

    import typer

    sub = typer.Typer()
    sub.command()(command)
    res = CliRunner().invoke(sub, [])
    one_error(res, "line 2, column 9", "expected ',' or ']'")
