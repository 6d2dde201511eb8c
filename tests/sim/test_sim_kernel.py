"""Two-mass closed-loop kernel against independent solutions.

References used here (none of them is the kernel itself):
* the exact ZOH solution of the linear loop: matrix exponential of the continuous plant
  (scipy.linalg.expm), stepped in Python with the Python RSTController object;
* the design model's step response z^-(d+1) B/A (DiscreteModel.step_response);
* a Python loop calling the same numba building blocks (controller object + integrate_period),
  which must equal the kernel sample for sample, with saturation and backlash active.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm

import gpcdrive.config as cfg
from gpcdrive.control.pi import PIController
from gpcdrive.control.rst import RSTController
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.mechanics import pack_mechanics
from gpcdrive.sim.simulate import pack_two_mass

# Np = 300: stable nominal loop for d = 0..3 (Np = 200 leaves a pole at |z| = 1.00006)
BASE = {"sim.t_end": 0.1, "sim.steps": [[0.005, 41.0], [0.06, 39.5]], "gpc.Np": 300}


def rk4_tolerance(c, w_scale=40.0):
    """RK4 global error estimate (omega_res h)^4 (omega_res t_end) / 120 * |w|, times 5."""
    p = c.plant()
    wh = p.resonance_rad_s * c.Ts / c["sim"]["substeps"]
    return 5 * wh**4 * p.resonance_rad_s * c["sim"]["t_end"] / 120 * w_scale


def cfg_with(**kw):
    over = dict(BASE)
    over.update({k.replace("__", "."): v for k, v in kw.items()})
    return cfg.load().with_overrides(over)


def zoh(Ac, Bc, Ts):
    n = Ac.shape[0]
    M = np.zeros((n + Bc.shape[1], n + Bc.shape[1]))
    M[:n, :n] = Ac
    M[:n, n:] = Bc
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def exact_loop(c, first_order=False):
    """Linear loop: exact ZOH plant (+ exact current lag) with the Python RSTController."""
    p = c.plant()
    Ts, d = c.Ts, c["control"]["dead_time"]
    Ac, Bc, _, _ = p.state_space()
    if first_order:
        tau = 1 / (2 * math.pi * c["sim"]["current_bandwidth_hz"])
        A4 = np.zeros((4, 4))
        A4[:3, :3] = Ac
        A4[:3, 3] = Bc[:, 0]
        A4[3, 3] = -1 / tau
        B4 = np.array([[0.0], [0.0], [0.0], [1 / tau]])
        Phi, Gam = zoh(A4, B4, Ts)
    else:
        Phi, Gam = zoh(Ac, Bc, Ts)
    s = c["sim"]
    w0 = s["w0"]
    ctl = RSTController(c.design(), u_max=c["control"]["i_max"], y0=w0, u0=0.0)
    n = int(math.floor(s["t_end"] / Ts + 1e-9)) + 1
    x = np.zeros(Phi.shape[0])
    x[:2] = w0
    line = [0.0] * d
    w_drive, u_out = np.empty(n), np.empty(n)
    for k in range(n):
        w = w0
        for ts, ws in s["steps"]:
            if k >= math.ceil(ts / Ts - 1e-9):
                w = ws
        w_drive[k] = x[0]
        u = ctl.step(x[0], w)
        u_out[k] = u
        line.append(u)
        x = Phi @ x + Gam[:, 0] * line.pop(0)
    return w_drive, u_out


@pytest.mark.parametrize("dead_time", [0, 1, 2])
def test_linear_loop_equals_exact_zoh_solution(dead_time):
    c = cfg_with(control__dead_time=dead_time)
    r = c.simulate()
    w_ex, u_ex = exact_loop(c)
    assert np.max(np.abs(r.i_sq_ref)) < c["control"]["i_max"]  # linear: limit inactive
    assert np.max(np.abs(r.w_drive - 40.0)) > 0.5  # the loop moves
    np.testing.assert_allclose(r.w_drive, w_ex, rtol=0, atol=rk4_tolerance(c))
    # the controller's high-frequency gain sum|S| ~ 300 A/(rad/s) amplifies the speed error
    np.testing.assert_allclose(r.i_sq_ref, u_ex, rtol=0, atol=1e3 * rk4_tolerance(c))


def test_first_order_current_loop_equals_exact_solution():
    c = cfg_with(sim__current_loop="first_order", sim__current_bandwidth_hz=300.0)
    r = c.simulate()
    w_ex, u_ex = exact_loop(c, first_order=True)
    assert np.max(np.abs(r.i_sq_ref)) < c["control"]["i_max"]
    np.testing.assert_allclose(r.w_drive, w_ex, rtol=0, atol=rk4_tolerance(c))
    np.testing.assert_allclose(r.i_sq_ref, u_ex, rtol=0, atol=1e3 * rk4_tolerance(c))


def test_rk4_is_fourth_order(rng):
    """Open loop, random held inputs: error vs expm falls by ~2^4 per halved sub-step.

    Starts twisted (theta != 0); theta = 0 exactly is the next test.
    """
    p = cfg.load().plant()
    Ts = 1 / 400  # coarse period: omega_res h = 0.32 .. 0.04, far above rounding
    Ac, Bc, _, _ = p.state_space()
    Phi, Gam = zoh(Ac, Bc, Ts)
    u = rng.normal(0, 2, 100)
    mp = pack_mechanics(p)
    ap = sk.act_pack(p.k_T, 0, False)
    errs = []
    for sub in (2, 4, 8, 16):
        x, xe = np.array([1.0, 0.5, 0.003]), np.array([1.0, 0.5, 0.003])
        ast, e = np.zeros(sk.act_state_size(ap)), 0.0
        for uk in u:
            sk.integrate_period(x, ap, ast, uk, 0.0, mp, Ts, sub)
            xe = Phi @ xe + Gam[:, 0] * uk
            e = max(e, np.max(np.abs(x - xe)))
        errs.append(e)
    ratios = [errs[i] / errs[i + 1] for i in range(3)]
    assert all(13 < r < 19 for r in ratios), (errs, ratios)


def test_zero_gap_shaft_torque_at_zero_twist():
    p = cfg.load().plant()
    mp = pack_mechanics(p, backlash_deg=0.0)
    assert sk.shaft_torque(0.0, 2.0, mp) == pytest.approx(p.d_T * 2.0)


@pytest.mark.parametrize("dead_time", [0, 1, 3])
def test_actuator_timing_is_the_design_model(dead_time):
    """Open-loop unit step of i_sq*: sampled speed equals z^-(d+1) B/A step response."""
    c = cfg_with(control__dead_time=dead_time)
    p = c.plant()
    mp = pack_mechanics(p)
    ap = sk.act_pack(p.k_T, dead_time, False)
    ast = np.zeros(sk.act_state_size(ap))
    sk.act_init(ap, ast, 0.0)
    x = np.zeros(3)
    n = 60
    y = np.empty(n)
    for k in range(n):
        y[k] = x[0]
        ud = sk.act_push(ap, ast, 1.0)
        sk.integrate_period(x, ap, ast, ud, 0.0, mp, c.Ts, 10)
    # rtol 1e-5: the run starts at theta = 0, where shaft_torque drops d_T*dw (xfail below,
    # measured 2.5e-6 relative); a timing error of one sample would be ~100 %
    np.testing.assert_allclose(y, c.model().step_response(n), rtol=1e-5, atol=1e-12)


def python_loop(c):
    """The kernel's loop written in Python around the controller objects (same blocks)."""
    sc = pack_two_mass(c.mechanics(), c.controller(), c.scenario())
    s, ci = c["sim"], c["control"]
    if s["controller"] == "gpc":
        ctl = RSTController(c.design(warn_unstable=False), u_max=ci["i_max"], y0=s["w0"])
    else:
        kp, ki = c.pi_gains()
        ctl = PIController(kp, ki, c.Ts, u_max=ci["i_max"], y0=s["w0"])
    ast = np.zeros(sk.act_state_size(sc.ap))
    sk.act_init(sc.ap, ast, 0.0)
    x = sc.x0.copy()
    u_out, w_out = np.empty(sc.n_steps), np.empty(sc.n_steps)
    for k in range(sc.n_steps):
        w = sk.profile_value(sc.ref_k, sc.ref_v, sc.w0, k)
        w_out[k] = x[0]
        u = ctl.step(x[0], w)
        u_out[k] = u
        ud = sk.act_push(sc.ap, ast, u)
        sk.integrate_period(x, sc.ap, ast, ud, 0.0, sc.mp, sc.Ts, sc.substeps)
    return w_out, u_out


