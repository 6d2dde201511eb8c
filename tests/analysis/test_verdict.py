"""The run verdict (issue #11 §1): ``stable`` = linear poles of the simulated loop ∧ the
simulation's evidence, in simulate, sweep, reproduce, JSON and CSV; worst-over-steps figures."""

import csv
import json
import math

import numpy as np
import pytest
import scipy.signal as ss
from click.testing import CliRunner

import gpcdrive.config as cfg
from gpcdrive.analysis.metrics import WORST_KEYS, run_metrics, step_metrics
from gpcdrive.analysis.verdict import divergence_time_s, settling_text, stability_verdict
from gpcdrive.cli.main import cli
from gpcdrive.plant.discrete import discretize_with_current_lag
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim.result import SimulationResult

TS = 1 / 3000


# ---- the linear model of the simulated loop --------------------------------------------------


def test_current_lag_model_equals_scipy_zoh():
    # independent: scipy's ZOH of k_T G(s) / (1 + s tau) (numerator carries the ZOH delay)
    p = TwoMassParams.kiel2010()
    tau = 1 / (2 * math.pi * 500.0)
    m = discretize_with_current_lag(p, TS, 2, tau)
    num, den = p.tf_coefficients()
    nd, dd, _ = ss.cont2discrete((num, np.polymul(den, [tau, 1.0])), TS, "zoh")
    np.testing.assert_allclose(m.A, dd, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m.B, np.ravel(nd)[1:], rtol=1e-7, atol=1e-12)
    assert m.d == 2


def _control_max_pole(rst, model) -> float:
    """Closed-loop poles by python-control: C = S/(R Δ) in negative feedback with G."""
    import control  # noqa: PLC0415

    def tf(num, den):  # ascending powers of z^-1 -> python-control (descending powers of z)
        n = max(len(num), len(den))
        return control.tf(np.pad(num, (0, n - len(num))), np.pad(den, (0, n - len(den))), TS)

    G = tf(model.num, model.A)
    C = tf(rst.S, np.convolve(rst.R, [1.0, -1.0]))
    return float(np.max(np.abs(control.poles(control.feedback(C * G, 1)))))


@pytest.mark.parametrize("over", [
    [],                                                  # nominal: the design model itself
    ["sim.J_load_ratio=0.6"],                            # README: unstable below ~0.67
    ["sim.current_loop=first_order", "sim.current_bandwidth_hz=150"],
    ["sim.controller=pi"],
])
def test_simulated_loop_poles_cross_checked_with_python_control(over):
    c = cfg.load(overrides=["sim.t_end=0.02", "sim.steps=[[0.005, 40.5]]", *over])
    r = c.simulate()
    from gpcdrive.sim.linear import linear_loop  # noqa: PLC0415

    params = c.plant().with_load_ratio(c["sim"]["J_load_ratio"])
    rst, model = linear_loop(params, c.controller(), c.scenario())
    assert r.linear_max_pole_magnitude == pytest.approx(rst.max_pole_magnitude(model), rel=1e-12)
    assert r.linear_max_pole_magnitude == pytest.approx(_control_max_pole(rst, model), abs=1e-6)
    if not over:  # the simulated loop of the nominal preset is the design's loop
        d = c.design()
        assert r.linear_max_pole_magnitude == pytest.approx(d.rst.max_pole_magnitude(),
                                                            rel=1e-12)
    if over == ["sim.J_load_ratio=0.6"]:
        assert r.linear_max_pole_magnitude > 1.0


# ---- the verdict -----------------------------------------------------------------------------


def test_verdict_truth_table():
    both = stability_verdict(0.999, True, TS, 2.0)
    assert both["stable"] and both["stability_reason"].startswith("stable:")
    lin_bad = stability_verdict(1.000056, True, TS, 0.3)
    assert not lin_bad["stable"] and lin_bad["simulation_stable"]
    assert "too short" in lin_bad["stability_reason"]
    # a window of many e-fold times (5.9 s each) is not "too short": the words say so
    long_run = stability_verdict(1.000056, True, TS, 60.0)
    assert not long_run["stable"] and "too short" not in long_run["stability_reason"]
    assert "although the 60 s simulation converges" in long_run["stability_reason"]
    sim_bad = stability_verdict(0.999, False, TS, 2.0, "no convergence after the step at 1 s")
    assert not sim_bad["stable"] and sim_bad["linear_stable"]
    assert "no convergence after the step at 1 s" in sim_bad["stability_reason"]
    assert not stability_verdict(1.2, False, TS, 2.0)["stable"]
    assert settling_text(None, 0.3) == "not settled within 0.3 s"
    assert settling_text(0.0123, 1.0) == "12.3 ms"
    unknown = stability_verdict(None, True, TS, 2.0)
    assert unknown["stable"] and unknown["linear_stable"] is None
    # e-fold time of |z|^k: Ts / ln|z| (1 / ln(1.000056) = 17857.6 samples = 5.95 s)
    assert divergence_time_s(1.000056, TS) == pytest.approx(TS / math.log(1.000056))


