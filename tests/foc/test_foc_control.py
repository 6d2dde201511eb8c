"""R-FOC loops in the full drive kernel: current-loop design vs simulation, torque, estimator,
current and voltage limits.

Expected values: the designed closed current loop H(z) = g/(z² - z + g) of
gpcdrive.control.foc (evaluated independently with scipy.signal), the torque formula
1.5 p (L_m/L_r) Ψ_R i_sq of the issue, and the true flux angle of the simulated machine.
"""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from gpcdrive import config as cfg
from gpcdrive import poly
from gpcdrive.control import foc as f
from gpcdrive.errors import ParameterError
from gpcdrive.plant.induction import InductionMachineParams, steady_state_elec
from gpcdrive.sim import foc_kernel as fk
from gpcdrive.sim.foc_sim import build_foc_run

TS = 1 / 3000
LOCKED = ["plant.J_drive=1e9", "plant.J_load=1e9"]  # speed held at w0 by a huge inertia


def run_iq(iq_of_k, t_end=0.05, extra=()):
    """Run the drive with a given i_sq* sequence (speed loop bypassed); returns out rows."""
    c = cfg.load(overrides=[f"sim.t_end={t_end}", f"sim.steps=[[{t_end}, 40.0]]", *LOCKED,
                            *extra])
    n = int(math.floor(t_end / TS + 1e-9)) + 1
    sc = build_foc_run(c.foc_drive(), None, c.scenario(), iq_ext=iq_of_k(np.arange(n)), Ts=c.Ts)
    return sc.run()


def wrapped(a):
    return np.angle(np.exp(1j * a))


