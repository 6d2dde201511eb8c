"""Excitation signals: spectra, m-sequence properties, amplitude prediction vs simulation."""

import numpy as np
import pytest

from gpcdrive import config
from gpcdrive.ident.excitation import design_excitation, multisine, prbs
from gpcdrive.ident.experiment import run_experiment


def test_multisine_flat_spectrum_exactly_on_the_band():
    fs, n = 3000.0, 3000
    r, lines = multisine(n, fs, 2.0, 150.0)
    A = np.abs(np.fft.rfft(r))
    # identity: equal amplitude on every line of the band, nothing elsewhere
    assert lines[0] == 2 and lines[-1] == 150
    assert np.ptp(A[lines]) / A[lines].mean() < 1e-12
    off = np.setdiff1d(np.arange(A.size), lines)
    assert A[off].max() < 1e-12 * A[lines].mean()
    assert np.max(np.abs(r)) == pytest.approx(1.0)
    # Schroeder phases: crest factor near sqrt(2), far below the zero-phase sum's sqrt(2 K)
    crest = 1.0 / np.sqrt(np.mean(r**2))
    zero_phase = np.sum(np.cos(2 * np.pi * np.outer(np.arange(n), lines) / n), axis=1)
    crest0 = np.max(np.abs(zero_phase)) / np.sqrt(np.mean(zero_phase**2))
    assert crest < 2.0 < 10.0 < crest0


@pytest.mark.parametrize("order", [3, 5, 7, 9, 11])
def test_prbs_is_a_maximum_length_sequence(order):
    s = prbs(order)
    N = 2**order - 1
    assert s.size == N and s.sum() == 1  # balance property of an m-sequence
    # two-valued periodic autocorrelation: N at lag 0, -1 at every other lag (brute force
    # circular correlation via the FFT)
    ac = np.real(np.fft.ifft(np.abs(np.fft.fft(s)) ** 2))
    assert ac[0] == pytest.approx(N)
    assert np.allclose(ac[1:], -1.0, atol=1e-9)


def test_prbs_clock_divider_holds_bits():
    s = prbs(4, 3)
    assert s.size == 45 and np.all(s.reshape(15, 3) == s.reshape(15, 3)[:, :1])


@pytest.mark.parametrize("signal", ["multisine", "prbs"])
def test_predicted_peaks_match_the_simulated_linear_loop(signal):
    # linear loop (dead-time actuator, no friction/noise): the periodic steady state predicted
    # line by line (S r, G S r) must equal the simulated one after the transient period
    c = config.load(overrides=[f"excite.signal={signal}", "excite.periods=3",
                               "plant.d_T=2.0"])  # damped: transient gone within a period
    ex = design_excitation(c)
    p = ex.predicted
    assert p["i_sq_peak_A"] <= 0.8 * 8.0 + 1e-9  # excite.current_margin x control.i_max
    assert p["speed_deviation_rad_s"] <= 8.0 + 1e-9
    d = run_experiment(c, ex)
    P = ex.period_samples
    i_peak = np.max(np.abs(d.i_sq_ref_A[P:]))
    w_dev = np.max(np.abs(d.w_M_rad_s[P:] - c["sim"]["w0"]))
    assert i_peak == pytest.approx(p["i_sq_peak_A"], rel=0.01)
    assert w_dev == pytest.approx(p["speed_deviation_rad_s"], rel=0.01)


def test_amplitude_override_and_speed_limit():
    c = config.load(overrides=["excite.amplitude_A=1.5"])
    ex = design_excitation(c)
    assert ex.amplitude_A == 1.5 and np.max(np.abs(ex.r)) == pytest.approx(1.5)
    tight = design_excitation(config.load(overrides=["excite.speed_band_rad_s=0.5"]))
    assert tight.predicted["limited_by"] == "speed"
    assert tight.predicted["speed_deviation_rad_s"] == pytest.approx(0.5)