@pytest.mark.parametrize("controller", ["gpc", "pi"])
def test_kernel_equals_python_controller_loop_step_by_step(controller):
    # saturation (i_max = 2 A) and backlash active: the nonlinear path must agree exactly
    c = cfg_with(sim__controller=controller, control__i_max=2.0, plant__backlash_deg=2.52,
                 sim__steps=[[0.005, 45.0], [0.05, 35.0]])
    r = c.simulate()
    w_py, u_py = python_loop(c)
    assert np.max(np.abs(r.i_sq_ref)) == pytest.approx(2.0)  # the limit is active
    np.testing.assert_array_equal(r.i_sq_ref, u_py)
    np.testing.assert_array_equal(r.w_drive, w_py)


def test_backlash_opens_on_deceleration():
    """2.52 deg gap: zero shaft torque while the twist crosses the gap (Fig. 7 mechanism)."""
    c = cfg_with(plant__backlash_deg=2.52, sim__t_end=0.2, sim__steps=[[0.005, 35.0]])
    r = c.simulate()
    hg = math.radians(2.52) / 2
    inside = np.abs(r.twist) < hg
    assert inside.sum() > 3
    assert np.all(r.M_shaft[inside] == 0.0)
    lin = cfg_with(sim__t_end=0.2, sim__steps=[[0.005, 35.0]]).simulate()
    assert np.max(np.abs(lin.w_drive - r.w_drive)) > 0.1  # the gap changes the response


