"""Library errors name settings; the command line adds the flag of the running command."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Annotated

import typer
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.cli._app import command_flags, describe, param_of_setting
from sttlog.errors import InputError, LogError, SttlogError

runner = CliRunner()


def _command(
    log: Annotated[Path, typer.Argument(help="log")],
    out: Annotated[Path | None, typer.Option("--out", help="folder")] = None,
    pose_topic: Annotated[str | None, typer.Option("--pose-topic")] = None,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    rigorous: Annotated[bool, typer.Option("--rigorous/--no-rigorous")] = True,
    acceptance_radius: float = 25.0,
    config: Annotated[Path | None, typer.Option()] = None,
) -> None:
    """A command with each kind of parameter declaration."""


def test_command_flags_read_the_typer_declarations():
    assert command_flags(_command) == {
        "out": "--out", "pose_topic": "--pose-topic", "as_json": "--json",
        "rigorous": "--rigorous", "acceptance_radius": "--acceptance-radius",
        "config": "--config"}


def test_settings_map_to_parameters():
    assert param_of_setting("topics.wind") == "wind_topic"
    assert param_of_setting("rudder.servo_index") == "config"
    assert param_of_setting("out_dir") == "out"
    assert param_of_setting("acceptance_radius") == "acceptance_radius"


def test_describe_adds_the_flags_that_exist_in_the_command():
    err = LogError("no waypoints", setting=("waypoints", "topics.pose", "acceptance_radius"))
    assert describe(err, _command) == "no waypoints (flags --pose-topic, --acceptance-radius)"
    assert describe(LogError("set [rudder] scale", setting="rudder.scale"), _command) == (
        "set [rudder] scale (in the --config file)")
    assert describe(InputError("bad", setting="out_dir"), _command) == "bad (flag --out)"
    assert describe(InputError("plain"), _command) == "plain"
    assert describe(InputError("no command", setting="out_dir")) == "no command"


def test_an_error_keeps_its_settings_through_pickle():
    err = pickle.loads(pickle.dumps(LogError("x", setting=("a", "topics.b"))))
    assert type(err) is LogError and str(err) == "x" and err.settings == ("a", "topics.b")
    assert SttlogError("y").settings == () and SttlogError("y").setting is None


def test_a_bad_topic_in_the_config_names_the_setting_and_the_flag(tmp_path):
    log = Path(__file__).resolve().parents[2] / "sample_logs" / "calm.mcap"
    cfg = tmp_path / "c.toml"
    cfg.write_text('[topics]\nwind = "/nope"\n')
    res = runner.invoke(app, ["info", str(log), "--config", str(cfg)])
    assert res.exit_code == 0, res.output
    problem = next(ln for ln in res.output.splitlines() if ln.startswith("problem:"))
    assert problem.startswith('problem: [topics] wind = "/nope": no such topic in the log')
    assert problem.endswith("(flag --wind-topic)")


def test_the_cli_error_line_carries_the_flag(tmp_path):
    res = runner.invoke(app, ["bench", "startup", "--runs", "0", "--no-cold"])
    assert res.exit_code == 2
    assert res.output.strip().endswith("runs must be >= 1, got 0 (flag --runs)")
