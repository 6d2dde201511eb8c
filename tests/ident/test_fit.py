"""Parametric fit: exact recovery, accuracy on realistic closed-loop data, interval coverage,
the identified configuration."""

import numpy as np
import pytest
from ident_cases import REALISTIC, UNLIKE, experiment
from scipy.signal import lfilter

from gpcdrive import config
from gpcdrive.ident.fit import fit_frf, identify
from gpcdrive.ident.frf import FRFEstimate
from gpcdrive.ident.model import plant_of, simulate_output, zoh_frf
from gpcdrive.ident.result import identified_config, tune_uncertainty
from gpcdrive.plant.discrete import discretize
from gpcdrive.plant.two_mass import TwoMassParams

# plants unlike the preset (kiel2010: 0.0334 / 0.129 kg m^2, 1700 Nm/rad, 40.3 Hz)
PLANTS = [TwoMassParams(0.05, 0.08, 3000.0, 0.3, 1.71),     # 49.7 Hz, J ratio 1.6
          TwoMassParams(0.2, 0.05, 800.0, 0.05, 1.71),      # 22.5 Hz, light load
          TwoMassParams(0.01, 0.4, 6000.0, 1.0, 1.71)]      # 124 Hz, heavy load


@pytest.mark.parametrize("p", PLANTS)
@pytest.mark.parametrize("delay", [1.0, 1.73])
def test_fit_recovers_the_parameters_of_an_exact_response(p, delay):
    # synthetic FRF of the model itself (identity: the fit's minimum is the truth)
    Ts = 1 / 3000
    f = np.arange(1.0, 400.0, 1.0)
    G = zoh_frf(p, f, Ts, delay * Ts)
    est = FRFEstimate(f, G, np.full(f.size, 0.999), np.ones(f.size), G, 8, "periodic", 1.0)
    th, cov, info = fit_frf(est, np.ones(f.size, bool), p.k_T, Ts, None, 1.5)
    q, dl, _ = plant_of(th, p.k_T)
    for k in ("J_drive", "J_load", "c_T", "d_T"):
        assert getattr(q, k) == pytest.approx(getattr(p, k), rel=1e-6), k
    assert dl == pytest.approx(delay, abs=1e-6)


def test_simulate_output_is_lfilter_of_the_design_model():
    # independent: scipy.signal.lfilter of z^-(d+1) B/A for an integer delay d = 2
    p = PLANTS[1]
    Ts = 1 / 3000
    u = np.random.default_rng(0).normal(size=2000)
    m = discretize(p, Ts, 2)
    assert np.allclose(simulate_output(p, 2 * Ts, Ts, u), lfilter(m.num, m.A, u - u[0]),
                       rtol=0, atol=1e-10)


def _errors(res, true):
    p = res.plant
    e = {k: abs(getattr(p, k) / getattr(true, k) - 1) for k in ("J_drive", "J_load", "c_T")}
    e["resonance"] = abs(p.resonance_hz / true.resonance_hz - 1)
    e["antiresonance"] = abs(p.antiresonance_hz / true.antiresonance_hz - 1)
    return e


def _within_targets(e):
    # issue 13 targets: resonance 1 %, antiresonance 2 %, J_drive, J_load, c_T 5 %
    assert e["resonance"] < 0.01 and e["antiresonance"] < 0.02, e
    assert max(e["J_drive"], e["J_load"], e["c_T"]) < 0.05, e


def test_realistic_closed_loop_multisine(realistic_multisine):
    # noise 0.03 rad/s, friction, a 500 Hz current-loop lag the model does not have; the
    # identification starts from the preset config (only k_T and the settings are used)
    c_true, data = realistic_multisine
    res = identify(data, config.load())
    _within_targets(_errors(res, c_true.plant()))
    assert res.fit["nrmse_validation"] < 0.15
    # the fitted current loop: the simulated d = 1 sample of dead time and the first-order lag
    # 1/(2 pi sim.current_bandwidth_hz) = 1/(2 pi 500 Hz) = 0.318 ms
    assert res.delay_s / data.Ts == pytest.approx(1.0, abs=0.15)
    assert res.lag_s == pytest.approx(1 / (2 * np.pi * 500.0), rel=0.15)
    assert res.warnings == []


