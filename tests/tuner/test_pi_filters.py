"""Issue 14: the filtered PI — its numba law, its RST form and its closed loop agree.

Independent references: the difference equation of :func:`pi_polynomials` run by
``scipy.signal.lfilter``; a hand-written unfiltered PI law in plain Python; ``scipy.signal.
freqz`` for the filters' gains; and a closed-loop difference equation built from the RST form
and the ZOH model (``R ΔA y = z^-(d+1) B (...)``) against the RK4 simulation kernel.
"""

import math

import numpy as np
import pytest
from scipy.signal import freqz, lfilter

import gpcdrive.config as cfg
from gpcdrive import poly
from gpcdrive.control.pi import (
    PI_NBASE,
    PIController,
    PIFilters,
    pi_feedback_rst,
    pi_pack,
    pi_polynomials,
    pi_rst,
)
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import discretize

TS = 1 / 3000
ALL = PIFilters(lowpass_hz=300.0, notch_hz=40.3, notch_width=0.4, notch_depth=0.1,
                prefilter_hz=15.0)


def test_unfiltered_law_unchanged_and_bit_identical_to_hand_written_law():
    # without filters the coefficient array keeps its two entries (the kernel runs the old
    # code path) and the output equals the backward-Euler PI written out in plain Python
    kp, ki = 11.9, 374.6
    assert pi_pack(kp, ki, TS).size == PI_NBASE
    assert pi_pack(kp, ki, TS, PIFilters()).size == PI_NBASE
    c = PIController(kp, ki, TS, u_max=1e9, y0=40.0, u0=0.3)
    rng = np.random.default_rng(3)
    y = 40.0 + rng.normal(size=300)
    w = 40.0 + rng.normal(size=300)
    integ = 0.3
    for k in range(300):
        e = w[k] - y[k]
        u_ref = kp * e + integ + ki * TS * e
        integ = u_ref - kp * e
        assert c.step(y[k], w[k]) == u_ref  # same operations, same order: exactly equal


def test_filtered_law_equals_its_difference_equation():
    # R_f D_r Δu = S_pi R_f N_r w - S_pi N_f D_r y (pi_polynomials), run by lfilter from rest
    kp, ki = 0.6, 12.0
    c = PIController(kp, ki, TS, u_max=1e9, y0=0.0, filters=ALL)
    rng = np.random.default_rng(1)
    y, w = rng.normal(size=500), rng.normal(size=500)
    u = np.array([c.step(y[k], w[k]) for k in range(500)])
    pp = pi_polynomials(kp, ki, TS, ALL)
    den = poly.mul(pp["R_f"], pp["D_r"], [1.0, -1.0])
    ref = (lfilter(poly.mul(pp["S_pi"], pp["R_f"], pp["N_r"]), den, w)
           - lfilter(poly.mul(pp["S_pi"], pp["N_f"], pp["D_r"]), den, y))
    np.testing.assert_allclose(u, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))


def test_filter_gains():
    lp, notch, pre = ALL.biquads(TS)
    for q in (lp, notch, pre):  # every filter has unit DC gain (so steady states carry over)
        assert math.isclose(sum(q[:3]) / (1 + q[3] + q[4]), 1.0, rel_tol=1e-12)
    _, h = freqz(notch[:3], [1, notch[3], notch[4]], worN=[40.3, 1499.999], fs=3000)
    assert abs(abs(h[0]) - 0.1) < 1e-9  # pre-warped Tustin: exactly the depth at the centre
    assert abs(abs(h[1]) - 1.0) < 1e-6  # and unit gain at Nyquist
    a = math.exp(-2 * math.pi * 300 * TS)
    _, h = freqz(lp[:3], [1, lp[3], lp[4]], worN=[300.0], fs=3000)
    wT = 2 * math.pi * 300 * TS  # matched pole: |H| = (1-a)/|1 - a e^{-jwT}|
    assert math.isclose(abs(h[0]), (1 - a) / abs(1 - a * np.exp(-1j * wT)), rel_tol=1e-12)


def test_bad_filter_values():
    with pytest.raises(ParameterError, match="pi.notch_depth"):
        PIFilters(notch_hz=40.0, notch_depth=1.0)
    with pytest.raises(ParameterError, match="pi.lowpass_hz"):
        PIFilters(lowpass_hz=2000.0).biquads(TS)


def test_rst_form_without_filters_is_the_unity_feedback_pi():
    m = discretize(cfg.load().plant(), TS, 1)
    a, b = pi_feedback_rst(11.9, 374.6, m), pi_rst(11.9, 374.6, m)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.S, b.S)
    np.testing.assert_allclose(a.poles(), b.poles())


def test_closed_loop_simulation_matches_rst_form_sample_by_sample():
    # the RK4 kernel with the filtered PI (linear plant: no backlash, friction, noise or
    # encoder; a small step that never reaches the current limit) against the closed loop
    # written from the RST form: R Δu = S_pi R_f N_r/D_r w - S y and A y = z^-(d+1) B u
    c = cfg.load().with_overrides({
        "sim.controller": "pi", "pi.tuning": "explicit", "pi.kp": 0.6, "pi.ki": 12.0,
        "pi.lowpass_hz": 300.0, "pi.notch_hz": 40.3, "pi.notch_width": 0.4,
        "pi.notch_depth": 0.1, "pi.prefilter_hz": 15.0, "plant.backlash_deg": 0.0,
        "sim.steps": [[0.01, 40.5]], "sim.t_end": 0.3, "sim.substeps": 40})
    res = c.simulate()
    assert np.max(np.abs(res.i_sq_ref)) < 0.5 * c["control"]["i_max"]  # never saturated
    m = c.model()
    pp = pi_polynomials(0.6, 12.0, c.Ts, c.controller().filters)
    rst = pi_feedback_rst(0.6, 12.0, m, c.controller().filters)
    n = res.n
    w = np.asarray(res.w_ref) - 40.0  # deviations from the steady start at 40 rad/s
    # controller: D_r R Δ u = S_pi R_f N_r w - D_r S y ; plant: A y = z^-(d+1) B u
    Ru = poly.mul(pp["D_r"], rst.R, [1.0, -1.0])
    Tw = poly.mul(pp["S_pi"], pp["R_f"], pp["N_r"])
    Sy = poly.mul(pp["D_r"], rst.S)
    A, N = m.A, m.num
    y, u = np.zeros(n), np.zeros(n)
    for k in range(n):
        y[k] = (sum(N[i] * u[k - i] for i in range(1, N.size) if k - i >= 0)
                - sum(A[i] * y[k - i] for i in range(1, A.size) if k - i >= 0)) / A[0]
        acc = sum(Tw[i] * w[k - i] for i in range(Tw.size) if k - i >= 0)
        acc -= sum(Sy[i] * y[k - i] for i in range(Sy.size) if k - i >= 0)
        acc -= sum(Ru[i] * u[k - i] for i in range(1, Ru.size) if k - i >= 0)
        u[k] = acc / Ru[0]
    dy = np.asarray(res.w_drive) - 40.0
    # RK4 (40 sub-steps) vs the exact ZOH model: measured 3.6e-10 rad/s and 2.2e-10 A
    assert np.max(np.abs(dy)) > 0.4  # the step did happen
    assert np.max(np.abs(dy - y)) < 1e-8
    assert np.max(np.abs(np.asarray(res.i_sq_ref) - res.i_sq_ref[0] - u)) < 1e-8
