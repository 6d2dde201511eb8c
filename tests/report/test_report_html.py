"""The report as a reader sees it (issue #11 §3): no Python literals in cells, captions that
say what a figure shows, wide tables scrolling in their own box (checked in a real browser),
Fig. 6 branches independent of the grid, coinciding traces found by computation."""

from __future__ import annotations

import os
import re
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.analysis.robustness import load_ratio_sweep
from gpcdrive.report.html import Claim, Section, Table, cell_text, fmt_number, render
from gpcdrive.report.timeplots import coinciding, plot_comparison

IN_CI = os.environ.get("CI", "").lower() == "true"
LITERALS = re.compile(r">(None|nan|inf|-inf|True|False)<|\d\.\d+e-1\d")


def test_cells_never_show_python_literals():
    cells = [None, float("nan"), float("inf"), 2.842e-13, True, False, 0.999021489, 12345.678,
             -3.553e-14, 7.6e-7, 8.0]
    got = [cell_text(c) for c in cells]
    assert got[:6] == ["—", "—", "∞", "0", "yes", "no"]
    assert got[6] == "0.999021"            # six digits near |z| = 1
    assert got[7] == "12346"
    assert got[8] == "0"                   # rounding noise (PI final error in 0.1's report)
    assert got[9] == "7.6e-7" and got[10] == "8"
    page = render("t", "", [], [Section("s", tables=[Table(["settling_time_s"], [cells])])],
                  "", {})
    assert not LITERALS.search(page)
    assert "2 % settling time" in page     # keys get a reader's label


def test_figures_have_captions_not_file_names():
    s = Section("Fig. X", figures={"a.png": b"\x89PNG"}, captions={"a.png": "What a shows."})
    page = render("t", "", [], [s], "", {})
    assert "<figcaption>What a shows." in page
    assert fmt_number(float("-inf")) == "−∞"


def _wide_report() -> str:
    header = [f"a rather long column header number {k}" for k in range(30)]
    claim = Claim("src", "statement " * 30, "reproduced", "evidence " * 40)
    return render("wide", "intro", [claim], [Section("wide", tables=[Table(header, [
        [1.0] * 30, [None] * 30])])], "x = 1\n" * 3, {"v": "1"})


def test_wide_tables_scroll_in_their_own_box_in_a_real_browser(tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        from playwright.sync_api import sync_playwright  # noqa: PLC0415
    except ImportError:
        chromium = None
    if chromium is None:
        if IN_CI:
            pytest.fail("chromium + playwright required under CI=true")
        pytest.skip("chromium or playwright not installed")
    page_file = tmp_path / "report.html"
    page_file.write_text(_wide_report(), "utf-8")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(page_file.as_uri())
            # the page itself never scrolls sideways ...
            doc_w = page.evaluate("document.documentElement.scrollWidth")
            assert doc_w <= 1400
            # ... the wide table does, inside its own box
            boxes = page.evaluate("[...document.querySelectorAll('.scroll')].map("
                                  "d => [d.scrollWidth, d.clientWidth])")
            assert any(sw > cw for sw, cw in boxes), boxes
        finally:
            browser.close()


def test_fig6_branches_agree_between_coarse_and_fine_grids():
    # reproduce uses 21 ratios, analyze 11 (and a grid need not contain ratio 1, where the
    # T-filter's double pole splits): the tracked branches must agree at the common ratios
    c = cfg.load()
    d, p = c.design(), c.plant()
    for coarse in (np.linspace(0.5, 1.5, 11), np.array([0.5, 0.93, 1.07, 1.5])):
        fine = np.union1d(coarse, np.linspace(0.5, 1.5, 21))
        rc = load_ratio_sweep(d, p, coarse, n_freq=32)
        rf = load_ratio_sweep(d, p, fine, n_freq=32)
        idx = np.searchsorted(fine, coarse)
        np.testing.assert_allclose(rc.critical_magnitudes, rf.critical_magnitudes[idx],
                                   rtol=0, atol=1e-12)
    # past the split the second pair follows the larger real pole (independent: the roots)
    k = int(np.argmin(np.abs(rf.values - 1.5)))
    poles = rf.poles[k]
    real = np.sort(np.abs(poles[np.abs(poles.imag) < 1e-9]))
    assert rf.critical_magnitudes[k, 1] in real
    # the two real poles born at the T-filter's double root 0.97 (at ratio 1.5: 0.955 and
    # 0.987; the slow real pole near 0.997 is another branch, present at ratio 1 already)
    born = real[(real > 0.9) & (real < 0.995)]
    assert born.size == 2 and rf.critical_magnitudes[k, 1] == born.max()


def test_coinciding_traces_are_computed_and_stay_visible():
    t = np.linspace(0, 1, 101)

    def run(w):
        return SimpleNamespace(t=t, w_ref=0 * t + 1, w_drive=w, i_sq_ref=w, M_shaft=w)

    runs = {"δ = 0.4": run(np.sin(t)), "δ = 1": run(np.sin(t) + 1e-6), "other": run(np.cos(t))}
    assert coinciding(runs, "w_drive") == [["δ = 0.4", "δ = 1"]]
    fig = plot_comparison(runs)
    styles = [ln.get_linestyle() for ln in fig.axes[0].lines[1:]]
    assert len(set(styles)) == 3            # each run its own line style
    widths = [ln.get_linewidth() for ln in fig.axes[0].lines[1:]]
    assert widths[0] > widths[1] > widths[2]  # the first, widest, shows under the others
    leg = fig.axes[0].get_legend()
    # the legend sits outside the axes (to their right), never over a trace
    assert leg.get_bbox_to_anchor().x0 >= fig.axes[0].get_window_extent().x1 - 1
