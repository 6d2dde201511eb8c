"""Issue 14: pieces of the duel — PI candidates judged like the GPC, the duel spec, the
GPC's prefiltered reference — against independent computations."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from gpcdrive import config as cfg
from gpcdrive.tuner import pareto as pa
from gpcdrive.tuner.duel import duel_spec
from gpcdrive.tuner.evaluate import (
    PREFILTER_TOL,
    TuneProblem,
    analyse_design,
    pi_baseline_rst,
    prefiltered_steps,
)
from gpcdrive.tuner.pi_tune import PISpace, baseline_candidate, evaluate_pi, pi_overrides
from gpcdrive.tuner.spec import UncertaintySet

TS = 1 / 3000


@pytest.fixture(scope="module")
def ana():
    return TuneProblem(cfg.load().data, UncertaintySet(ratio_points=3), n_freq=128,
                       simulate=False)


def test_pi_baseline_candidate_is_judged_like_the_old_pi_baseline(ana):
    # two independent RST constructions of the untuned PI (pi_rst with T = 1 vs the filtered
    # pi_feedback_rst with all filters off) give the same figures over the set
    c = baseline_candidate(ana)
    r = evaluate_pi(c, ana)
    ref = analyse_design(pi_baseline_rst(ana), ana)
    for k in ("max_pole_magnitude_over_set", "min_damping_over_set", "S_un_peak_db",
              "S_yn_peak_db", "S_peak_db", "CS_peak_db"):
        assert math.isclose(r[k], ref[k], rel_tol=1e-9), k
    # for the PI (T = 1) the paper's forms equal the standard ones
    assert math.isclose(r["S_yn_peak_db"], r["S_peak_db"], abs_tol=1e-9)
    assert math.isclose(r["S_un_peak_db"], r["CS_peak_db"], abs_tol=1e-9)
    # the bandwidth rule (10 Hz, k_i = k_p ω_b / 2) is ratio 1 at 10 Hz
    assert math.isclose(c["bandwidth_hz"], cfg.load()["pi"]["bandwidth_hz"], rel_tol=1e-12)
    assert math.isclose(c["ki_ratio"], 1.0, rel_tol=1e-12)
    assert pi_overrides(c)["pi.kp"] == c["kp"]


def test_pi_space_round_trip(ana):
    sp = PISpace()
    rng = np.random.default_rng(0)
    for u in rng.random((20, sp.dim)):
        c = sp.from_unit(u, ana)
        c2 = sp.from_unit(sp.to_unit(c, ana), ana)
        for k, v in c.items():
            assert math.isclose(v, c2[k], rel_tol=1e-9, abs_tol=1e-12), k


def test_meeting_the_duel_spec_means_dominating_both_rivals(ana):
    a = {"settling_time_s": 0.20, "min_damping_over_set": 0.3, "peak_shaft_torque_Nm": 39.0,
         "S_un_peak_db": 24.0, "S_yn_peak_db": 2.5, "CS_peak_db": 24.0, "S_peak_db": 2.5}
    b = {"settling_time_s": 0.22, "min_damping_over_set": 0.8, "peak_shaft_torque_Nm": 23.5,
         "S_un_peak_db": 22.7, "S_yn_peak_db": 2.3, "CS_peak_db": 22.7, "S_peak_db": 2.3}
    for standard, keys in ((False, pa.DUEL_KEYS), (True, pa.STANDARD_KEYS)):
        sp = duel_spec(ana, [a, b], standard=standard)
        at_bounds = {"settling_time_s": sp.settling_time_s_max,
                     "min_damping_over_set": sp.zeta_min,
                     "peak_shaft_torque_Nm": sp.peak_shaft_torque_Nm_max,
                     "S_un_peak_db": sp.S_un_peak_db_max, "S_yn_peak_db": sp.S_yn_peak_db_max,
                     "CS_peak_db": sp.CS_peak_db_max, "S_peak_db": sp.S_peak_db_max}
        assert pa.dominates_all(at_bounds, a, keys) and pa.dominates_all(at_bounds, b, keys)
    sp = duel_spec(ana, [a, b])
    assert sp.settling_time_s_max == pytest.approx(0.20 - TS)  # one sample beyond the better
    assert sp.zeta_min == pytest.approx(0.805)


@pytest.mark.parametrize("f_hz", [2.0, 35.0])
def test_prefiltered_reference_equals_lfilter(f_hz):
    steps, w0, t_end = [[0.01, 50.0], [0.31, 40.0]], 40.0, 0.61
    out = prefiltered_steps(steps, w0, t_end, TS, f_hz)
    n = int(math.floor(t_end / TS + 1e-9)) + 1
    k = np.arange(n)
    raw = np.where(k >= math.ceil(0.31 / TS - 1e-9), 40.0,
                   np.where(k >= math.ceil(0.01 / TS - 1e-9), 50.0, 40.0))
    a = math.exp(-2 * math.pi * f_hz * TS)
    ref = 40.0 + lfilter([1 - a], [1, -a], raw - 40.0)
    # rebuild the piecewise-constant profile the kernel sees from the entries
    prof = np.full(n, w0)
    for t, v in out:
        prof[math.ceil(t / TS - 1e-9):] = v
    assert np.max(np.abs(prof - ref)) <= 1.01 * PREFILTER_TOL * 10.0