@pytest.mark.parametrize("extra", [["excite.signal=prbs"],
                                   ["sim.drive=foc", "excite.signal=multisine"]])
def test_realistic_closed_loop_prbs_and_foc(extra):
    c_true, data = experiment(UNLIKE + REALISTIC + extra)
    res = identify(data, config.load())
    _within_targets(_errors(res, c_true.plant()))


def test_intervals_cover_the_truth_when_the_model_is_exact():
    # dead-time actuator (the fitted structure is exact), speed noise only, 8 independent
    # records: the 95 % intervals of J_drive, J_load, c_T must hold the truth in at least 19 of
    # the 24 cases (binomial: P(<= 18 of 24 | p = 0.95) = 0.6 %), the weights must be
    # calibrated (reduced chi2 near 1), and the widths must scale with the noise
    hits, widths = 0, []
    for seed in range(8):
        c, data = experiment(UNLIKE + ["sim.noise_std_rad_s=0.1", f"sim.seed={seed}",
                                       "excite.periods=5"])
        res = identify(data, config.load(overrides=["ident.dead_time=config"]))
        p = c.plant()
        hits += sum(res.ci95[k][0] <= getattr(p, k) <= res.ci95[k][1]
                    for k in ("J_drive", "J_load", "c_T"))
        assert 0.7 < res.fit["reduced_chi2"] < 1.5, res.fit["reduced_chi2"]
        widths.append(res.ci95["c_T"][1] / res.ci95["c_T"][0] - 1)
    assert hits >= 19, hits
    c, data = experiment(UNLIKE + ["sim.noise_std_rad_s=0.01", "excite.periods=5"])
    res = identify(data, config.load(overrides=["ident.dead_time=config"]))
    w_low = res.ci95["c_T"][1] / res.ci95["c_T"][0] - 1
    # the interval width is proportional to the noise: 10x less noise -> about 10x narrower
    assert 6 < np.median(widths) / w_low < 16


def test_identified_config_and_tune_set(realistic_multisine):
    c_true, data = realistic_multisine
    base = config.load()
    res = identify(data, base)
    ic = identified_config(base, res, data.fs)
    assert ic["plant"]["c_T"] == pytest.approx(res.plant.c_T)
    assert ic["control"]["dead_time"] == round(res.delay_s / data.Ts)
    s = tune_uncertainty(res, 10.0)
    # at least +-10 % (ident.tune_margin_pct) and covering the 95 % interval
    assert s["analysis.ratio_min"] <= min(0.9, res.ci95["J_load"][0] / res.plant.J_load)
    assert s["analysis.ratio_max"] >= max(1.1, res.ci95["J_load"][1] / res.plant.J_load)
    lo, one, hi = s["tune.c_T_scales"]
    assert lo <= 0.9 and one == 1.0 and hi >= 1.1
    # the design of the identified config is that of the identified plant
    d = ic.design()
    assert d.model.d == ic["control"]["dead_time"]
    # the true plant lies inside the suggested set
    tp = c_true.plant()
    a = ic["analysis"]
    assert a["ratio_min"] <= tp.J_load / res.plant.J_load <= a["ratio_max"]
    assert lo <= tp.c_T / res.plant.c_T <= hi


def test_time_refinement_keeps_the_estimate_within_the_targets(realistic_multisine):
    # ident.time_refinement: output error on the time data from the frequency-domain
    # estimate; it must lower the estimation-segment NRMSE it minimises and stay on target
    c_true, data = realistic_multisine
    res = identify(data, config.load(overrides=["ident.time_refinement=true"]))
    td = res.fit["time_refinement"]
    assert td["applied"] and td["nrmse_after"] <= td["nrmse_before"]
    _within_targets(_errors(res, c_true.plant()))
    for k in ("J_drive", "J_load", "c_T"):
        lo, hi = res.ci95[k]
        assert lo <= getattr(res.plant, k) <= hi
