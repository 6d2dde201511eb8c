"""`gpcdrive design` and the configuration layer: JSON interface and bad input."""

import json

import numpy as np
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

import gpcdrive as g
from gpcdrive import config as cfg
from gpcdrive.cli.main import cli

JSON_KEYS = ["resonance_hz", "antiresonance_hz", "Ts", "d", "A", "B", "T", "K",
             "reference_gain", "R", "S", "closed_loop_poles", "max_pole_magnitude", "stable"]


def run(*args):
    return CliRunner().invoke(cli, list(args))


def test_design_json_keys_and_values():
    r = run("design", "--json", "--set", "gpc.Np=300")
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    for key in JSON_KEYS:
        assert key in out
    # independent recomputation through the Python API
    p = g.TwoMassParams.kiel2010()
    d = g.design_gpc(g.discretize(p, 1 / 3000, 1), g.GPCSettings(N_p=300), warn_unstable=False)
    assert out["reference_gain"] == pytest.approx(float(np.sum(d.K)))
    assert out["reference_gain"] == pytest.approx(sum(out["K"]))
    assert np.allclose(out["R"], d.R) and np.allclose(out["S"], d.S)
    mags = [abs(complex(*z)) for z in out["closed_loop_poles"]]
    assert out["max_pole_magnitude"] == pytest.approx(max(mags))
    assert out["stable"] == (max(mags) < 1)
    assert out["resonance_hz"] == pytest.approx(40.3, abs=0.05)  # paper section V


def test_design_human_summary():
    r = run("design")
    assert r.exit_code == 0
    assert "40.30 Hz" in r.output and "max |z|" in r.output


def test_unstable_design_reported():
    r = run("design", "--json", "--set", "gpc.Np=200", "--require-stable")
    assert r.exit_code == 1
    assert json.loads(r.stdout)["stable"] is False
    assert "warning: nominal closed loop is unstable" in r.stderr


BAD = [
    ("plant.J_drive=0", "plant.J_drive"),
    ("plant.J_load=-0.1", "plant.J_load"),
    ("plant.c_T=0", "plant.c_T"),
    ("plant.d_T=-1", "plant.d_T"),
    ("control.fs=0", "control.fs"),
    ("control.dead_time=1.5", "control.dead_time"),
    ("control.dead_time=-1", "control.dead_time"),
    ("gpc.lam=0", "gpc.lam"),
    ("gpc.delta=-0.4", "gpc.delta"),
    ("gpc.Np=0", "gpc.Np"),
    ("gpc.N1=700", "gpc.N1"),
    ("gpc.Nu=601", "gpc.Nu"),
    ("gpc.tau=1.0", "gpc.tau"),
    ("gpc.tau=nan", "gpc.tau"),
    ("gpc.T_order=2.5", "gpc.T_order"),
    ("gpc.lam=abc", "gpc.lam"),
    ("plant.J_drv=1", "plant.J_drv"),
    ("plnt.J_drive=1", "plnt"),
    ("gpc.Np", "--set"),
]


@pytest.mark.parametrize("override,field", BAD)
def test_bad_input_one_line_exit_2(override, field):
    assert_bad_input(run("design", "--json", "--set", override), field)


def test_did_you_mean():
    r = run("design", "--set", "gpc.lamda=3")
    assert "did you mean" in r.stderr and "lam" in r.stderr


def test_bad_config_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant\nJ_drive = 1")
    r = run("design", "--config", str(bad))
    assert r.exit_code == 2 and "malformed TOML" in r.stderr
    r = run("design", "--config", str(tmp_path / "missing.toml"))
    assert r.exit_code == 2 and "cannot read" in r.stderr
    r = run("design", "--preset", "kiel2011")
    assert r.exit_code == 2 and "did you mean" in r.stderr


def test_config_show_roundtrip(tmp_path):
    # the printed full config is itself a valid config giving the same design
    r = run("config", "show")
    assert r.exit_code == 0
    f = tmp_path / "full.toml"
    f.write_text(r.stdout)
    a = json.loads(run("design", "--json").stdout)
    b = json.loads(run("design", "--json", "--config", str(f)).stdout)
    assert a["K"] == b["K"]


def test_presets_and_misprint_variant():
    assert {"kiel2010", "kiel2010-table"} <= set(cfg.preset_names())
    c = cfg.load(preset="kiel2010-table")
    assert c.plant().resonance_hz == pytest.approx(127.4, abs=0.5)


def test_per_unit_scaling_key():
    c = cfg.load(overrides=["gpc.scaling=pu", "gpc.speed_base_rad_s=100", "gpc.current_base_A=10"])
    s = c.gpc_settings()
    assert s.scaling.y_base == 100 and s.scaling.u_base == 10