def test_worst_over_steps_and_words_for_unsettled():
    # two first-order steps with known answers: 40 -> 50 (tau 10 ms, settles) at t = 0,
    # 50 -> 30 at t = 0.2 s (tau 0.2 s: not settled within its 0.2 s window)
    t = np.arange(0, 0.4, 1e-4)
    w = np.where(t < 0.2, 50 - 10 * np.exp(-t / 0.01), 30 + 20 * np.exp(-(t - 0.2) / 0.2))
    w_ref = np.where(t < 0.2, 50.0, 30.0)
    per = step_metrics(t, w_ref, w, 0 * t, 0 * t, [[0.0, 50.0], [0.2, 30.0]], 40.0)
    assert per[0]["settling_time_s"] == pytest.approx(0.01 * math.log(50), abs=2e-4)
    assert per[1]["settling_time_s"] is None
    assert per[1]["settling_text"] == "not settled within 0.2 s"
    res = SimulationResult(t, w_ref, w, w, w, 0 * t, 0 * t, 0 * t, Ts=1e-4,
                           config={"sim": {"steps": [[0.0, 50.0], [0.2, 30.0]], "w0": 40.0}},
                           linear_max_pole_magnitude=0.9)
    m = run_metrics(res)
    assert set(WORST_KEYS) <= set(m)
    assert m["worst_settling_time_s"] is None and not m["settled"]
    assert m["worst_settling_text"] == "not settled within 0.2 s (step at 0.2 s)"
    assert m["worst_iae"] == max(s["iae"] for s in per)
    assert m["worst_final_speed_error"] == per[1]["final_speed_error"]  # largest magnitude
    assert m["overshoot_pct"] == per[0]["overshoot_pct"]  # un-prefixed: the first step
    # the second window still decays: converging, and the poles say stable
    assert m["stable"] and m["simulation_stable"] and m["linear_stable"]


# ---- the commands at N_p = 200 (max |z| = 1.000056) -----------------------------------------


def test_simulate_np200_require_stable_fails_with_the_default_window():
    d = cfg.load(overrides=["gpc.Np=200"]).design(warn_unstable=False)
    r = CliRunner().invoke(cli, ["simulate", "--set", "gpc.Np=200", "--require-stable",
                                 "--json"])
    assert r.exit_code == 1, r.output
    m = json.loads(r.stdout)
    assert m["stable"] is False and m["linear_stable"] is False
    assert m["max_pole_magnitude"] == pytest.approx(d.rst.max_pole_magnitude(), rel=1e-12)
    assert m["max_pole_magnitude"] > 1.0
    assert all(s["stable"] is False for s in m["steps"])  # no step contradicts the run
    assert "max |z| = 1.000056" in m["stability_reason"]
    # the default scenario is the paper's Fig. 7 run
    assert m["steps"][0]["t_step_s"] == 0.02 and m["steps"][1]["t_step_s"] == 1.02


def test_simulate_short_window_linear_evidence_wins():
    # 0.1 s is far shorter than the e-fold time (≈ 6 s): the window alone looks calm
    r = CliRunner().invoke(cli, ["simulate", "--set", "gpc.Np=200", "--set", "sim.t_end=0.1",
                                 "--set", "sim.steps=[[0.01, 40.5]]", "--require-stable"])
    assert r.exit_code == 1, r.output
    assert "NOT stable" in r.stdout and "max |z| = 1.000056" in r.stdout


def test_readme_backlash_run_reports_a_settling_time():
    r = CliRunner().invoke(cli, ["simulate", "--set", "plant.backlash_deg=2.52", "--json"])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["stable"] is True
    assert m["settling_time_s"] is not None and 0 < m["settling_time_s"] < 1.0
    assert m["worst_settling_time_s"] == max(s["settling_time_s"] for s in m["steps"])


