"""report.html: one self-contained file with the plots, also as reusable sections."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sttlog.identify import identify
from sttlog.report.identification import (
    report_sections,
    write_failure_report,
    write_report,
)

from .logs import sim, straight_log, with_columns

ROOT = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def flight():
    log = sim(1).flightlog()
    return log, identify(log)


def _images(html: str) -> list[bytes]:
    """The bitmaps inside the figures (point clouds), decoded."""
    return [base64.b64decode(b) for b in re.findall(r'href="data:image/png;base64,([^"]+)"', html)]


def _figures(html: str) -> list[str]:
    """The inline SVG figures of a page."""
    return re.findall(r'<svg class="plot".*?</svg>', html, re.S)


def test_report_is_one_self_contained_file_with_inline_figures(flight, tmp_path):
    log, ident = flight
    path = write_report(ident, log, tmp_path)
    assert path == tmp_path / "report.html"
    html = path.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.I)
    assert "<link" not in html and "<script" not in html
    figures = _figures(html)
    # psi_dot and beta scatter, measured vs predicted, residuals, wind/airspeed, the flight's
    # own wind history, lag scan
    assert len(figures) == 7
    assert all(f.count("<path") >= 3 and "<text" in f for f in figures)
    # the point clouds of the scatters, the residuals and the quasi-steady samples
    images = _images(html)
    assert len(images) >= 4 and all(img.startswith(PNG_MAGIC) for img in images)
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]  # no temp file left


def test_report_states_the_numbers_of_the_identification(flight):
    log, ident = flight
    parts = report_sections(ident, log)
    html = "".join(s.html for s in parts.sections)
    assert f"{ident.a_psi.value:.4g}" in html
    assert f"{ident.a_beta.value:.4g}" in html
    assert f"{ident.a_psi.ci95[0]:.4g}" in html
    assert f"{ident.selection.threshold:.3g} rad/s" in html
    assert ident.delta_max_source in html
    for w in ident.warnings:
        assert w in html
    assert {s.id for s in parts.sections} >= {"summary", "warnings", "coefficients", "fits"}
    assert set(parts.figures) == {
        "psi_dot_scatter", "beta_scatter", "residuals", "psi_dot_time", "wind_airspeed",
        "wind_history", "lag_scan",
    }
    assert ".figrow" in parts.css


def test_report_without_wind_has_no_beta_plot_and_says_why():
    # no wind topic and no ground velocity: no beta, not even from the flight's own wind
    log = with_columns(sim(4).flightlog(), wx=np.nan, wy=np.nan, vx=np.nan, vy=np.nan)
    parts = report_sections(identify(log), log)
    assert "beta_scatter" not in parts.figures
    html = "".join(s.html for s in parts.sections)
    assert "no wind in the log" in html


def test_failure_report_says_why(tmp_path):
    log = straight_log(3000, delta=0.02)
    path = write_failure_report(log, "delta_r is constant (test)", tmp_path)
    html = path.read_text()
    assert "Not identifiable" in html and "delta_r is constant (test)" in html
    assert len(_figures(html)) == 2


def _blue_pixels(png: Path) -> int:
    from PIL import Image

    im = np.asarray(Image.open(png).convert("RGB")).astype(int)
    blue = np.array([0x1F, 0x77, 0xB4])  # the data colour of the plots
    return int((np.abs(im - blue).sum(axis=2) < 60).sum())


@pytest.mark.skipif(
    shutil.which("chromium") is None, reason="Debian's chromium is not installed (apt-get install"
    " -y chromium); the screenshot check needs a headless browser"
)
def test_report_renders_in_headless_chromium_with_the_plots(flight, tmp_path):
    log, ident = flight
    report = write_report(ident, log, tmp_path / "out")
    shot = tmp_path / "shot.png"
    subprocess.run(
        [str(ROOT / "scripts" / "screenshot_report.sh"), str(report), str(shot), "1200,3000"],
        check=True, timeout=120, capture_output=True,
    )
    from PIL import Image

    assert Image.open(shot).size == (1200, 3000)
    # the scatter, time and residual plots paint many data-blue pixels; a page whose
    # images failed to load would have none
    assert _blue_pixels(shot) > 20_000
