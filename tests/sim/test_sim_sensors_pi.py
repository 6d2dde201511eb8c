"""Sensor models and the PI baseline against independent references."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

import gpcdrive.config as cfg
from gpcdrive.control.pi import PIController, loop_delay_s, pi_rst, tune_pi
from gpcdrive.sim import sensors as sn

# ---- random numbers ---------------------------------------------------------------------------


def test_splitmix64_reference_values():
    # splitmix64.c (Vigna, prng.di.unimi.it) with state 0: first output 0xe220a8397b1dcdaf;
    # the rest from the same recurrence written with Python integers (independent of numba)
    rng = sn.new_rng(0)
    assert int(sn.rng_next(rng)) == 0xE220A8397B1DCDAF
    st, mask = 0, 2**64 - 1
    rng = sn.new_rng(12345)
    st = 12345
    for _ in range(5):
        st = (st + 0x9E3779B97F4A7C15) & mask
        z = ((st ^ (st >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        assert int(sn.rng_next(rng)) == z ^ (z >> 31)


def test_normal_moments_and_reproducibility():
    n = 200_000
    rng = sn.new_rng(7)
    x = np.array([sn.rng_normal(rng) for _ in range(n)])
    # standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032; 5 sigma bounds
    assert abs(x.mean()) < 5 / math.sqrt(n)
    assert abs(x.var() - 1) < 5 * math.sqrt(2 / n)
    assert abs(np.mean(x**4) - 3) < 0.05  # kurtosis of a normal: 3 (se ~ sqrt(96/n) = 0.022)
    rng2 = sn.new_rng(7)
    assert [sn.rng_normal(rng2) for _ in range(3)] == list(x[:3])


def test_noise_run_is_reproducible_and_seed_dependent():
    base = {"sim.t_end": 0.05, "sim.steps": [[0.01, 41.0]], "sim.noise_std_rad_s": 0.05,
            "gpc.Np": 300}
    c = cfg.load().with_overrides(base)
    a, b = c.simulate(), c.simulate()
    np.testing.assert_array_equal(a.w_meas, b.w_meas)
    other = c.with_overrides({"sim.seed": 1}).simulate()
    assert not np.array_equal(a.w_meas, other.w_meas)
    n = a.w_meas - a.w_drive
    assert 0.04 < n.std() < 0.06  # 151 samples of N(0, 0.05): se of std ~ 0.003


# ---- encoder ----------------------------------------------------------------------------------


def test_encoder_speed_is_quantised_position_difference():
    lines, Ts, w = 1024, 1 / 3000, 37.3
    sp = sn.pack_sensor(lines, 0.0, Ts)
    ss = np.zeros(sn.SENSOR_STATE_SIZE)
    rng = sn.new_rng(0)
    sn.sensor_init(sp, ss, 0.0, w)
    res = 2 * math.pi / lines
    meas = []
    for k in range(3000):
        meas.append(sn.measure_speed(sp, ss, rng, w, w * k * Ts))
    meas = np.array(meas)
    q = res / Ts  # speed quantum: one count per period
    np.testing.assert_allclose(meas / q, np.round(meas / q), atol=1e-9)  # multiples of q
    assert np.max(np.abs(meas - w)) < q  # never off by a whole count
    # telescoping sum: the mean over N periods is (count_N - count_0) res / (N Ts)
    assert abs(meas.mean() - w) <= q / meas.size + 1e-12


def test_ideal_sensor_returns_speed():
    sp = sn.pack_sensor(0, 0.0, 1e-3)
    ss = np.zeros(sn.SENSOR_STATE_SIZE)
    assert sn.measure_speed(sp, ss, sn.new_rng(0), 12.5, 99.0) == 12.5


# ---- PI -------------------------------------------------------------------------------------


def test_pi_unsaturated_equals_its_difference_equation(rng):
    kp, ki, Ts = 3.0, 40.0, 1 / 3000
    ctl = PIController(kp, ki, Ts, u_max=1e9, y0=0.0)
    y = rng.normal(0, 1, 500)
    w = np.zeros(500)
    u = np.array([ctl.step(a, b) for a, b in zip(y, w, strict=True)])
    # Δu = (kp + ki Ts) e(k) - kp e(k-1), e = w - y, from rest: u = S(z)/Δ e
    e = w - y
    ref = lfilter([kp + ki * Ts, -kp], [1.0, -1.0], e)
    np.testing.assert_allclose(u, ref, rtol=1e-12, atol=1e-9)
    # and the RST form gives the same law: S of pi_rst
    m = cfg.load().model()
    np.testing.assert_allclose(pi_rst(kp, ki, m).S, [kp + ki * Ts, -kp])


def test_pi_anti_windup_by_realised_output():
    kp, ki, Ts = 0.1, 500.0, 1e-3
    ctl = PIController(kp, ki, Ts, u_max=1.0)
    for _ in range(200):  # long saturation with a large error
        u = ctl.step(0.0, 5.0)
        assert u == 1.0
        assert ctl.integrator == pytest.approx(1.0 - kp * 5.0)  # I = u_real - kp e
    # the error reverses: the output leaves the limit at once; a plain integrator would hold
    # I = 200 ki Ts 5 = 500 A and stay saturated for ~2500 periods
    u = ctl.step(0.2, 0.0)
    assert u == pytest.approx(1.0 - kp * 5.0 + (kp + ki * Ts) * (-0.2))
    assert -1.0 < u < 1.0


def test_symmetric_optimum_crossover_and_phase_margin():
    """SO: |L(j/(a Ts))| = 1 and PM = atan(a) - atan(1/a) for L = PI k_T/(J s) 1/(1+s Ts)."""
    p = cfg.load().plant()
    T_sig = 1e-3
    for a in (2.0, 3.0, 5.0):
        kp, ki = tune_pi(p, "symmetric_optimum", T_sig, a=a)
        wc = 1 / (a * T_sig)
        s = 1j * wc
        L = (kp + ki / s) * p.k_T / (p.J_total * s) / (1 + s * T_sig)
        assert abs(L) == pytest.approx(1.0, rel=1e-12)
        pm = math.degrees(math.pi + np.angle(L))
        assert pm == pytest.approx(math.degrees(math.atan(a) - math.atan(1 / a)), rel=1e-9)


def test_bandwidth_tuning_places_double_pole():
    p = cfg.load().plant()
    kp, ki = tune_pi(p, "bandwidth", 1e-3, bandwidth_hz=7.0)
    # rigid body: J s^2 + k_T kp s + k_T ki = J (s + wb)^2
    roots = np.roots([p.J_total, p.k_T * kp, p.k_T * ki])
    np.testing.assert_allclose(roots, -2 * math.pi * 7.0, rtol=1e-6)


def test_loop_delay():
    assert loop_delay_s(1e-3, 1) == pytest.approx(1.5e-3)
    assert loop_delay_s(1e-3, 0, 1 / (2 * math.pi)) == pytest.approx(1.0005)


@pytest.mark.parametrize("tuning,stable", [("symmetric_optimum", False), ("bandwidth", True)])
def test_pi_poles_predict_the_simulation(tuning, stable):
    """Classic SO (a = 2) on the rigid-body model destabilises the 40 Hz resonance; the
    discrete closed-loop poles (pi_rst) say so, and the linear simulation agrees."""
    c = cfg.load().with_overrides({"sim.controller": "pi", "pi.tuning": tuning,
                                   "sim.t_end": 0.3, "sim.steps": [[0.01, 40.1]],
                                   "control.i_max": 1e6})
    kp, ki = c.pi_gains()
    assert pi_rst(kp, ki, c.model()).is_stable() is stable
    r = c.simulate()
    tail = r.w_drive[-300:] - 40.1
    if stable:
        assert np.max(np.abs(tail)) < 0.01  # settled within 10 % of the 0.1 rad/s step
    else:
        assert np.max(np.abs(tail)) > 100 * 0.1  # oscillation far beyond the step size


def test_explicit_tuning_requires_gains():
    c = cfg.load().with_overrides({"sim.controller": "pi", "pi.tuning": "explicit"})
    with pytest.raises(ValueError, match="pi.kp"):
        c.simulate()
    r = c.with_overrides({"pi.kp": 2.0, "pi.ki": 30.0, "sim.t_end": 0.02,
                          "sim.steps": [[0.01, 41.0]]}).simulate()
    assert r.n == 61