def test_sweep_np200_not_stable_in_table_json_and_csv(tmp_path):
    args = ["sweep", "--grid", "gpc.Np=200,600", "--workers", "1"]
    r = CliRunner().invoke(cli, [*args, "--json"])
    assert r.exit_code == 0, r.output
    rows = {row["gpc.Np"]: row for row in json.loads(r.stdout)}
    assert rows[200]["stable"] is False and rows[200]["max_pole_magnitude"] > 1.0
    assert rows[600]["stable"] is True and rows[600]["max_pole_magnitude"] < 1.0
    r = CliRunner().invoke(cli, [*args, "--out", str(tmp_path / "s"), "--quiet"])
    assert r.exit_code == 0, r.output
    with open(tmp_path / "s" / "sweep.csv") as f:
        got = {int(row["gpc.Np [samples]"]): row for row in csv.DictReader(f)}
    assert got[200]["stable [-]"] == "False" and float(got[200]["max_pole_magnitude [-]"]) > 1.0
    r = CliRunner().invoke(cli, args)
    table = r.stdout.splitlines()
    assert "max |z|" in table[0]
    assert table[1].split()[0] == "200" and table[1].split()[-1] == "no"
    assert any(ln.startswith("gpc.Np=200: NOT stable") for ln in table)


def test_reproduce_fig7_claim_at_np200_is_not_reproduced():
    from gpcdrive.report.reproduce import stage_backlash  # noqa: PLC0415

    st = stage_backlash(cfg.load(overrides=["gpc.Np=200"]))
    claim = st.claims[0]
    assert claim.verdict == "not reproduced"
    assert "NOT stable" in claim.evidence
    assert st.summary["backlash"]["stable"] is False


@pytest.mark.parametrize("over,stable", [
    (["gpc.Np=200"], True),                           # the dead-time model alone says 1.000056
    (["gpc.Np=200", "sim.J_load_ratio=0.6"], False),
])
def test_foc_linear_approximation_agrees_with_a_long_foc_run(over, stable):
    # 20 s ≫ the e-fold times of the modes in question (0.35 s and more): the simulation's own
    # evidence is conclusive here, so the linear approximation of the drive must agree with it
    c = cfg.load(overrides=["sim.drive=foc", "sim.t_end=20", "sim.steps=[[0.02, 41.0]]", *over])
    m = c.simulate().metrics()
    assert m["simulation_stable"] is stable
    assert m["linear_stable"] is stable and m["stable"] is stable


def test_analyze_text_aligned_with_units_limits_and_margins():
    r = CliRunner().invoke(cli, ["analyze"])
    assert r.exit_code == 0, r.output
    s = json.loads(CliRunner().invoke(cli, ["analyze", "--json"]).stdout)
    lines = r.stdout.splitlines()
    # the J_load table: every row's right edge of "max |z|" under the header's
    h = next(i for i, ln in enumerate(lines) if ln.strip().startswith("J_load ratio"))
    edge = lines[h].index("max |z|") + len("max |z|")
    for ln in lines[h + 1:h + 1 + len(s["robustness"]["ratios"])]:
        assert ln[:edge].rstrip()[-1].isdigit() and ln[edge] == " "
    assert "dB (A per rad/s)" in next(ln for ln in lines if ln.strip().startswith("S_un"))
    # d_T is stable over the whole search range [0.25, 4]: both ends are search limits
    d_T = next(ln for ln in lines if ln.strip().startswith("d_T"))
    assert "≤ 0.25 (search limit)" in d_T and "≥ 4 (search limit)" in d_T
    # the small c_T margin in words, from the bisected boundary of the JSON
    hi = s["parameters"]["c_T"]["max_stable_ratio"]
    assert hi < 1.2
    words = next(ln for ln in lines if ln.startswith("small margins"))
    assert f"+{(hi - 1) * 100:.2g} % c_T" in words
    if s["parameters"]["dead_time"]["max_stable"] == s["parameters"]["dead_time"]["nominal"]:
        assert "one more sample of dead time" in words


def test_tune_text_says_not_settled_in_words():
    from gpcdrive.cli.tune import _settling  # noqa: PLC0415

    assert _settling(math.inf) == "not settled within the hold time (tune.hold_s)"
    assert _settling(0.1757) == "175.7 ms"
