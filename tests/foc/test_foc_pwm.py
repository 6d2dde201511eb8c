"""Carrier-comparison PWM (drive.pwm = "carrier") vs the averaged inverter.

Expected values: volt-second balance of one carrier period (identity), the inverter's voltage
vectors (0 or 2/3 U_dc in magnitude), and the averaged-inverter run of the same scenario.
"""

import math

import numpy as np
import pytest

from gpcdrive import config as cfg
from gpcdrive.sim import foc_kernel as fk

TS = 1 / 3000
U_DC = 565.0


def test_svpwm_volt_seconds(rng):
    seg_t, seg_ua, seg_ub = np.zeros(7), np.zeros(7), np.zeros(7)
    for _ in range(200):
        u = rng.normal(0, 200, 2)
        u *= min(1.0, rng.uniform(0, 1) * U_DC / math.sqrt(3) / np.hypot(*u))  # linear range
        n = fk.svpwm_segments(u[0], u[1], U_DC, TS, seg_t, seg_ua, seg_ub)
        assert n == 7
        assert np.all(seg_t >= 0) and seg_t.sum() == pytest.approx(TS, rel=1e-12)
        assert seg_t @ seg_ua == pytest.approx(u[0] * TS, abs=1e-12)
        assert seg_t @ seg_ub == pytest.approx(u[1] * TS, abs=1e-12)
        mags = np.hypot(seg_ua, seg_ub)
        assert np.all(np.isclose(mags, 0.0, atol=1e-9) | np.isclose(mags, 2 / 3 * U_DC))
        np.testing.assert_allclose(seg_t, seg_t[::-1], atol=1e-15)  # centre-aligned
        assert mags[0] == pytest.approx(0.0, abs=1e-9) and mags[3] == pytest.approx(0.0, abs=1e-9)


@pytest.fixture(scope="module")
def both():
    base = ["sim.t_end=0.2", "sim.w0=40", "sim.steps=[[0.01, 40.5]]"]
    return {pwm: cfg.load(overrides=[*base, f"drive.pwm='{pwm}'", "sim.drive='foc'"]).simulate()
            for pwm in ("averaged", "carrier")}


def test_carrier_pwm_matches_averaged_response(both):
    avg, car = both["averaged"], both["carrier"]
    # synchronous sampling at the carrier peak sees (almost) the average current
    assert np.max(np.abs(car.extra["i_sq"] - avg.extra["i_sq"])) < 0.05  # A
    assert np.max(np.abs(car.w_drive - avg.w_drive)) < 0.01 * 0.5  # 1 % of the step


def test_carrier_pwm_has_current_ripple(both):
    avg, car = both["averaged"], both["carrier"]
    ripple = np.max(car.extra["i_s_peak"]) - np.max(avg.extra["i_s_peak"])
    # ripple of L_sigma = 20.5 mH at 3 kHz switching: order U_dc Ts / (6 L_sigma) = 1.5 A at
    # most; measured about 0.12 A in peak |i_s| at this low-voltage operating point
    assert 0.02 < ripple < 1.5
