"""The leg summary (sttlog.analysis.summary): computed once, shown the same everywhere."""

from __future__ import annotations

import math

import pytest

from pipelines.fleet_row import row_from_analysis
from sttlog.analysis.summary import LegSummary, summarize_legs
from sttlog.report.analysis import legs_summary_text

from .small import small_analysis


@pytest.fixture(scope="module")
def analysis():
    return small_analysis()


def test_the_summary_equals_the_hand_computation(analysis):
    # see the table in small.py: lost 31-30, 43-40, none, 27.5-25
    assert analysis.leg_summary == LegSummary(
        n_legs=4, n_rigorous=4, n_rigorous_converged=3, time_lost_s=(1.0, 3.0, 2.5),
        time_lost_total_s=6.5, time_lost_median_s=2.5)


def test_an_even_count_takes_the_mean_of_the_middle_two_and_no_leg_gives_none(analysis):
    two = summarize_legs([analysis.results[0], analysis.results[3]])  # lost 1.0 and 2.5
    assert (two.time_lost_total_s, two.time_lost_median_s) == (3.5, 1.75)
    none = summarize_legs([analysis.results[2]])  # the leg without an optimal path
    assert none == LegSummary(1, 1, 0, (), None, None)
    assert summarize_legs([]) == LegSummary(0, 0, 0, (), None, None)


def test_the_fleet_row_reads_the_summary(analysis):
    row = row_from_analysis("small", "/logs/small.mcap", "0" * 64, analysis, 1.0)
    assert (row.n_legs, row.rigorous_converged) == (4, 3)
    assert row.time_lost_legs_s == (1.0, 3.0, 2.5)
    assert row.time_lost_total_s == 6.5 and row.time_lost_median_s == 2.5


def test_the_report_page_states_the_summary(analysis):
    text = legs_summary_text(analysis)
    assert text.startswith("4 legs between waypoint passages")
    assert "Rigorous solver converged on 3 of 4 legs." in text
    assert "Time lost: total 6.50 s, median 2.50 s per leg." in text


def test_the_analysis_is_frozen_and_so_is_its_summary(analysis):
    with pytest.raises(AttributeError):
        analysis.leg_summary = None
    with pytest.raises(AttributeError):
        analysis.leg_summary.n_legs = 5
    assert math.isnan(analysis.results[2].time_lost_s)
