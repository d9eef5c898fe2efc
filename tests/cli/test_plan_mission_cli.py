"""`sttlog plan-mission WAYPOINTS.csv` as a user runs it: the mission object, the same as
the library's, and one-line errors with exit status 2."""

import json

import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.model import VehicleModel
from sttlog.planning.mission import plan_mission
from tests.fresh import run_fresh

runner = CliRunner()
MODEL = ["--airspeed", "18", "--a-psi", "1.2", "--a-beta", "-0.8", "--delta-max", "0.35"]
WAYPOINTS = [(300.0, 100.0), (350.0, 500.0), (0.0, 700.0)]


def _csv(tmp_path, rows, header="x,y"):
    p = tmp_path / "mission.csv"
    p.write_text(header + "\n" + "".join(f"{a},{b}\n" for a, b in rows))
    return p


@pytest.mark.parametrize("first_is_start", [False, True])
def test_the_json_is_the_library_mission_object(tmp_path, first_is_start):
    rows = [(10.0, -5.0), *WAYPOINTS] if first_is_start else WAYPOINTS
    res = runner.invoke(app, ["plan-mission", str(_csv(tmp_path, rows)), "--start",
                              "10,-5,0.3", "--wind", "3,-2", *MODEL, "--json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    want = plan_mission((10.0, -5.0, 0.3), WAYPOINTS, (3.0, -2.0),
                        VehicleModel(18.0, 1.2, -0.8, 0.35)).to_json()
    assert obj == json.loads(json.dumps(want))
    assert obj["model"] == {"airspeed": 18.0, "a_psi": 1.2, "a_beta": -0.8, "delta_max": 0.35}
    assert "flown_total_s" not in obj and "legs_optimal_total_s" not in obj
    # a first row at the start is the start itself: three legs either way
    assert [lg["end"][:2] for lg in obj["legs"]] == [list(w) for w in WAYPOINTS]
    assert obj["legs"][0]["start"] == [10.0, -5.0, 0.3]
    assert all(lg["wind"] == [3.0, -2.0] for lg in obj["legs"])


def test_the_summary_names_every_leg_and_the_total(tmp_path):
    res = runner.invoke(app, ["plan-mission", str(_csv(tmp_path, WAYPOINTS)), "--start",
                              "0,0,0", *MODEL])
    assert res.exit_code == 0, res.output
    total = plan_mission((0.0, 0.0, 0.0), WAYPOINTS, (0.0, 0.0),
                         VehicleModel(18.0, 1.2, -0.8, 0.35)).time_s
    assert f"mission optimal total {total:.3f} s" in res.stdout
    assert sum("leg " in line for line in res.stdout.splitlines()) == len(WAYPOINTS)


def test_an_east_north_file_is_read_in_its_frame(tmp_path):
    p = _csv(tmp_path, [(y, x) for x, y in WAYPOINTS], header="east,north")
    res = runner.invoke(app, ["plan-mission", str(p), "--start", "0,0,0", *MODEL, "--json"])
    assert res.exit_code == 0, res.output
    ends = [lg["end"][:2] for lg in json.loads(res.stdout)["legs"]]
    assert ends == [list(w) for w in WAYPOINTS]


@pytest.mark.parametrize("args, rows, header, message", [
    (["--wind", "0,-20"], WAYPOINTS, "x,y", "below the airspeed 18 m/s"),
    (["--start", "0,0"], WAYPOINTS, "x,y", "--start needs 3"),
    ([], WAYPOINTS, "a,b", "header must state the frame"),
    ([], [(300.0, 100.0), (300.0, 100.0)], "x,y", "waypoint 1 is at the position of "
     "waypoint 0"),
    ([], [("300", "nan"), (1, 2)], "x,y", "finite"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, rows, header, message):
    argv = ["plan-mission", str(_csv(tmp_path, rows, header)), "--start", "0,0,0", *MODEL,
            *args]
    res = runner.invoke(app, argv)
    assert res.exit_code == 2
    assert message in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_a_missing_file_is_named(tmp_path):
    res = runner.invoke(app, ["plan-mission", str(tmp_path / "none.csv"), "--start", "0,0,0",
                              *MODEL])
    assert res.exit_code == 2 and "does not exist" in res.output


PROBE = """
import json, os, sys
heavy = ("pandas", "scipy", "rerun", "matplotlib", "dask", "pyarrow", "statsmodels")
end = os._exit
def report(code):  # main() ends the process here, its output flushed, without teardown
    print(json.dumps({"code": code, "loaded": sorted(m for m in heavy if m in sys.modules)}),
          flush=True)
    end(code)
os._exit = report
from sttlog.cli import main
sys.argv = ARGV
main()
"""


def test_the_command_loads_no_library_it_does_not_plan_with(tmp_path):
    # a fresh interpreter, as the user's: plan-mission needs numpy and numba only, and
    # ends without Python's teardown once its output is out
    argv = ["sttlog", "plan-mission", str(_csv(tmp_path, WAYPOINTS)), "--start", "0,0,0",
            "--wind", "3,-2", *MODEL, "--json"]
    proc = run_fresh(f"ARGV = {argv!r}\n{PROBE}")
    assert proc.returncode == 0, proc.stderr
    *printed, last = proc.stdout.strip().splitlines()
    got = json.loads(last)
    assert got["code"] == 0 and got["loaded"] == []
    assert len(json.loads(printed[-1])["legs"]) == len(WAYPOINTS)
