"""Issue 8: each bound of the spec rejects a violating candidate with the right reason.

Every threshold is placed just below / just above a figure recomputed here independently of
the tuner (poles from hand-built characteristic polynomials, damping from ln z, sensitivities
from the polynomials on the unit circle, a separate simulate() call), so a wrong comparison,
a wrong worst case or a wrong reason name fails.
"""

import math

import numpy as np
import pytest

from gpcdrive import config as cfg
from gpcdrive.analysis.metrics import run_metrics
from gpcdrive.design.gpc import GPCSettings, design_gpc
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import discretize
from gpcdrive.tuner import (
    PAPER_OPERATING_POINT,
    SearchSpace,
    TuneProblem,
    TuneSpec,
    UncertaintySet,
    evaluate,
)

GOOD = {"Np": 100, "Nu": 3, "lam": 1.0, "delta": 1.0, "tau": 0.97, "T_order": 2}
NO_BOUNDS = dict(max_pole_magnitude=1.0, zeta_min=0.0, zeta_min_all_modes=0.0,
                 S_un_peak_db_max=None,
                 S_yn_peak_db_max=None, overshoot_pct_max=None, settling_time_s_max=None)
RATIOS = (0.5, 1.0, 1.5)


@pytest.fixture(scope="module")
def conf():
    return cfg.load()


def problem(conf, **spec):
    return TuneProblem(conf.data, UncertaintySet(ratio_points=3, backlash_deg=2.52),
                       TuneSpec(**{**NO_BOUNDS, **spec}), SearchSpace.paper_structure(),
                       n_freq=256,
                       hold_s=0.3)


def independent_analysis(cand, conf):
    """max |z|, resonant damping, S_un / S_yn grid peaks, damping of every complex pair, over
    RATIOS, without the tuner."""
    p, Ts = conf.plant(), conf.Ts
    des = design_gpc(discretize(p, Ts, 1),
                     GPCSettings(N_p=cand["Np"], N_u=cand["Nu"], lam=cand["lam"],
                                 delta=cand["delta"], tau=cand["tau"],
                                 T_order=cand["T_order"]), warn_unstable=False)
    R, S, T = des.rst.R, des.rst.S, des.T
    mags, zetas, sun, syn, zall = [], [], [], [], []
    f = np.geomspace(0.15, 1500.0, 256)  # the sensitivity grid: Nyquist/1e4 .. Nyquist
    z = np.exp(2j * np.pi * f * Ts)
    for r in RATIOS:
        pr = p.with_load_ratio(r)
        m = discretize(pr, Ts, 1)
        dA = np.convolve(m.A, [1.0, -1.0])
        P = np.zeros(max(len(R) + len(dA) - 1, len(S) + len(m.B) + 1))
        P[: len(R) + len(dA) - 1] += np.convolve(R, dA)
        BS = np.convolve(m.B, S)
        P[2 : 2 + len(BS)] += BS  # z^-(d+1) with d = 1
        poles = np.roots(P)
        mags.append(np.max(np.abs(poles)))
        s = np.log(poles[poles.imag > 1e-9].astype(complex)) / Ts
        zall.append(float(np.min(np.cos(np.angle(-s)))))  # zeta = cos of the angle to -Re
        zetas.append(float(-s[np.argmin(np.abs(s.imag / (2 * np.pi) - pr.resonance_hz))].real
                           / abs(s[np.argmin(np.abs(s.imag / (2 * np.pi) - pr.resonance_hz))])))

        def ev(c):
            return np.polyval(np.asarray(c)[::-1], 1 / z)

        Pz = ev(P)
        sun.append(np.max(20 * np.log10(np.abs(ev(T) * ev(S) * ev(m.A) / Pz))))
        syn.append(np.max(20 * np.log10(np.abs(ev(T) * ev(R) * ev(dA) / Pz))))
    return max(mags), min(zetas), max(sun), max(syn), min(zall)


def test_invalid_settings_rejected(conf):
    # Nu = 4 > N2 - N1 + 1 = 3 for Np = 3: the design must refuse (GPCSettings.horizons)
    r = evaluate({**GOOD, "Np": 3, "Nu": 4}, problem(conf))
    assert r["reasons"] == ["invalid_settings"] and not r["feasible"]


