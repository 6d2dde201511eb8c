"""Full drive (IM + VSI + R-FOC + GPC + two-mass): speed response vs the design model,
sub-step convergence, dispatch from simulate(), design k_T from the machine data.

Expected values: the design model's linear closed loop (RST controller against
z^-(d+1) B/A, computed here with RSTController and a difference equation), the same loop with
the designed current loop H(z) in place of the dead time, and RK4's 4th order (error ratio 16
per halving of the step).
"""

import numpy as np
import pytest

from gpcdrive import config as cfg
from gpcdrive import poly
from gpcdrive.control.foc import current_loop_gain
from gpcdrive.control.rst import RSTController
from gpcdrive.sim.foc_sim import FOCResult

SMALL = ["sim.t_end=0.25", "sim.w0=40", "sim.steps=[[0.01, 40.5]]"]  # no limit reached


def linear_loop(design, w_ref, act_num, act_den, y0=40.0):
    """Motor speed of the RST controller against z^-1 B/A · act(z) (act: current loop)."""
    m = design.model
    num = poly.mul(poly.shift(m.B, 1), act_num)
    den = poly.mul(m.A, act_den)
    ctl = RSTController(design, u_max=1e3, y0=y0, u0=0.0)
    n = w_ref.size
    u = np.zeros(n)
    dy = np.zeros(n)
    for k in range(n):
        acc = sum(num[i] * u[k - i] for i in range(1, num.size) if k - i >= 0)
        acc -= sum(den[i] * dy[k - i] for i in range(1, den.size) if k - i >= 0)
        dy[k] = acc
        u[k] = ctl.step(y0 + dy[k], w_ref[k])
    return y0 + dy


@pytest.fixture(scope="module")
def small_step():
    c = cfg.load(overrides=SMALL)
    return c, c.with_overrides({"sim.drive": "foc"}).simulate()


def test_speed_response_matches_design_model(small_step):
    c, r = small_step
    assert np.max(np.abs(r.i_sq_ref)) < 1.0 and r.extra["u_saturated"].max() == 0.0
    d = c.with_overrides({"sim.drive": "foc"}).design_config().design()
    step = 0.5
    # design model: current loop = one period dead time (eq. 5, d = 1)
    y_dead = linear_loop(d, r.w_ref, np.array([0.0, 1.0]), np.array([1.0]))
    # tolerance 5 %: the real current loop lags the dead time by about 1.5 periods more
    # (measured 2.3 % of the step)
    assert np.max(np.abs(r.w_drive - y_dead)) < 0.05 * step
    # the same loop with the designed current loop H(z) = g/(z² - z + g), torque averaged
    # over the period ((1 + z)/2): what remains is decoupling, estimator and IM nonlinearity
    g = current_loop_gain(c["drive"]["current_bandwidth_hz"], c.Ts)
    y_cc = linear_loop(d, r.w_ref, np.array([0.0, g / 2, g / 2]), np.array([1.0, -1.0, g]))
    assert np.max(np.abs(r.w_drive - y_cc)) < 0.005 * step  # measured 0.15 %
    assert np.max(np.abs(r.w_drive - y_cc)) < 0.2 * np.max(np.abs(r.w_drive - y_dead))


def test_substep_convergence_smooth(small_step):
    """Linear shaft: successive differences shrink 16x per doubling (RK4, 4th order)."""
    c, _ = small_step
    runs = {n: c.with_overrides({"sim.substeps": n, "sim.drive": "foc"}).simulate()
            for n in (1, 2, 4, 8)}
    diffs = [np.max(np.abs(runs[2 * n].w_drive - runs[n].w_drive)) for n in (1, 2, 4)]
    ratios = [diffs[0] / diffs[1], diffs[1] / diffs[2]]
    assert all(12 < q < 20 for q in ratios), (diffs, ratios)  # measured 16.0, 16.0
    assert diffs[0] < 1e-5  # rad/s: even one sub-step is accurate for this smooth case


