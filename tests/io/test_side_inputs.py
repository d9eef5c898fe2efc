"""Side inputs checked before use: every config key by type and range, config files by kind,
size, encoding and nesting; each error one line naming the key or the file."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from sttlog.cli.options import split_config
from sttlog.errors import InputError
from sttlog.inputs import CONFIG_BYTES, Limit, number, one_line, read_text
from sttlog.io.config import config_from_dict, read_toml


@pytest.mark.parametrize("doc, key", [
    ({"rudder": {"offset": "x"}}, "rudder.offset"),
    ({"rudder": {"offset": 7.0}}, "rudder.offset"),
    ({"rudder": {"servo_index": True}}, "rudder.servo_index"),
    ({"rudder": {"servo_index": 2.5}}, "rudder.servo_index"),
    ({"rudder": {"servo_index": 10**9}}, "rudder.servo_index"),
    ({"rudder": {"servo_function": True}}, "rudder.servo_function"),
    ({"rudder": {"scale": 1e308}}, "rudder.scale"),
    ({"rudder": {"scale": 0.0}}, "rudder.scale"),
    ({"rudder": {"scale": "0.35"}}, "rudder.scale"),
    ({"rudder": {"full_throw": "x"}}, "rudder.full_throw"),
    ({"rudder": {"joint": 3}}, "rudder.joint"),
    ({"rudder": {"pwm_min": 1900, "pwm_max": 1100, "pwm_trim": 1500}}, "rudder.pwm_min"),
    ({"rudder": {"pwm_min": 1100, "pwm_max": 1e9, "pwm_trim": 1500}}, "rudder.pwm_max"),
    ({"rudder": {"pwm_min": 1100, "pwm_max": 1900}}, "pwm_trim"),
    ({"rudder": {"reversed": 1}}, "rudder.reversed"),
    ({"timebase": {"rate_hz": 1e9}}, "timebase.rate_hz"),
    ({"timebase": {"rate_hz": math.inf}}, "timebase.rate_hz"),
    ({"timebase": {"rate_hz": 5e-324}}, "timebase.rate_hz"),
    ({"timebase": {"max_gap_s": -1.0}}, "timebase.max_gap_s"),
    ({"timebase": {"clock": 3}}, "timebase.clock"),
    ({"frames": {"world": ["enu"]}}, "frames.world"),
    ({"window": {"start": 1e300}}, "window start"),
    ({"window": {"end": "soon"}}, "window end"),
])
def test_a_bad_config_value_is_one_line_naming_its_key(doc, key):
    with pytest.raises(InputError) as err:
        config_from_dict(doc, "fly.toml")
    msg = str(err.value)
    assert msg.startswith("fly.toml: ") and key in msg and "\n" not in msg
    if "." in key and " " not in key:
        assert err.value.settings[0].split(".")[0] == key.split(".")[0]


def test_good_config_values_still_load():
    cfg = config_from_dict({"rudder": {"servo_index": 3, "scale": 0.35, "offset": -0.01,
                                       "pwm_min": 1100, "pwm_max": 1900, "pwm_trim": 1500,
                                       "servo_function": 21},
                            "timebase": {"rate_hz": 50, "max_gap_s": 0.5}})
    assert (cfg.servo_index, cfg.rudder_scale, cfg.rate_hz, cfg.pwm_trim) == (3, 0.35, 50, 1500)


@pytest.mark.parametrize("value", ["inf", "nan", "1e308", "0", "-0.2", '"0.3"', "true"])
def test_vehicle_delta_max_out_of_range_is_refused(tmp_path, value):
    cfg = tmp_path / "v.toml"
    cfg.write_text(f"[vehicle]\ndelta_max = {value}\n")
    with pytest.raises(InputError, match=r"v\.toml: vehicle\.delta_max must be a number"):
        split_config(cfg)


def test_split_config_checks_the_reader_keys_before_any_log_is_read(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[vehicle]\ndelta_max = 0.35\n[timebase]\nrate_hz = 1e9\n")
    with pytest.raises(InputError, match=r"timebase\.rate_hz"):
        split_config(cfg)
    cfg.write_text("[vehicle]\ndelta_max = 0.35\n[rudder]\nscale = 0.5\n")
    doc, dmax = split_config(cfg)
    assert dmax == 0.35 and doc == {"rudder": {"scale": 0.5}}


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("make, says", [
    (lambda p: p.write_bytes(bytes(range(256))), "is not UTF-8 text (byte 128"),
    (lambda p: p.mkdir(), "is a folder, not a file"),
    (_fifo, "is not a regular file"),
    (lambda p: p.write_bytes(b"#" * (CONFIG_BYTES + 1)), "at most 1,048,576 are read"),
    (lambda p: p.write_text("a = " + "[" * 1000 + "]" * 1000 + "\n"), "nested too deeply"),
    (lambda p: p.write_text("x = " + "{a = " * 600 + "1" + "}" * 600 + "\n"),
     "nested too deeply"),
    (lambda p: p.write_text("[rudder\nscale = 1\n"), "not valid TOML"),
    (lambda p: None, "does not exist"),
])
def test_a_config_file_that_is_not_a_small_text_file_is_one_line_before_any_read(
        tmp_path, make, says):
    p = tmp_path / "c.toml"
    make(p)
    with pytest.raises(InputError) as err:
        read_toml(p)  # a FIFO would block a plain read forever
    assert says in str(err.value) and "\n" not in str(err.value)


def test_a_device_is_not_read():
    with pytest.raises(InputError, match="not a regular file"):
        read_text("/dev/zero", "config file", 100)  # an endless stream


def test_a_byte_order_mark_is_allowed(tmp_path):
    p = tmp_path / "c.toml"
    p.write_bytes("\ufeff[rudder]\nscale = 0.5\n".encode())
    assert read_toml(p) == {"rudder": {"scale": 0.5}}


def test_number_refuses_bools_strings_nan_and_values_out_of_range_with_the_unit():
    lim = Limit(1.0, 10.0, "Hz")
    assert number("rate", 5, lim) == 5.0
    for bad in (True, "5", math.nan, math.inf, 0.5, 11.0, None):
        with pytest.raises(InputError, match="rate must be a number") as err:
            number("rate", bad, lim)
        assert err.value.settings == ("rate",)
    with pytest.raises(InputError, match=r"1 <= value <= 10 Hz, got 11"):
        number("rate", 11, lim)


def test_one_line_joins_a_yaml_error_quoted_with_its_source():
    yaml = pytest.importorskip("yaml")
    with pytest.raises(yaml.YAMLError) as err:
        yaml.safe_load("storage:\n  path: [a, b\n  other: 1\n")
    text = str(err.value)
    assert text.count("\n") >= 4  # the form the issue saw: 5-7 lines with a caret
    line = one_line(text)
    assert "\n" not in line and "line 3" in line and "^" not in line
