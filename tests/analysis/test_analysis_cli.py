"""``gpcdrive analyze``: the JSON keys of the issue, consistency with the library, files, errors."""

import csv
import io
import json

import numpy as np
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

from gpcdrive import config as cfg
from gpcdrive.analysis.robustness import load_ratio_sweep
from gpcdrive.analysis.sensitivity import sensitivities
from gpcdrive.cli.main import cli

FAST = ["--set", "analysis.freq_points=400"]


def _run(*args):
    return CliRunner().invoke(cli, ["analyze", *FAST, *args])


@pytest.fixture(scope="module")
def out_json():
    r = _run("--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_json_keys_of_the_issue(out_json):
    rob = out_json["robustness"]
    for k in ("ratios", "max_pole_magnitude", "stable", "min_stable_ratio", "max_stable_ratio"):
        assert k in rob
    assert len(rob["ratios"]) == len(rob["max_pole_magnitude"]) == len(rob["stable"]) == 11
    assert rob["ratios"][0] == 0.5 and rob["ratios"][-1] == 1.5   # [analysis] defaults
    for name in ("S_G", "S_un", "S_yn", "S", "T_comp", "CS"):
        assert set(out_json["sensitivity"][name]) == {"peak_db", "peak_hz", "nyquist_db"}


def test_json_matches_library(out_json):
    c = cfg.load(overrides=["analysis.freq_points=400"])
    d = c.design()
    sens = sensitivities(d.rst, n_freq=400).summary()
    for name, v in sens.items():
        assert out_json["sensitivity"][name]["peak_db"] == pytest.approx(v["peak_db"], rel=1e-12)
    rob = load_ratio_sweep(d, c.plant(), np.linspace(0.5, 1.5, 11), n_freq=400)
    np.testing.assert_allclose(out_json["robustness"]["max_pole_magnitude"],
                               rob.max_pole_magnitude, rtol=1e-14)
    # the bisected boundary lies between an unstable and a stable grid point
    r = out_json["robustness"]
    ratios, stable = np.array(r["ratios"]), np.array(r["stable"])
    if not stable.all():
        assert ratios[~stable & (ratios < 1)].max() < r["min_stable_ratio"]
        assert r["min_stable_ratio"] <= ratios[stable & (ratios < 1)].min()
        assert r["min_boundary_found"]


def test_out_dir_files(tmp_path):
    r = _run("--out", str(tmp_path), "--tune", "Nu=1,2", "--quiet")
    assert r.exit_code == 0, r.output
    names = {p.name for p in tmp_path.iterdir()}
    for f in ("sensitivity.csv", "robustness.csv", "poles.csv", "pole_map.png",
              "critical_poles.png", "sensitivity_T_orders.png", "sensitivity_standard.png",
              "tuning_Nu.csv", "tuning_Nu.png"):
        assert f in names
    assert not [n for n in names if n.startswith(".")]  # no temporary files left
    assert (tmp_path / "pole_map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.reader(io.StringIO((tmp_path / "robustness.csv").read_text())))
    assert rows[0][:3] == ["ratio [-]", "max_pole_magnitude [-]", "stable [-]"] and len(rows) == 12
    sens = list(csv.reader(io.StringIO((tmp_path / "sensitivity.csv").read_text())))
    assert sens[0][0] == "f_hz [Hz]" and len(sens) == 401


@pytest.mark.parametrize("args, needle", [
    (["--tune", "gain=1,2"], "--tune"),
    (["--tune", "delta=a,b"], "--tune"),
    (["--tune", "delta"], "--tune"),
    (["--set", "analysis.ratio_points=1"], "analysis.ratio_points"),
    (["--set", "analysis.param_ratio_min=2"], "analysis.param_ratio_min"),
    (["--set", "analysis.dead_time_max=-1"], "analysis.dead_time_max"),
    (["--set", "analysis.ratio_min=0"], "analysis.ratio_min"),
])
def test_bad_input_exit_2_one_line(args, needle):
    assert_bad_input(_run(*args), needle)


def test_out_not_a_directory(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = _run("--out", str(f))
    assert r.exit_code == 2 and r.stderr.startswith("error: --out")


def test_require_robust_exit_code(out_json):
    r = _run("--require-robust", "--quiet")
    assert r.exit_code == (0 if all(out_json["robustness"]["stable"]) else 1)


def test_unstable_nominal_design():
    # Np = 200 with the SI weights of the preset is nominally unstable (max |z| = 1.00006,
    # see docs/analysis.md): the boundary is undefined (null), the run still succeeds
    r = _run("--json", "--set", "gpc.Np=200")
    assert r.exit_code == 0
    s = json.loads(r.stdout)
    assert s["nominal"]["stable"] is False
    assert s["robustness"]["min_stable_ratio"] is None
    assert s["parameters"]["dead_time"]["max_stable"] == -1
    assert "warning: nominal closed loop is unstable" in r.stderr
    assert _run("--quiet", "--require-robust", "--set", "gpc.Np=200").exit_code == 1
