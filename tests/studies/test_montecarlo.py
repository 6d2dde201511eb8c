"""Monte-Carlo study: reproducible draws independent of chunking, Wilson intervals against
scipy, the stability verdict against an independent pole computation, influence index on a
case with a known answer, the CLI's outputs and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner
from scipy.stats import binomtest

import gpcdrive.config as cfg
from gpcdrive.cli.main import cli
from gpcdrive.exec import LocalExecutor, run_study
from gpcdrive.plant.discrete import discretize
from gpcdrive.studies.montecarlo import (
    METRICS,
    PARAMS,
    MonteCarloSummary,
    distributions,
    draw,
    montecarlo_study,
    scenario_overrides,
    wilson_interval,
)

SHORT = ["sim.t_end=0.06", "sim.steps=[[0.005, 41.0], [0.035, 40.0]]", "gpc.Np=300"]
FIXED = ["montecarlo.c_T_ratio=1.0", "montecarlo.d_T_ratio=1.0",
         "montecarlo.extra_dead_time_max=0", "montecarlo.backlash_deg=0.0",
         "montecarlo.friction_coulomb_Nm=0.0", "montecarlo.friction_viscous_Nms=0.0",
         "montecarlo.noise_std_rad_s=0.0"]


@pytest.mark.parametrize("k,n", [(0, 10), (3, 10), (10, 10), (17, 400), (1, 10**6)])
def test_wilson_interval_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)


def test_draws_depend_only_on_seed_and_index():
    c = cfg.load(overrides=SHORT)
    a = list(run_study(montecarlo_study(c, n=5, chunk_size=2), LocalExecutor(1)).rows())
    b = list(run_study(montecarlo_study(c, n=9, chunk_size=4), LocalExecutor(1)).rows())
    assert a == b[:5]  # chunking and study size change nothing
    d = distributions(c["montecarlo"])
    assert draw(d, 1, 3) != draw(d, 0, 3)
    for r in b:
        for k in PARAMS:
            lo, hi = d[k]
            assert lo <= r[k] <= hi


def test_row_is_the_direct_simulation_of_the_drawn_plant():
    c = cfg.load(overrides=SHORT)
    st = montecarlo_study(c, n=3, chunk_size=3)
    row = list(run_study(st, LocalExecutor(1)).rows())[2]
    p = draw(distributions(c["montecarlo"]), c["montecarlo"]["seed"], 2)
    real = c.with_overrides(scenario_overrides(c.data, p))
    m = real.simulate(c.design(warn_unstable=False)).metrics()  # nominal design, real plant
    assert row["stable"] == m["stable"]
    assert row["peak_current_A"] == m["run_peak_current_A"]
    assert row["peak_shaft_torque_Nm"] == m["run_peak_shaft_torque_Nm"]


def test_verdict_follows_the_closed_loop_poles_of_the_drawn_plant():
    # the paper's design loses stability below a J_load ratio of about 0.67 (README); with
    # every other parameter fixed at nominal, J_load ratio 0.55 must be unstable in every run
    c = cfg.load(overrides=[*SHORT, "gpc.Np=600", *FIXED, "montecarlo.J_load_ratio=0.55"])
    rows = list(run_study(montecarlo_study(c, n=4), LocalExecutor(1)).rows())
    d = c.design(warn_unstable=False)
    mag = d.rst.max_pole_magnitude(discretize(c.plant().with_load_ratio(0.55), c.Ts, 1))
    assert mag > 1.0  # independent: poles of R ΔA + z^-2 B S for the real plant
    assert all(not r["stable"] and "unstable" in r["violations"] for r in rows)
    assert all(r["max_pole_magnitude"] == pytest.approx(mag, rel=1e-12) for r in rows)
    s = MonteCarloSummary(distributions(c["montecarlo"]))
    s.add_all(rows)
    p = s.result()["probabilities"]["unstable"]
    assert p["count"] == 4 and p["ci95"] == list(wilson_interval(4, 4))


def test_influence_index_is_one_for_a_parameter_that_decides_failure():
    dist = {k: (0.0, 1.0) for k in PARAMS}
    dist["J_load_ratio"] = (0.5, 1.5)
    rng = np.random.default_rng(0)
    rows = []
    for i in range(2000):
        p = {k: float(rng.uniform(*dist[k])) for k in PARAMS}
        fail = p["J_load_ratio"] < 0.7  # exactly bins 0 and 1 of 10 over [0.5, 1.5]
        rows.append({"index": i, **p, "stable": not fail,
                     "violations": ["unstable"] if fail else [],
                     **{k: 0.5 for k in METRICS}})
    s = MonteCarloSummary(dist)
    s.add_all(rows)
    r = s.result()
    # every bin is pure, so the between-bin variance is the whole variance: index 1
    assert r["influence"]["J_load_ratio"] == pytest.approx(1.0, abs=1e-12)
    assert r["most_influential"][0] == "J_load_ratio"
    assert max(v for k, v in r["influence"].items() if k != "J_load_ratio") < 0.05
    assert r["worst_cases"]["max_pole_magnitude"][0]["index"] == 0  # ties: lowest index


def test_cli_json_and_files(tmp_path):
    sets = [a for s in SHORT for a in ("--set", s)]
    out = tmp_path / "mc"
    r = CliRunner().invoke(cli, ["montecarlo", *sets, "--n", "12", "--workers", "2",
                                 "--json", "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["n"] == 12 and set(s["probabilities"]) == {"unstable", "overshoot", "settling",
                                                         "shaft_torque", "current",
                                                         "any_failure"}
    for v in s["probabilities"].values():
        assert v["ci95"][0] <= v["p"] <= v["ci95"][1]
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 13 and lines[0].startswith("index [-],J_load_ratio [-],")
    for name in ("histograms.png", "failure_map.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "montecarlo.json").read_text())["probabilities"] == \
        s["probabilities"]
    # a rerun into the same folder resumes every chunk and reports the same numbers
    r2 = CliRunner().invoke(cli, ["montecarlo", *sets, "--n", "12", "--json", "--out",
                                  str(out)])
    s2 = json.loads(r2.stdout)
    assert s2["run"]["resumed_chunks"] == s2["run"]["chunks"]
    assert s2["probabilities"] == s["probabilities"]


@pytest.mark.parametrize("args,needle", [
    (["--n", "0"], "--n"),
    (["--workers", "0"], "--workers"),
    (["--set", "montecarlo.c_T_ratio=[1.2, 0.8]"], "montecarlo.c_T_ratio"),
    (["--set", "montecarlo.J_load_ratio=[0.0, 1.0]"], "montecarlo.J_load_ratio"),
    (["--scheduler", "nohost"], "--scheduler"),
])
def test_cli_bad_input(args, needle):
    assert_bad_input(CliRunner().invoke(cli, ["montecarlo", "--n", "4", *args]), needle)


def test_pi_keeps_its_nominal_gains_on_every_drawn_plant():
    c = cfg.load(overrides=[*SHORT, "montecarlo.extra_dead_time_max=2"])
    st = montecarlo_study(c, n=6, controller="pi", chunk_size=3)
    nominal = c.with_overrides({"sim.controller": "pi"})
    kp, ki = nominal.pi_gains()
    pi = st.payload["base"]["pi"]
    assert (pi["tuning"], pi["kp"], pi["ki"]) == ("explicit", kp, ki)
    rows = list(run_study(st, LocalExecutor(1)).rows())
    assert {r["extra_dead_time"] for r in rows} <= {0, 1, 2}
    # a drawn row is the direct run of that plant with the nominal PI gains
    p = draw(distributions(c["montecarlo"]), c["montecarlo"]["seed"], 4)
    real = nominal.with_overrides({**scenario_overrides(nominal.data, p), "pi.tuning":
                                   "explicit", "pi.kp": kp, "pi.ki": ki})
    m = real.simulate().metrics()
    assert rows[4]["stable"] == m["stable"]
    assert rows[4]["max_pole_magnitude"] == m["max_pole_magnitude"]
    assert rows[4]["peak_current_A"] == m["run_peak_current_A"]