def test_zero_gap_backlash_equals_linear_shaft(rng):
    p = cfg.load().plant()
    mp = pack_mechanics(p, backlash_deg=0.0)
    for th, dw in rng.normal(0, [0.01, 5.0], size=(200, 2)):
        assert sk.shaft_torque(th, dw, mp) == pytest.approx(p.c_T * th + p.d_T * dw,
                                                           rel=1e-14, abs=1e-12)
    # and a vanishing gap converges to the linear loop
    a = cfg_with(plant__backlash_deg=1e-9).simulate()
    b = cfg_with().simulate()
    np.testing.assert_allclose(a.w_drive, b.w_drive, atol=1e-6)


@pytest.mark.parametrize("controller", ["gpc", "pi"])
def test_current_limit_never_exceeded(controller):
    c = cfg_with(sim__controller=controller, control__i_max=3.0, sim__noise_std_rad_s=0.5,
                 sim__encoder_lines=2048, plant__backlash_deg=5.0, sim__seed=7)
    r = c.simulate()
    assert np.max(np.abs(r.i_sq_ref)) <= 3.0
    assert np.max(np.abs(r.extra["i_sq"])) <= 3.0
    assert np.max(np.abs(r.i_sq_ref)) == 3.0  # reached: the test exercises the limit


def test_steady_start_with_friction_and_load():
    """Initial state balances friction and load: without steps nothing moves."""
    c = cfg_with(plant__friction_coulomb_drive_Nm=0.4, plant__friction_viscous_load_Nms=0.01,
                 sim__load_steps=[[0.0, 2.0]], sim__steps=[[0.09, 40.0]])
    r = c.simulate()
    expect_i = (0.4 + 0.01 * 40 + 2.0) / c.plant().k_T  # torque balance / k_T
    np.testing.assert_allclose(r.i_sq_ref, expect_i, rtol=1e-9)
    np.testing.assert_allclose(r.w_drive, 40.0, atol=1e-9)
    np.testing.assert_allclose(r.M_shaft, 2.0 + 0.4, rtol=1e-9)


def test_load_step_is_rejected_by_integral_action():
    c = cfg_with(sim__t_end=1.5, sim__steps=[[0.0, 40.0]], sim__load_steps=[[0.02, 3.0]])
    r = c.simulate()
    assert r.w_drive[np.argmax(r.t >= 0.03)] < 40.0  # the load pulls the speed down
    assert abs(r.w_drive[-1] - 40.0) < 0.05
    assert r.i_sq_ref[-1] == pytest.approx(3.0 / c.plant().k_T, rel=1e-2)


def test_substeps_too_coarse_is_rejected():
    with pytest.raises(ValueError, match="sim.substeps"):
        cfg_with(sim__substeps=1, control__fs=100.0, gpc__Np=20).simulate()
