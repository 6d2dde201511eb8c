"""python-control interop: right dt, the same closed-loop poles, ZOH cross-check."""

import control
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import gpcdrive as g
from gpcdrive import poly
from gpcdrive.analysis.interop import (
    closed_loop_reference,
    rst_feedback,
    rst_feedforward,
    to_control,
)

TS = 1 / 3000


@pytest.fixture(scope="module")
def design():
    model = g.discretize(g.TwoMassParams.kiel2010(), TS, 1)
    return g.design_gpc(model, g.GPCSettings(N_p=200, T_order=1, tau=0.95), warn_unstable=False)


def _nonzero_match(a, b):
    a, b = a[np.abs(a) > 1e-6], b[np.abs(b) > 1e-6]
    assert a.size == b.size
    r, c = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
    return np.max(np.abs(a[r] - b[c]))


@pytest.mark.parametrize("ratio", [1.0, 0.7, 1.4])
def test_python_control_closed_loop_poles(design, plant, ratio):
    real = g.discretize(plant.with_load_ratio(ratio), TS, 1)
    cl = control.feedback(to_control(real), rst_feedback(design))
    assert cl.dt == TS
    # independent root finder (python-control's own) on its own closed-loop algebra
    assert _nonzero_match(np.asarray(cl.poles()), design.rst.poles(real)) < 1e-7


def test_plant_zoh_matches_discretize(plant):
    Gc = to_control(plant)
    assert Gc.dt == 0  # continuous
    Gd = control.c2d(Gc, TS, "zoh")
    ours = g.discretize(plant, TS, 0).to_control()  # d = 0: z^-1 B/A is the plain ZOH
    num_ours = np.trim_zeros(np.atleast_1d(np.squeeze(ours.num)), "f")
    np.testing.assert_allclose(np.squeeze(Gd.num), num_ours, rtol=1e-9)  # same ZOH, 2 methods
    np.testing.assert_allclose(np.squeeze(Gd.den), np.squeeze(ours.den), rtol=1e-9)


def test_rst_two_dof_controller(design):
    K = to_control(design)
    assert (K.ninputs, K.noutputs, K.dt) == (2, 1, TS)
    r = design.rst
    for f in (1.0, 40.0, 700.0):
        z = np.exp(2j * np.pi * f * TS)
        RD = poly.evaluate(poly.mul(r.R, poly.DELTA), z)
        ff = r.reference_gain * poly.evaluate(r.T, z) / RD
        fb = -poly.evaluate(r.S, z) / RD
        resp = K(z)
        np.testing.assert_allclose(resp[0, 0], ff, rtol=1e-9)
        np.testing.assert_allclose(resp[0, 1], fb, rtol=1e-9)
        np.testing.assert_allclose(rst_feedforward(design)(z), ff, rtol=1e-9)
        np.testing.assert_allclose(rst_feedback(design)(z), -fb, rtol=1e-9)


def test_reference_dc_gain_is_one(design):
    # integral action: S(1) = g T(1) gives unit DC gain of w -> y (to the rounding of P(1),
    # which is small: B(1) S(1) ~ 1e-8)
    assert control.dcgain(closed_loop_reference(design)) == pytest.approx(1.0, abs=1e-6)


def test_bad_object():
    with pytest.raises(g.ParameterError):
        to_control(42)
