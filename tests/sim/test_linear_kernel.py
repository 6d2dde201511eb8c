"""The compiled linear verdict (``sim.linear_kernel``) is the numpy figure, bit for bit.

Reference: the design module's own ``RST.max_pole_magnitude(model)`` on the numpy ZOH model
(``plant.discrete.discretize`` / ``discretize_with_current_lag``), compared by ``repr`` on
drawn plants (J_load ×0.5-2, c_T ×0.5-1.5, d_T ×0-3, dead time 0-3), with the dead-time and
the first-order current-lag models, for the GPC design of the default config and the PI
baseline. An independent cross-check builds P with ``numpy.polynomial`` and takes its roots
with ``polyroots``. The invalid-plant errors must be the numpy path's messages.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.polynomial import polynomial as npp

import gpcdrive.config as cfg
from gpcdrive import poly
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import discretize, discretize_with_current_lag
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim import linear
from gpcdrive.sim.linear import _kernel, controller_rst, linear_max_pole_magnitude


@pytest.fixture(scope="module")
def setup():
    c = cfg.load()
    gpc = c.design(warn_unstable=False)
    pi = cfg.load(overrides=["sim.controller='pi'"]).pi_controller()
    return c, gpc, pi


def _draws(p0: TwoMassParams, n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        p = TwoMassParams(p0.J_drive, p0.J_load * rng.uniform(0.5, 2.0),
                          p0.c_T * rng.uniform(0.5, 1.5), p0.d_T * rng.uniform(0.0, 3.0),
                          p0.k_T)
        yield p, int(rng.integers(0, 4)), float(rng.uniform(150.0, 3000.0))


def _polys(rst):
    return np.convolve(np.convolve([1.0], poly.as_poly(rst.R)), poly.DELTA), poly.as_poly(rst.S)


def test_compiled_figure_is_the_numpy_figure_bit_for_bit(setup):
    c, gpc, pi = setup
    sc0 = c.scenario()
    mk = _kernel()
    n = sides = 0
    for p, d, bw_hz in _draws(c.plant(), 200, 15):
        tau = 1.0 / (2.0 * math.pi * bw_hz)
        for mode, model, tau_s in (("deadtime", discretize(p, c.Ts, d), 0.0),
                                   ("first_order",
                                    discretize_with_current_lag(p, c.Ts, d, tau), tau)):
            sc = replace(sc0, dead_time=d, current_loop=mode, current_bandwidth_hz=bw_hz)
            for ctl in (gpc, pi):
                rst = controller_rst(ctl, model)
                ref = rst.max_pole_magnitude(model)
                status, mag = mk.max_pole_magnitude(p.J_drive, p.J_load, p.c_T, p.d_T, p.k_T,
                                                    c.Ts, d, tau_s, *_polys(rst), mk.ABS_MODE)
                assert status == mk.OK
                assert repr(mag) == repr(ref), (p, d, mode)
                assert (mag < 1.0) == (ref < 1.0)
                # through the public entry point (the compiled path once the controller is known)
                assert repr(linear_max_pole_magnitude(p, ctl, sc)) == repr(ref)
                n += 1
                sides += ref < 1.0
    assert n == 800
    assert 0 < sides < n  # both sides of the verdict occur among the draws
    # the public path used the kernel: both controllers' polynomials are remembered
    assert linear._loop_polys[id(gpc)][0] is gpc and linear._loop_polys[id(pi)][0] is pi


def test_the_model_is_the_numpy_model(setup):
    # A and B of the ZOH models equal plant.discrete's arrays, also where expm scales and
    # squares (a fast current lag: |M|·Ts up to 330 > theta_13 = 5.37)
    c, _, _ = setup
    mk = _kernel()
    for p, _, _ in _draws(c.plant(), 20, 3):
        for tau in (0.0, 1e-4, 1e-5, 1e-6):
            m = discretize(p, c.Ts, 1) if tau == 0.0 else \
                discretize_with_current_lag(p, c.Ts, 1, tau)
            status, A, B = mk.model_AB(p.J_drive, p.J_load, p.c_T, p.d_T, p.k_T, c.Ts, tau,
                                           mk.ABS_MODE)
            assert status == mk.OK
            assert A.tobytes() == m.A.tobytes() and B.tobytes() == m.B.tobytes()


def test_independent_cross_check_with_numpy_polynomial(setup):
    # P = RΔ·A + z^-(d+1)·B·S by numpy.polynomial, roots by polyroots (in ascending powers
    # of z: z^n P(z^-1) has the coefficients of P reversed). Tolerance 1e-7, not 1e-9: the
    # loops have clustered poles near z = 1 (the integrator and the slow closed-loop pole),
    # whose roots move by ~sqrt(eps) ≈ 1e-8 under rounding-level changes of P — measured up
    # to 7.5e-9 between the two eigenvalue problems; a wrong P would be off by far more.
    c, gpc, pi = setup
    mk = _kernel()
    for p, d, _ in _draws(c.plant(), 25, 7):
        model = discretize(p, c.Ts, d)
        for ctl in (gpc, pi):
            rst = controller_rst(ctl, model)
            P = npp.polyadd(npp.polymul(npp.polymul(rst.R, [1.0, -1.0]), model.A),
                            npp.polymul(np.concatenate([np.zeros(d + 1), model.B]), rst.S))
            P = np.trim_zeros(P, "b")
            ref = float(np.max(np.abs(npp.polyroots(P[::-1]))))
            _, mag = mk.max_pole_magnitude(p.J_drive, p.J_load, p.c_T, p.d_T, p.k_T, c.Ts, d,
                                           0.0, *_polys(rst), mk.ABS_MODE)
            assert mag == pytest.approx(ref, rel=1e-7, abs=0.0)
            assert (mag < 1.0) == (ref < 1.0)


@pytest.mark.parametrize("bad", [{"c_T": 1e19}, {"k_T": 1e-110}])
def test_invalid_plants_raise_the_numpy_path_errors(setup, bad):
    # a too stiff shaft (|s|·Ts ≈ 2e8 > 1e4) and a gain per sample below 1e-100
    c, gpc, _ = setup
    sc = c.scenario()
    linear_max_pole_magnitude(c.plant(), gpc, sc)  # the controller is known: kernel path
    p = c.plant().replace(**bad)
    with pytest.raises(ParameterError) as expected:
        discretize(p, c.Ts, int(sc.dead_time))
    with pytest.raises(ParameterError) as got:
        linear_max_pole_magnitude(p, gpc, sc)
    assert str(got.value) == str(expected.value)
    status, _ = _kernel().max_pole_magnitude(p.J_drive, p.J_load, p.c_T, p.d_T, p.k_T, c.Ts,
                                              1, 0.0, *_polys(gpc.rst),
                                              _kernel().ABS_MODE)
    assert status == _kernel().BAD_PLANT


def test_bad_dead_time_raises_the_numpy_path_error(setup):
    c, gpc, _ = setup
    sc = c.scenario()
    linear_max_pole_magnitude(c.plant(), gpc, sc)
    p = c.plant().with_load_ratio(0.9)
    bad = replace(sc, dead_time=0)
    object.__setattr__(bad, "dead_time", 1001)  # past the Scenario check: the model's check
    with pytest.raises(ParameterError) as expected:
        discretize(p, c.Ts, 1001)
    with pytest.raises(ParameterError) as got:
        linear_max_pole_magnitude(p, gpc, bad)
    assert str(got.value) == str(expected.value)


def test_the_abs_formula_is_numpys():
    # |z| of the roots as numpy computes it for contiguous complex arrays (its SIMD loop, not
    # C hypot): the probed formula reproduces np.abs on values it was not probed on
    mk = _kernel()
    rng = np.random.default_rng(99)
    z = rng.standard_normal(1000) * 3.0 + 1j * rng.standard_normal(1000) * 1e-3
    out = np.empty(z.size)
    mk._cabs_all(z.real.copy(), z.imag.copy(), mk.ABS_MODE, out)
    assert out.tobytes() == np.abs(z).tobytes()


def test_long_polynomials_filtered_pi_and_long_dead_times(setup):
    # beyond the drawn loops: a filtered PI (low-pass + notch: R_f and S longer), dead times
    # up to 40 samples, another sampling rate, and an RST whose R·Δ and S have more than 11
    # coefficients (np.convolve's BLAS branch instead of small_correlate)
    c, gpc, _ = setup
    mk = _kernel()
    fpi = cfg.load(overrides=["sim.controller='pi'", "pi.lowpass_hz=300.0", "pi.notch_hz=40.3",
                              "pi.notch_width=0.4", "pi.notch_depth=0.1"]).pi_controller()
    fast = cfg.load(overrides=["control.fs=8000.0"])
    rng = np.random.default_rng(5)
    long_rst = replace(gpc.rst, R=np.concatenate([gpc.rst.R, rng.normal(0, 1e-3, 10)]),
                       S=np.concatenate([gpc.rst.S, rng.normal(0, 1e-2, 10)]))
    n = 0
    for base, ctls in ((c, (fpi, long_rst)), (fast, (fast.design(warn_unstable=False),))):
        for p, _, _ in _draws(base.plant(), 10, 11):
            for d in (0, 7, 40):
                for tau in (0.0, 3e-4):
                    model = discretize(p, base.Ts, d) if tau == 0.0 else \
                        discretize_with_current_lag(p, base.Ts, d, tau)
                    for ctl in ctls:
                        rst = controller_rst(ctl, model)
                        status, mag = mk.max_pole_magnitude(
                            p.J_drive, p.J_load, p.c_T, p.d_T, p.k_T, base.Ts, d, tau,
                            *_polys(rst), mk.ABS_MODE)
                        assert status == mk.OK
                        assert repr(mag) == repr(rst.max_pole_magnitude(model)), (d, tau)
                        n += 1
    assert n == 180
