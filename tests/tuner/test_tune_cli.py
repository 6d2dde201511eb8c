"""Issue 8: ``gpcdrive tune`` — JSON keys, --out files, bad input exit 2 with one line."""

import json

import numpy as np
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

import gpcdrive as g
from gpcdrive import config as cfg
from gpcdrive.cli.main import cli
from gpcdrive.report.tune_report import verdict_text

TINY = ["--set", "tune.samples=16", "--set", "tune.refine_budget=6", "--set",
        "tune.refine_starts=1", "--set", "tune.ratio_points=2", "--set",
        "analysis.ratio_points=3", "--set", "tune.Np_max=120", "--set", "tune.freq_points=64",
        "--set", "tune.S_un_peak_db_max=80", "--set", "tune.S_yn_peak_db_max=40",
        "--set", "tune.zeta_min=0.05", "--set", "tune.max_pareto=2", "--set",
        "tune.pi_samples=16", "--set", "tune.pi_refine_budget=8", "--set",
        "tune.duel_budget=6", "--workers", "1"]

REQUIRED = ("settings", "max_pole_magnitude_over_set", "min_damping_over_set", "overshoot_pct",
            "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A")


@pytest.fixture(scope="module")
def json_run():
    r = CliRunner().invoke(cli, ["tune", "--json", *TINY])
    return r


def test_json_keys(json_run):
    assert json_run.exit_code in (0, 1), json_run.output
    d = json.loads(json_run.stdout)
    for k in REQUIRED:
        assert k in d
    for k in ("pareto", "rejected_regions", "candidates_evaluated", "wall_time_s",
              "paper_operating_point", "pi_baseline", "found"):
        assert k in d
    assert set(d["settings"]) >= {"Np", "Nu", "lam", "delta", "tau", "T_order", "T", "N1",
                                  "N2"}
    assert (json_run.exit_code == 0) == d["found"]
    assert d["candidates_evaluated"] >= 16
    # issue 14: the tuned PI with the GPC's figure keys plus its parameters, the verdict and
    # the two fronts
    for name in ("pi_tuned", "pi_baseline"):
        for k in (*REQUIRED[1:], "S_un_peak_db", "S_yn_peak_db"):
            assert k in d[name]
        assert {"kp", "ki", "lowpass_hz", "notch_hz", "prefilter_hz"} <= set(
            d[name]["parameters"])
    assert isinstance(d["dominates_pi"], bool)
    assert set(d["fronts"]) >= {"keys", "gpc", "pi"} and d["fronts"]["pi"]
    # dominates_pi is what the printed figures say: better on all five than both PIs
    keys = [("settling_time_s", 1), ("min_damping_over_set", -1), ("peak_shaft_torque_Nm", 1),
            ("S_un_peak_db", 1), ("S_yn_peak_db", 1)]
    assert d["dominates_pi"] == all(s * d[k] < s * d[p][k] for k, s in keys
                                    for p in ("pi_tuned", "pi_baseline"))
    # ... and so is every "stays ahead" of the verdict: exactly the figures where the PI's
    # printed value is better or equal, with the printed difference
    text = verdict_text(d)
    for p in ("pi_tuned", "pi_baseline"):
        ahead = [k for k, s in keys if not s * d[k] < s * d[p][k]]
        assert d["duel"]["rivals"][p]["ahead"] == ahead
        for k, s in keys:
            assert np.isclose(d["duel"]["rivals"][p]["margins"][k], s * (d[p][k] - d[k]))
    assert ("DOMINATES" in text) == d["dominates_pi"]
    cross = d["fronts_cross_check"]
    assert cross["pi_members_beaten_by_a_gpc"] <= cross["pi_verified"]


def test_out_writes_report(tmp_path):
    out = tmp_path / "t"
    r = CliRunner().invoke(cli, ["tune", "--quiet", "--out", str(out), *TINY])
    assert r.exit_code in (0, 1), r.output
    for name in ("tune.json", "report.html", "pareto.png", "responses.png", "robustness.png",
                 "pareto.csv", "tuned.toml", "fronts.png", "duel.png"):
        assert (out / name).stat().st_size > 0
    html = (out / "report.html").read_text()
    assert "paper operating point" in html and "PI baseline" in html and "tuned PI" in html
    assert "The duel" in html
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize("args, field", [
    (["--set", "tune.tau_max=1.5"], "tune.tau_max"),
    (["--set", "tune.Np_min=700"], "tune.Np_max"),
    (["--set", "tune.samples=0"], "tune.samples"),
    (["--set", "tune.max_pole_magnitude=1.1"], "tune.max_pole_magnitude"),
    (["--set", "tune.c_T_scales=[]"], "tune.c_T_scales"),
    (["--set", "tune.sampels=5"], "tune.samples"),  # misspelt: did-you-mean names it
    (["--workers", "0"], "--workers"),
])
def test_bad_input_exit_2(args, field):
    assert_bad_input(CliRunner().invoke(cli, ["tune", *args]), field)


def test_tuned_config_reproduces_the_tuned_design(tmp_path):
    # tuned.toml is a complete config, and tune.json's "settings" a complete description of
    # the chosen GPC: designing from the explicit T, N1, N2, Nu and the λ / δ numbers or lists
    # alone (no search parameters) gives the same closed-loop poles as tuned.toml's design
    out = tmp_path / "t"
    r = CliRunner().invoke(cli, ["tune", "--quiet", "--out", str(out), *TINY])
    assert r.exit_code in (0, 1), r.output
    s = json.loads((out / "tune.json").read_text())["settings"]
    c = cfg.load(out / "tuned.toml")
    assert (c["gpc"]["Np"], c["gpc"]["Nu"]) == (s["Np"], s["Nu"])
    d = c.design(warn_unstable=False)
    model = g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1)
    ref = g.design_gpc(model, g.GPCSettings(N_p=s["Np"], N_u=s["Nu"], lam=s["lam"],
                                            delta=s["delta"], T=tuple(s["T"]), N1=s["N1"],
                                            N2=s["N2"]), warn_unstable=False)
    assert np.allclose(np.sort(np.abs(d.rst.poles())), np.sort(np.abs(ref.rst.poles())))
    assert np.allclose(d.T, s["T"]) and (d.N1, d.N2) == (s["N1"], s["N2"])
