"""Step metrics on signals with closed-form answers; SimulationResult export round trips."""

import math

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.analysis.metrics import STEP_KEYS, step_metrics
from gpcdrive.sim.result import SimulationResult

Ts = 1e-5


def first_order(tau=0.01, w0=40.0, dw=10.0, t_step=0.002, t_end=0.2):
    t = np.arange(0, t_end, Ts)
    w = np.where(t < t_step, w0, w0 + dw * (1 - np.exp(-(t - t_step) / tau)))
    w_ref = np.where(t < t_step, w0, w0 + dw)
    return t, w_ref, w


def test_first_order_response():
    tau, dw = 0.01, 10.0
    t, w_ref, w = first_order(tau, dw=dw)
    m = step_metrics(t, w_ref, w, np.zeros_like(t), np.zeros_like(t), [[0.002, 50.0]], 40.0)[0]
    assert set(STEP_KEYS) <= set(m)
    assert m["overshoot_pct"] == 0.0
    # 10-90 % rise of 1 - exp(-t/tau): tau ln 9; 2 % settling: tau ln 50 (sampled at Ts)
    assert m["rise_time_s"] == pytest.approx(tau * math.log(9), abs=2 * Ts)
    assert m["settling_time_s"] == pytest.approx(tau * math.log(50), abs=2 * Ts)
    # IAE = dw tau (1 - exp(-T/tau)), T = window length 0.198 s (rectangle rule: O(Ts))
    assert m["iae"] == pytest.approx(dw * tau * (1 - math.exp(-0.198 / tau)), rel=1e-3)
    assert m["final_speed_error"] == pytest.approx(dw * math.exp(-(t[-1] - 0.002) / tau))
    assert m["stable"] is True


def test_second_order_overshoot():
    zeta, wn, dw = 0.3, 200.0, -10.0  # a deceleration step: overshoot counts downwards
    t = np.arange(0, 0.2, Ts)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                       * np.sin(wd * t))
    w = 50.0 + dw * y
    m = step_metrics(t, np.full_like(t, 40.0), w, 3 * np.sin(t), -2 * np.cos(t),
                     [[0.0, 40.0]], 50.0)[0]
    # textbook: OS = exp(-zeta pi / sqrt(1 - zeta^2))
    assert m["overshoot_pct"] == pytest.approx(
        100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-4)
    assert m["peak_shaft_torque_Nm"] == pytest.approx(3 * math.sin(t[-1]), rel=1e-12)
    assert m["peak_current_A"] == pytest.approx(2.0)


def test_unsettled_and_unstable_windows():
    t = np.arange(0, 0.1, 1e-4)
    w = 40 + 10 * np.sin(300 * t)  # never settles around 50
    m = step_metrics(t, np.full_like(t, 50.0), w, 0 * t, 0 * t, [[0.0, 50.0]], 40.0)[0]
    assert m["settling_time_s"] is None
    assert m["stable"] is False


def test_windows_split_at_steps():
    c = cfg.load().with_overrides({"gpc.Np": 300, "sim.t_end": 1.6,
                                   "sim.steps": [[0.01, 45.0], [0.8, 40.0]]})
    r = c.simulate()
    m = r.metrics()
    assert len(m["steps"]) == 2
    assert m["steps"][0]["w_from"] == 40.0 and m["steps"][1]["w_from"] == 45.0
    for k in STEP_KEYS:
        assert m[k] == m["steps"][0][k] or k == "stable"
    assert m["stable"] is True
    assert m["settling_time_s"] is not None and 0.0 < m["settling_time_s"] < 0.79
    sel = r.t < 0.8
    assert m["peak_current_A"] == pytest.approx(np.max(np.abs(r.i_sq_ref[sel])))


def test_result_roundtrip(tmp_path):
    c = cfg.load().with_overrides({"sim.t_end": 0.02, "sim.steps": [[0.005, 41.0]],
                                   "gpc.Np": 300})
    r = c.simulate()
    r2 = SimulationResult.from_npz(r.to_npz(tmp_path / "r.npz"))
    for name in ("t", "w_ref", "w_drive", "w_load", "w_meas", "M_shaft", "i_sq_ref", "twist"):
        np.testing.assert_array_equal(getattr(r, name), getattr(r2, name))
    np.testing.assert_array_equal(r.extra["i_sq"], r2.extra["i_sq"])
    assert r2.config == r.config and r2.Ts == r.Ts
    path = r.to_csv(tmp_path / "r.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[:3] == ["t [s]", "w_ref [rad/s]", "w_drive [rad/s]"]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (r.n, len(header))
    np.testing.assert_allclose(data[:, 2], r.w_drive, rtol=1e-9)  # %.10g


def test_result_rejects_mismatched_arrays():
    z = np.zeros(3)
    with pytest.raises(ValueError, match="w_load"):
        SimulationResult(z, z, z, np.zeros(4), z, z, z, z, Ts=1.0)


def test_slow_but_converging_is_stable_not_settled():
    t = np.arange(0, 0.2, 1e-4)
    w = 50 - 10 * np.exp(-t / 0.5)  # far from 50 at the end, but converging
    m = step_metrics(t, np.full_like(t, 50.0), w, 0 * t, 0 * t, [[0.0, 50.0]], 40.0)[0]
    assert m["settling_time_s"] is None and m["settled"] is False
    assert m["stable"] is True


def test_growing_oscillation_is_unstable():
    t = np.arange(0, 0.2, 1e-4)
    w = 50 + 0.01 * np.exp(t / 0.03) * np.sin(250 * t)  # 7.9 rad/s at the end > 10 % tol
    m = step_metrics(t, np.full_like(t, 50.0), w, 0 * t, 0 * t, [[0.0, 50.0]], 40.0)[0]
    assert m["stable"] is False
