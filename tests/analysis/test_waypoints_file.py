"""--waypoints FILE: the frame must be stated and is converted once."""

import numpy as np
import pytest

from sttlog.analysis.waypoints import read_waypoints
from sttlog.errors import InputError
from sttlog.report.recording import to_view


def test_csv_in_ned_order_is_taken_as_is(tmp_path):
    f = tmp_path / "wp.csv"
    f.write_text("north,east\n0,0\n600,150\n")
    assert read_waypoints(f) == pytest.approx(np.array([[0, 0], [600, 150]]))


def test_csv_in_enu_order_is_swapped_into_the_paper_frame(tmp_path):
    f = tmp_path / "wp.csv"
    f.write_text("east,north\n0,0\n150,600\n")
    assert read_waypoints(f) == pytest.approx(np.array([[0, 0], [600, 150]]))


def test_a_mission_file_may_say_x_y_for_north_east_when_asked(tmp_path):
    f = tmp_path / "wp.csv"
    f.write_text("x,y\n0,0\n600,150\n")
    assert read_waypoints(f, xy_north_east=True) == pytest.approx(np.array([[0, 0], [600, 150]]))
    with pytest.raises(InputError, match="'x,y' or 'north,east'"):
        f.write_text("a,b\n0,0\n600,150\n")
        read_waypoints(f, xy_north_east=True)


def test_toml_states_its_frame(tmp_path):
    f = tmp_path / "wp.toml"
    f.write_text('frame = "enu"\npoints = [[0, 0], [150, 600], [-10, 5]]\n')
    assert read_waypoints(f) == pytest.approx(np.array([[0, 0], [600, 150], [5, -10]]))


@pytest.mark.parametrize("name, text, match", [
    ("wp.csv", "x,y\n0,0\n1,1\n", "state the frame|north,east"),
    ("wp.csv", "north,east\n0,0\n", "at least 2"),
    ("wp.csv", "north,east\n0,0\n1,abc\n", "two numbers"),
    ("wp.toml", "points = [[0, 0], [1, 1]]\n", "state the frame"),
    ("wp.toml", "frame = \"ned\"\npoints = [[0, 0], [1, nan]]\n", "finite"),
    ("wp.txt", "0 0\n", ".csv or .toml"),
])
def test_bad_files_are_refused_with_a_reason(tmp_path, name, text, match):
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_waypoints(f)


def test_the_map_is_drawn_north_up_east_right():
    # Rerun's 2D view: x to the right, y downward
    v = to_view(np.array([100.0, 0.0]), np.array([0.0, 50.0]))
    assert v[0] == pytest.approx([0.0, -100.0])  # 100 m north: straight up
    assert v[1] == pytest.approx([50.0, 0.0])  # 50 m east: to the right
