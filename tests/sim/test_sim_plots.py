"""Time-response figures: the panels and curves they promise (data, not pixels)."""

import numpy as np

import gpcdrive.config as cfg
from gpcdrive.report.timeplots import figure_png, plot_comparison

OVER = {"sim.t_end": 0.03, "sim.steps": [[0.005, 41.0]], "gpc.Np": 300}


def test_fig7_panels_and_data():
    r = cfg.load().with_overrides({**OVER, "plant.backlash_deg": 2.52}).simulate()
    fig = r.plot()
    axes = fig.get_axes()
    assert len(axes) == 4  # speed, current, shaft torque, twist (backlash present)
    motor = [ln for ln in axes[0].get_lines() if ln.get_label() == "motor"][0]
    np.testing.assert_array_equal(motor.get_ydata(), r.w_drive)
    np.testing.assert_allclose(axes[3].get_lines()[0].get_ydata(), np.degrees(r.twist))
    assert figure_png(fig)[:4] == b"\x89PNG"
    lin = cfg.load().with_overrides(OVER).simulate()
    assert len(lin.plot().get_axes()) == 3


def test_comparison_overlays_runs():
    c = cfg.load().with_overrides(OVER)
    runs = {"GPC": c.simulate(), "PI": c.with_overrides({"sim.controller": "pi"}).simulate()}
    fig = plot_comparison(runs, t_window=(0.0, 0.02))
    labels = [ln.get_label() for ln in fig.get_axes()[0].get_lines()]
    assert labels == ["reference", "GPC", "PI"]
    assert fig.get_axes()[0].get_lines()[1].get_xdata().max() <= 0.02
