"""Analysis figures: each returns a Figure with the expected content; public API documented."""

import inspect

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Annotation

import gpcdrive as g
from gpcdrive import config as cfg
from gpcdrive.analysis import interop, robustness, sensitivity
from gpcdrive.analysis.robustness import load_ratio_sweep
from gpcdrive.analysis.sensitivity import sensitivities
from gpcdrive.report import analysis_plots as ap
from gpcdrive.studies import tuning
from gpcdrive.studies.tuning import tuning_responses, tuning_sweep


@pytest.fixture(scope="module")
def design():
    return g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
                        g.GPCSettings(N_p=150), warn_unstable=False)


def test_sensitivity_overlay(design):
    res = {f"n = {n}": sensitivities(design.rst, n_freq=100) for n in (0, 1)}
    fig = ap.plot_sensitivities(res)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert all(len(ax.lines) == 2 for ax in fig.axes)
    # the plotted data are the magnitudes in dB
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(),
                               res["n = 0"].magnitude_db("S_un"))
    assert ap.figure_png(fig)[:4] == b"\x89PNG"


def test_pole_map_and_critical(design, plant):
    rob = load_ratio_sweep(design, plant, np.linspace(0.5, 1.5, 5), n_freq=64)
    fig = ap.plot_pole_map(rob)
    assert len(fig.axes) == 2
    arrows = [a for a in fig.axes[1].get_children() if isinstance(a, Annotation)]
    moving = int(np.sum(np.abs(np.diff(rob.poles, axis=0)) > 0))
    assert len(arrows) == moving  # one arrow per step of every moving branch
    fig2 = ap.plot_critical_magnitudes(rob)
    assert len(fig2.axes) == len(rob.critical)
    np.testing.assert_allclose(fig2.axes[0].lines[0].get_ydata(), rob.critical_magnitudes[:, 0])


def test_tuning_plots():
    c = cfg.load(overrides=["gpc.Np=150", "sim.t_end=0.03", "sim.steps=[[0.005, 45.0]]"])
    tab = tuning_sweep(c, "delta", [0.4, 1.0], simulate=True, robustness=False)
    fig = ap.plot_tuning_table(tab)
    assert isinstance(fig, Figure)
    runs = tuning_responses(c, "delta", [0.4, 1.0])
    fig2 = ap.plot_step_responses({f"δ = {v}": r for v, r in runs.items()})
    assert len(fig2.axes) == 3 and len(fig2.axes[0].lines) == 3  # reference + 2 runs


@pytest.mark.parametrize("mod", [sensitivity, robustness, tuning, interop, ap])
def test_public_functions_are_documented(mod):
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{mod.__name__}.{name} has no docstring"
