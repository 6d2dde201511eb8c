"""Frequency-response estimation: exactness on noise-free data, no bias under feedback."""

import numpy as np
import pytest
from scipy.signal import freqz

from gpcdrive import config
from gpcdrive.ident.excitation import design_excitation
from gpcdrive.ident.experiment import run_experiment
from gpcdrive.ident.frf import detect_period, estimate_frf
from gpcdrive.ident.model import zoh_frf
from gpcdrive.plant.discrete import discretize
from gpcdrive.plant.two_mass import TwoMassParams

UNLIKE_DAMPED = ["plant.J_drive=0.05", "plant.J_load=0.08", "plant.c_T=3000", "plant.d_T=2.0"]


def test_zoh_frf_equals_freqz_of_the_design_model():
    # independent: scipy.signal.freqz of z^-(d+1) B/A from plant.discrete.discretize
    p = TwoMassParams(0.02, 0.3, 5000.0, 0.5, 2.0)
    Ts = 1 / 4000
    f = np.linspace(0.3, 1990.0, 3000)
    for d in (0, 1, 3):
        m = discretize(p, Ts, d)
        _, h = freqz(m.num, m.A, worN=f, fs=1 / Ts)
        assert np.max(np.abs(zoh_frf(p, f, Ts, d * Ts) / h - 1)) < 1e-9


@pytest.mark.parametrize("signal,drive_ov", [("multisine", []), ("prbs", ["control.dead_time=2"])])
def test_frf_of_noise_free_closed_loop_equals_the_exact_model(signal, drive_ov):
    # linear two-mass loop (dead-time actuator, no friction, no noise) under the slow PI:
    # the instrument estimate of the periodic steady state must equal freqz of the exact
    # discretised plant (the simulator integrates with RK4, so up to its truncation error)
    # (the slow PI's double pole at -2 pi 1 Hz decays as t e^(-w t): periods 4..6 are used)
    c = config.load(overrides=UNLIKE_DAMPED + drive_ov + [f"excite.signal={signal}",
                                                          "excite.periods=7"])
    ex = design_excitation(c)
    d = run_experiment(c, ex)
    assert detect_period(d.r_A) == ex.period_samples
    est = estimate_frf(d.r_A, d.i_sq_ref_A, d.w_M_rad_s, d.fs, period=ex.period_samples,
                       periods=[4, 5, 6])
    m = discretize(c.plant(), c.Ts, c["control"]["dead_time"])
    _, h = freqz(m.num, m.A, worN=est.f_hz, fs=d.fs)
    sel = est.f_hz < 500
    assert sel.sum() > 200
    assert np.max(np.abs(est.G[sel] / h[sel] - 1)) < 1e-4
    assert np.min(est.coherence[sel]) > 0.9999


def test_instrument_estimate_is_unbiased_where_the_naive_one_is_not():
    # closed loop with speed noise fed back by a 5 Hz PI: i carries -S C n, correlated with the
    # noise n in w, so S_iw/S_ii is biased (towards -1/C) where |G| is small; S_rw/S_ri is not.
    # Mean complex relative error over 100..250 Hz against freqz of the exact model.
    c = config.load(overrides=["plant.J_drive=0.05", "plant.J_load=0.08", "plant.c_T=3000",
                               "plant.d_T=0.3", "sim.noise_std_rad_s=0.3",
                               "excite.speed_loop_bandwidth_hz=5"])
    ex = design_excitation(c)
    d = run_experiment(c, ex)
    est = estimate_frf(d.r_A, d.i_sq_ref_A, d.w_M_rad_s, d.fs, period=ex.period_samples)
    m = discretize(c.plant(), c.Ts, 1)
    _, h = freqz(m.num, m.A, worN=est.f_hz, fs=d.fs)
    band = (est.f_hz >= 100) & (est.f_hz <= 250)
    iv = abs(np.mean(est.G[band] / h[band] - 1))
    naive = abs(np.mean(est.G_naive[band] / h[band] - 1))
    assert iv < 0.04
    assert naive > 0.08 and naive > 4 * iv


def test_welch_path_on_a_non_periodic_excitation():
    # random (non-periodic) r on a noise-free linear loop: Welch estimate close to exact
    c = config.load(overrides=UNLIKE_DAMPED)
    n = 30000
    r = np.random.default_rng(3).normal(scale=1.5, size=n)
    d = run_experiment(c, r)
    assert detect_period(d.r_A) is None
    est = estimate_frf(d.r_A, d.i_sq_ref_A, d.w_M_rad_s, d.fs, nperseg=2048)
    m = discretize(c.plant(), c.Ts, 1)
    _, h = freqz(m.num, m.A, worN=est.f_hz, fs=d.fs)
    sel = (est.f_hz > 5) & (est.f_hz < 300)
    # Hann-window leakage bias only: small, not exact
    assert np.median(np.abs(est.G[sel] / h[sel] - 1)) < 0.02


def test_zoh_frf_critically_damped_falls_back_to_the_matrix_exponential():
    # a double root of J_drive J_load s^2 + d_T J s + c_T J (d_T = 2 sqrt(Jd Jl c_T / J)):
    # partial fractions break down, the fallback must still equal freqz
    Jd, Jl, c = 0.05, 0.08, 3000.0
    p = TwoMassParams(Jd, Jl, c, 2 * np.sqrt(Jd * Jl * c / (Jd + Jl)), 1.71)
    Ts = 1 / 3000
    f = np.linspace(0.5, 1400.0, 500)
    m = discretize(p, Ts, 1)
    _, h = freqz(m.num, m.A, worN=f, fs=1 / Ts)
    assert np.max(np.abs(zoh_frf(p, f, Ts, Ts) / h - 1)) < 1e-6