def test_paper_point_unstable_at_half_inertia(conf):
    # issue text: the paper's point loses stability at the low end of the range
    mp, *_ = independent_analysis(PAPER_OPERATING_POINT, conf)
    assert mp > 1.0
    r = evaluate(PAPER_OPERATING_POINT, problem(conf))
    assert "unstable" in r["reasons"] and r["stage"] == "analysis"
    assert r["max_pole_magnitude_over_set"] == pytest.approx(mp, abs=1e-9)
    assert "settling_time_s" not in r  # unstable candidates are not simulated


@pytest.mark.parametrize("key, reason, fig_index", [
    ("max_pole_magnitude", "pole_margin", 0),
    ("zeta_min", "damping", 1),
    ("S_un_peak_db_max", "noise_S_un", 2),
    ("S_yn_peak_db_max", "noise_S_yn", 3),
    ("zeta_min_all_modes", "damping_all_modes", 4),
])
def test_analysis_bounds(conf, key, reason, fig_index):
    value = independent_analysis(GOOD, conf)[fig_index]
    # pole magnitude is an upper bound, damping a lower bound, peaks upper bounds
    lower_bound = key.startswith("zeta_min")
    eps = 1e-6 if key in ("max_pole_magnitude", "zeta_min", "zeta_min_all_modes") else 1e-3
    violating = value + eps if lower_bound else value - eps
    meeting = value - eps if lower_bound else value + eps
    r_bad = evaluate(GOOD, problem(conf, **{key: violating}))
    r_ok = evaluate(GOOD, problem(conf, **{key: meeting}))
    assert reason in r_bad["reasons"] and not r_bad["feasible"]
    assert reason not in r_ok["reasons"]
    assert r_ok["feasible"], r_ok["reasons"]


@pytest.fixture(scope="module")
def good_sim_worst(conf):
    """Worst-case step figures of GOOD by direct simulate() calls (both steps, all plants)."""
    pr = problem(conf)
    des = design_gpc(conf.model(), GPCSettings(N_p=100, N_u=3, lam=1.0, delta=1.0, tau=0.97,
                                               T_order=2), warn_unstable=False)
    w0 = conf["sim"]["w0"]
    worst = {"overshoot_pct": 0.0, "settling_time_s": 0.0, "peak_shaft_torque_Nm": 0.0,
             "peak_current_A": 0.0}
    for r, bl in [(x, 0.0) for x in RATIOS] + [(1.0, 2.52)]:
        c = conf.with_overrides({"sim.J_load_ratio": r, "plant.backlash_deg": bl,
                                 "sim.steps": [[0.01, w0 + 10.0], [0.31, w0]],
                                 "sim.t_end": 0.61})
        m = run_metrics(c.simulate(des))
        for s in m["steps"]:
            worst["overshoot_pct"] = max(worst["overshoot_pct"], s["overshoot_pct"])
            st = math.inf if s["settling_time_s"] is None else s["settling_time_s"]
            worst["settling_time_s"] = max(worst["settling_time_s"], st)
        worst["peak_shaft_torque_Nm"] = max(worst["peak_shaft_torque_Nm"],
                                            m["run_peak_shaft_torque_Nm"])
        worst["peak_current_A"] = max(worst["peak_current_A"], m["run_peak_current_A"])
    assert pr.scenario()["sim.steps"] == [[0.01, w0 + 10.0], [0.31, w0]]
    return worst


@pytest.mark.parametrize("key, reason, fig", [
    ("overshoot_pct_max", "overshoot", "overshoot_pct"),
    ("settling_time_s_max", "settling_time", "settling_time_s"),
    ("peak_shaft_torque_Nm_max", "shaft_torque", "peak_shaft_torque_Nm"),
    ("peak_current_A_max", "current", "peak_current_A"),
])
def test_simulation_bounds(conf, good_sim_worst, key, reason, fig):
    value = good_sim_worst[fig]
    assert math.isfinite(value) and value > 0
    r_bad = evaluate(GOOD, problem(conf, **{key: value * (1 - 1e-6)}))
    r_ok = evaluate(GOOD, problem(conf, **{key: value * (1 + 1e-6)}))
    assert r_bad["stage"] == "simulation"
    assert r_bad[fig] == pytest.approx(value, rel=1e-12)
    assert reason in r_bad["reasons"] and not r_bad["feasible"]
    assert r_ok["feasible"], r_ok["reasons"]