def test_substep_convergence_backlash():
    """With backlash (kinks inside a step) the order drops, the error still converges."""
    c = cfg.load(overrides=["sim.t_end=0.25", "sim.steps=[[0.01, 50.0], [0.15, 40.0]]",
                            "plant.backlash_deg=2.52"])
    ref = c.with_overrides({"sim.substeps": 128, "sim.drive": "foc"}).simulate()
    err = {n: np.max(np.abs(
        c.with_overrides({"sim.substeps": n, "sim.drive": "foc"}).simulate().w_drive
        - ref.w_drive)) for n in (1, 4, 16)}
    assert err[1] < 2e-3  # rad/s, on a 10 rad/s step (measured 4.7e-4)
    assert err[16] < err[1] / 4  # measured ratio 13


def test_simulate_dispatches_to_foc_and_metrics():
    c = cfg.load(overrides=["sim.drive=foc", "sim.t_end=0.1", "sim.steps=[[0.01, 41.0]]"])
    r = c.simulate()
    assert isinstance(r, FOCResult)
    m = r.metrics()
    for key in ("peak_stator_current_A", "flux_error", "flux_error_rms", "overshoot_pct",
                "settling_time_s", "stable", "steps"):
        assert key in m
    assert m["flux_error"] < 1e-3 and np.all(np.isfinite(r.w_drive))
    # |i_s| >= i_sd = Psi*/L_m = 3 A
    assert m["peak_stator_current_A"] >= 3.0
    assert {"i_sd", "i_sq", "psi_R", "theta", "theta_est", "M_motor"} <= set(r.extra)


def test_design_k_T_comes_from_the_machine():
    c = cfg.load(overrides=["machine.L_lr=0.03", "plant.k_T=99.0"])
    kT = c.foc_drive().k_T
    L_r = 0.2 + 0.03
    assert kT == pytest.approx(1.5 * 2 * 0.2 / L_r * 0.6, rel=1e-12)  # 1.5 p L_m/L_r Psi
    dc = c.with_overrides({"sim.drive": "foc"}).design_config()
    assert dc["plant"]["k_T"] == pytest.approx(kT)
    r = c.with_overrides({"sim.t_end": 0.05, "sim.steps": [[0.01, 41.0]],
                          "sim.drive": "foc"}).simulate()
    assert r.metrics()["k_T_design"] == pytest.approx(kT)
    # default machine: the same 1.71 Nm/A the two-mass preset assumes
    assert cfg.load().foc_drive().k_T == pytest.approx(cfg.load()["plant"]["k_T"], rel=1e-12)


def test_pi_speed_controller_and_sensor_models():
    c = cfg.load(overrides=["sim.t_end=0.4", "sim.controller=pi", "sim.encoder_lines=65536",
                            "sim.noise_std_rad_s=0.05", "sim.seed=7",
                            "sim.steps=[[0.01, 42.0]]"])
    r1 = c.with_overrides({"sim.drive": "foc"}).simulate()
    r2 = c.with_overrides({"sim.drive": "foc"}).simulate()
    np.testing.assert_array_equal(r1.w_meas, r2.w_meas)  # seeded: reproducible
    assert np.all(np.isfinite(r1.w_drive))
    assert r1.metrics()["stable"]
    assert np.std(r1.w_meas - r1.w_drive) > 0.01  # the sensor model is active


def test_foc_metrics_survive_npz_round_trip(tmp_path):
    from gpcdrive.sim.foc_sim import foc_metrics
    from gpcdrive.sim.result import SimulationResult

    r = cfg.load(overrides=["sim.t_end=0.05", "sim.steps=[[0.01, 41.0]]",
                            "sim.drive='foc'"]).simulate()
    back = SimulationResult.from_npz(r.to_npz(tmp_path / "foc.npz"))
    m, m_back = r.metrics(), foc_metrics(back)
    for key in ("peak_stator_current_A", "flux_error", "flux_error_rms", "k_T_design"):
        assert m_back[key] == pytest.approx(m[key], rel=1e-15)