def test_current_loop_gain_definition():
    for bw in (50.0, 200.0, 400.0):
        g = f.current_loop_gain(bw, TS)
        z = np.exp(1j * 2 * math.pi * bw * TS)
        assert abs(f.current_loop_response(g, z)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    # g = 1/4: double real pole at z = 1/2, the fastest design without overshoot
    g = f.current_loop_gain(219.2104, TS)
    assert g == pytest.approx(0.25, abs=1e-5)
    np.testing.assert_allclose(np.roots([1, -1, 0.25]), [0.5, 0.5], atol=1e-7)
    with pytest.raises(ParameterError, match="drive.current_bandwidth_hz"):
        f.current_loop_gain(0.2 / TS, TS)
    # n = 0: first-order loop g / (z - 1 + g), |H| = 1/sqrt(2) by the same closed form
    g0 = f.current_loop_gain(200.0, TS, 0)
    z = np.exp(1j * 2 * math.pi * 200.0 * TS)
    assert abs(g0 / (z - 1 + g0)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    assert f.current_loop_peak(0.25, 1) == pytest.approx(1.0, abs=1e-9)  # real poles: no peak
    assert f.max_current_bandwidth_hz(TS, 1) == pytest.approx(480.5, rel=2e-3)  # g = 0.4


def designed_filter(g, n):
    """H(z) = g / (z^n (z - 1) + g) as lfilter coefficients in z^-1."""
    num = np.zeros(n + 2)
    num[-1] = g
    den = np.zeros(n + 2)
    den[0], den[1] = 1.0, -1.0
    den[-1] += g
    return num, den


@pytest.mark.parametrize("n_delay", [1, 0, 2])
def test_current_step_follows_designed_loop(n_delay):
    """Simulated i_sq (true flux frame, at 40 rad/s) vs H(z) applied to the step."""
    step = 4.0
    out = run_iq(lambda k: np.where(k >= 3, step, 0.0), t_end=0.03,
                 extra=[f"drive.pwm_delay={n_delay}"])
    g = f.current_loop_gain(200.0, TS, n_delay)
    expected = lfilter(*designed_filter(g, n_delay), out[fk.O_IQ_REF])
    i_q = out[fk.O_I_Q]
    assert np.max(np.abs(i_q - expected)) < 0.02 * step  # decoupling from sampled values
    if n_delay <= 1:
        assert np.max(i_q) <= step * 1.003  # real poles: no overshoot (measured 0.0 %)
    assert np.max(np.abs(out[fk.O_I_D] - 3.0)) < 0.05 * step  # d-axis stays at Psi*/L_m


def test_delay_compensation_decouples_at_speed():
    """At 150 rad/s (300 rad/s electrical) the inverse-Park advance (n + 1/2) w_s Ts matters."""
    def iq(k):
        return np.where(k >= 3, 4.0, 0.0)

    dev = {}
    for comp in ("true", "false"):
        out = run_iq(iq, t_end=0.03, extra=["sim.w0=150", "sim.steps=[[0.03, 150.0]]",
                                             f"drive.delay_compensation={comp}"])
        dev[comp] = np.max(np.abs(out[fk.O_I_D] - 3.0))
    assert dev["true"] < 0.5  # A, measured 0.35
    assert dev["false"] > 4 * dev["true"]  # measured 2.37 A: the frame error rotates i_s


def fit_sine(x, k, w):
    A = np.column_stack([np.cos(w * k), np.sin(w * k), np.ones_like(k, dtype=float)])
    c, *_ = np.linalg.lstsq(A, x, rcond=None)
    return complex(c[0], -c[1])


@pytest.mark.parametrize("f_hz", [50.0, 200.0])
def test_current_loop_frequency_response(f_hz):
    """Gain of the simulated current loop at 50 Hz and at the designed bandwidth (200 Hz)."""
    w = 2 * math.pi * f_hz * TS
    n_per = round(2 * math.pi / w)
    out = run_iq(lambda k: 1.0 * np.sin(w * k), t_end=0.1)
    k = np.arange(out.shape[1])
    sel = k >= k.size - 10 * n_per  # last 10 periods (transient gone)
    ratio = fit_sine(out[fk.O_I_Q, sel], k[sel], w) / fit_sine(out[fk.O_IQ_REF, sel], k[sel], w)
    designed = f.current_loop_response(f.current_loop_gain(200.0, TS), np.exp(1j * w))
    assert abs(ratio) == pytest.approx(abs(designed), rel=0.02)
    if f_hz == 200.0:
        assert abs(ratio) == pytest.approx(1 / math.sqrt(2), rel=0.02)


def test_current_loop_far_above_speed_loop():
    """The assumption behind eq. (5): current bandwidth >> speed-loop (reference) bandwidth.

    Speed-loop bandwidth: first -3 dB frequency of the design's closed loop y/w =
    g T z^-(d+1) B / (R ΔA + z^-(d+1) B S).
    """
    c = cfg.load(overrides=["sim.drive='foc'"]).design_config()
    d = c.design()
    m, rst = d.model, d.rst
    w = np.linspace(1e-5, math.pi, 200000)
    H = np.abs(rst.reference_gain * poly.freqresp(poly.mul(rst.T, m.num), w)
               / poly.freqresp(rst.characteristic_polynomial(m), w))
    assert H[0] == pytest.approx(1.0, abs=1e-3)  # integral action
    f_speed = w[np.argmax(H < 1 / math.sqrt(2))] / (2 * math.pi * TS)
    assert c["drive"]["current_bandwidth_hz"] >= 20 * f_speed


def test_steady_state_torque_formula():
    """After a q-current step the air-gap torque is 1.5 p (L_m/L_r) Psi_R i_sq."""
    out = run_iq(lambda k: np.where(k >= 3, 4.0, 0.0), t_end=0.04)
    m = InductionMachineParams.kiel_5p5kw()
    tail = slice(-30, None)
    M = out[fk.O_M_MOTOR, tail]
    np.testing.assert_allclose(M, 1.5 * m.pole_pairs * m.k_r * out[fk.O_PSI, tail]
                               * out[fk.O_I_Q, tail], rtol=1e-9)
    np.testing.assert_allclose(M, m.k_T(0.6) * 4.0, rtol=2e-3)  # flux and i_sq regulated


def test_estimator_tracks_true_angle_and_detects_mismatch():
    base = ["sim.t_end=0.25", "sim.steps=[[0.01, 50.0]]", "sim.load_steps=[[0.12, 5.0]]"]
    c = cfg.load(overrides=base)
    r = c.with_overrides({"sim.drive": "foc"}).simulate()
    err = np.abs(wrapped(r.extra["theta"] - r.extra["theta_est"]))
    assert err.max() < 0.01  # rad; measured 3.0e-3 (current held over a period)
    assert r.metrics()["flux_error"] < 2e-3  # Vs, measured 3.8e-4
    bad = c.with_overrides({"drive.est_R_r_ratio": 1.3, "sim.drive": "foc"}).simulate()
    err_bad = np.abs(wrapped(bad.extra["theta"] - bad.extra["theta_est"]))
    assert err_bad.max() > 10 * err.max()  # a wrong rotor time constant detunes the angle
    assert bad.metrics()["flux_error"] > 0.05


@pytest.mark.parametrize("over", [
    ["sim.steps=[[0.01, 50.0], [0.15, 40.0]]"],  # 40 -> 50 -> 40 rad/s, i_S,max = 8 A
    ["sim.steps=[[0.01, 60.0], [0.3, 20.0]]", "sim.load_steps=[[0.15, 6.0]]"],
    ["drive.i_s_max=15", "control.i_max=15", "sim.steps=[[0.01, 80.0]]"],
    ["drive.start_magnetised=false", "sim.steps=[[0.25, 50.0]]"],
])
def test_total_current_limit(over):
    c = cfg.load(overrides=["sim.t_end=0.45", *over])
    r = c.with_overrides({"sim.drive": "foc"}).simulate()
    i_max = c["drive"]["i_s_max"] or c["control"]["i_max"]
    i_ref = np.hypot(r.extra["i_sd_ref"], r.i_sq_ref)
    assert i_ref.max() <= i_max * (1 + 1e-12)  # the references respect it by construction
    # the currents themselves, at every RK4 sub-step (real-pole current loop: no overshoot)
    assert r.metrics()["peak_stator_current_A"] <= i_max * 1.01
    assert np.max(np.abs(r.i_sq_ref)) > 0.9 * i_max  # the limit was really reached


def test_unmagnetised_start_magnetises():
    c = cfg.load(overrides=["sim.t_end=0.4", "drive.start_magnetised=false",
                            "sim.steps=[[0.35, 40.0]]"])
    r = c.with_overrides({"sim.drive": "foc"}).simulate()
    m = r.metrics()
    # i_sd* = i_S,max = 8 A first: psi = 1.6 Vs (1 - exp(-t/tau_r)) reaches 0.6 Vs after
    # 0.1 s; the 5 Hz double pole then needs about 0.06 s more to the 2 % band (measured 0.18 s)
    assert m["t_magnetised_s"] is not None and 0.1 < m["t_magnetised_s"] < 0.25
    assert m["flux_error"] <= 0.02 * 0.6 + 1e-9
    assert np.max(r.extra["psi_R"]) < 0.6 * 1.01  # I-P flux loop: no overshoot
    assert abs(r.extra["psi_R"][-1] - 0.6) < 1e-3


def test_voltage_limit_and_anti_windup():
    """Low DC link: the voltage saturates at U_dc/sqrt(3), the drive still reaches its speed."""
    # U_max = 77.9 V; at 60 rad/s the back-EMF is p w (k_r Psi + L_sigma i_sd) = 76 V, so
    # the voltage saturates in the last part of the acceleration (about 91 V would be needed)
    c = cfg.load(overrides=["sim.t_end=0.8", "drive.U_dc=135", "sim.steps=[[0.01, 60.0]]",
                            "sim.w0=30"])
    r = c.with_overrides({"sim.drive": "foc"}).simulate()
    u = np.hypot(r.extra["u_sd"], r.extra["u_sq"])
    assert u.max() <= 135 / math.sqrt(3) * (1 + 1e-12)
    assert r.extra["u_saturated"].sum() > 100  # measured 373 periods
    m = r.metrics()
    # no wind-up: no overshoot, inside the 2 % band at the end (measured 59.77 rad/s)
    assert m["stable"] and m["overshoot_pct"] < 1.0 and abs(r.w_drive[-1] - 60.0) < 0.6


def test_wrapper_bumpless_start():
    """RFOC started in steady state returns the steady-state voltage, rotated by 1.5 w_s Ts."""
    m = InductionMachineParams.kiel_5p5kw()
    st = f.FOCSettings()
    ctl = f.RFOC(m, st, TS)
    i_sq, w_m = 2.0, 40.0
    xe = steady_state_elec(m, 0.6, i_sq, 0.0)
    u_dq = m.steady_state_voltage(0.6, i_sq, w_m)
    ctl.reset_steady(xe, w_m, u_dq)
    u_a, u_b = ctl.step(xe[0], xe[1], w_m, i_sq)
    w_s = m.pole_pairs * w_m + m.slip_speed(0.6, i_sq)
    expected = complex(*u_dq) * np.exp(1j * 1.5 * w_s * TS)
    assert complex(u_a, u_b) == pytest.approx(expected, rel=1e-12)
    assert ctl.i_dq == pytest.approx((0.6 / m.L_m, i_sq), rel=1e-12)
    assert ctl.i_sq_limit == pytest.approx(math.sqrt(8.0**2 - 3.0**2), rel=1e-12)