def test_slow_design_fails_in_simulation_only(conf):
    # On 0.8..1.5 the paper's point is stable (|z| < 1) but so slow that the 10 rad/s step is
    # not within 2 % after 0.3 s: the analysis passes, the runs reject it as never settled
    # (the simulation's verdict counts a slow, converging loop as stable).
    pr = TuneProblem(conf.data, UncertaintySet(0.8, 1.5, 3, backlash_deg=0.0),
                     TuneSpec(**{**NO_BOUNDS, "settling_time_s_max": 0.25}),
                     SearchSpace.paper_structure(),
                     n_freq=128)
    r = evaluate(PAPER_OPERATING_POINT, pr)
    assert r["max_pole_magnitude_over_set"] < 1.0
    assert r["stage"] == "simulation"
    assert r["reasons"] == ["settling_time"]
    assert r["settling_time_s"] == math.inf and r["sim_stable"]


def test_sim_unstable_reason():
    # the verdict of the runs maps to its own reason, checked before the step figures
    fig = {"sim_stable": False, "overshoot_pct": 1.0, "settling_time_s": 0.1,
           "peak_shaft_torque_Nm": 1.0, "peak_current_A": 1.0}
    assert TuneSpec().simulation_violations(fig) == ["sim_unstable"]
    assert TuneSpec().simulation_violations({**fig, "sim_stable": True}) == []


def test_spec_validation():
    with pytest.raises(ParameterError, match="tune.max_pole_magnitude"):
        TuneSpec(max_pole_magnitude=1.2)
    with pytest.raises(ParameterError, match="tune.zeta_min"):
        TuneSpec(zeta_min=1.0)
    with pytest.raises(ParameterError, match="ratio_max"):
        UncertaintySet(ratio_min=1.5, ratio_max=0.5)
    with pytest.raises(ParameterError, match="tune.tau_max"):
        SearchSpace(tau_max=1.0)
    with pytest.raises(ParameterError, match="tune.Np_max"):
        SearchSpace(Np_min=100, Np_max=50)


def test_uncertainty_set_members(plant):
    u = UncertaintySet(0.5, 1.5, 3, c_T_scales=(0.9, 1.1), extra_dead_times=1,
                       backlash_deg=2.52)
    lin = u.linear_cases(plant, 1)
    assert len(lin) == 3 * 2 * 1 * 2  # ratios × c_T scales × d_T scales × dead times
    assert {c.dead_time for c in lin} == {1, 2}
    assert {round(c.params.J_load / plant.J_load, 12) for c in lin} == {0.5, 1.0, 1.5}
    assert {round(c.params.c_T / plant.c_T, 12) for c in lin} == {0.9, 1.1}
    sims = u.simulation_cases(plant, 1)
    assert len(sims) == len(lin) + 1 and sims[-1].backlash_deg == 2.52
    assert sims[-1].params == plant


def test_objective_selection(conf):
    # the objective is the chosen worst-case figure (sign -1 for damping: maximised) plus the
    # 1e-6 tie-break on the S_un peak (dB) — or on the settling time (ms) for the S_un objective
    base = problem(conf)
    r = evaluate(GOOD, base)
    assert r["feasible"]
    for name, key, sign in (("settling_time_s", "settling_time_s", 1),
                            ("peak_shaft_torque_Nm", "peak_shaft_torque_Nm", 1),
                            ("damping", "min_damping_all_modes_over_set", -1)):
        pr = TuneProblem(conf.data, base.uncertainty, base.spec, base.space, base.n_freq,
                         objective=name)
        ob = evaluate(GOOD, pr)["objective"]
        assert ob == pytest.approx(sign * r[key] + 1e-6 * r["S_un_peak_db"], abs=1e-12)
    pr = TuneProblem(conf.data, base.uncertainty, base.spec, base.space, base.n_freq,
                     objective="S_un_peak_db")
    assert evaluate(GOOD, pr)["objective"] == pytest.approx(
        r["S_un_peak_db"] + 1e-3 * r["settling_time_s"], abs=1e-12)
    with pytest.raises(ParameterError, match="tune.objective"):
        TuneProblem(conf.data, objective="speed")
