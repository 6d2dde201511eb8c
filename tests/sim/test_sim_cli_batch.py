"""`gpcdrive simulate` / `gpcdrive sweep` and batch runs: outputs, bad input, determinism."""

import json

import numpy as np
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

import gpcdrive.config as cfg
from gpcdrive.cli.main import cli
from gpcdrive.errors import ConfigError, ParameterError
from gpcdrive.sim import simulate as simmod
from gpcdrive.studies.batch import grid, run_batch, scenario_metrics

SHORT = ["--set", "sim.t_end=0.05", "--set", "sim.steps=[[0.005, 41.0], [0.03, 40.0]]",
         "--set", "gpc.Np=300"]
REQUIRED = ("overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A",
            "final_speed_error", "stable", "steps")


def test_simulate_json_keys_and_files(tmp_path):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, ["simulate", "--json", "--out", str(out),
                                 "--set", "plant.backlash_deg=2.52", *SHORT])
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    for k in REQUIRED:
        assert k in m
    assert len(m["steps"]) == 2
    for k in REQUIRED[:-1]:
        assert m[k] == m["steps"][0][k] or k == "stable"
    data = np.loadtxt(out / "sim.csv", delimiter=",", skiprows=1)
    assert data.shape[0] == 151  # t = 0 .. 0.05 s at 3 kHz
    assert (out / "sim.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the JSON metrics are those of the written run: first window t in [0.005, 0.03) s,
    # samples 15..89 at 3 kHz; column 6 is i_sq_ref
    assert m["peak_current_A"] == pytest.approx(np.max(np.abs(data[15:90, 6])), rel=1e-9)


def test_simulate_text_table():
    r = CliRunner().invoke(cli, ["simulate", "--set", "sim.controller=pi", *SHORT])
    assert r.exit_code == 0, r.output
    assert "41 -> 40 rad/s" in r.stdout and "run:" in r.stdout


@pytest.mark.parametrize("args,needle", [
    (["--set", "sim.controller=lqr"], "sim.controller"),
    (["--set", "sim.current_loop=ideal"], "sim.current_loop"),
    (["--set", "sim.substeps=0"], "sim.substeps"),
    (["--set", "sim.J_load_ratio=0"], "sim.J_load_ratio"),
    (["--set", "pi.tuning=ziegler"], "pi.tuning"),
    (["--set", "pi.a=1"], "pi.a"),
    (["--set", "sim.controller=pi", "--set", "pi.tuning=explicit"], "pi.kp"),
    (["--set", "sim.w0=1000", "--set", "plant.friction_viscous_drive_Nms=1"], "sim.w0"),
    (["--set", "control.fs=100", "--set", "sim.substeps=1", "--set", "gpc.Np=20"],
     "sim.substeps"),
])
def test_simulate_bad_input(args, needle):
    assert_bad_input(CliRunner().invoke(cli, ["simulate", *SHORT, *args]), needle)


def test_simulate_bad_out_dir(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    assert_bad_input(CliRunner().invoke(cli, ["simulate", *SHORT, "--out", str(f / "d")]),
                    "--out")


def test_sweep_json_and_csv(tmp_path):
    csv_path = tmp_path / "sw" / "sweep.csv"
    r = CliRunner().invoke(cli, ["sweep", *SHORT, "--grid", "sim.controller=gpc,pi",
                                 "--grid", "plant.backlash_deg=0,2.52,5", "--workers", "1",
                                 "--json", "--out", str(tmp_path / "sw")])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)
    assert len(rows) == 6
    assert [(x["sim.controller"], x["plant.backlash_deg"]) for x in rows] == [
        (c, b) for c in ("gpc", "pi") for b in (0, 2.52, 5)]
    for x in rows:
        for k in REQUIRED:
            assert k in x
    lines = csv_path.read_text().splitlines()
    assert len(lines) == 7 and lines[0].startswith("sim.controller [-],plant.backlash_deg [deg],")


def test_sweep_grid_file_and_list_values(tmp_path):
    g = tmp_path / "g.toml"
    g.write_text('[sweep]\n"gpc.lam" = [10.0, 20.0]\n')
    r = CliRunner().invoke(cli, ["sweep", *SHORT, "--grid-file", str(g), "--workers", "1",
                                 "--grid", "sim.steps=[[0.01, 42.0]],[[0.01, 38.0]]",
                                 "--quiet", "--json"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)
    assert len(rows) == 4
    assert rows[0]["sim.steps"] == [[0.01, 42.0]] and rows[1]["sim.steps"] == [[0.01, 38.0]]


@pytest.mark.parametrize("args,needle", [
    ([], "--grid is missing"),
    (["--grid", "sim.controlr=gpc,pi"], "did you mean 'sim.controller'"),
    (["--grid", "sim.controller"], "--grid"),
    (["--grid", "sim.controller=gpc,lqr"], "sim.controller"),
    (["--grid", "gpc.Np=100,-1"], "gpc.Np"),
    (["--grid", "sim.steps=[[9.0, 41.0]]"], "after sim.t_end"),
    (["--grid", "gpc.Np=100", "--workers", "0"], "--workers"),
    (["--grid", "gpc.Np=100", "--grid-file", "/nonexistent/g.toml"], "--grid-file"),
    (["--grid", "gpc.Np=100", "--out", "/dev/null/sweep"], "--out"),
])
def test_sweep_bad_input(args, needle):
    assert_bad_input(CliRunner().invoke(cli, ["sweep", *SHORT, *args]), needle)


def test_batch_parallel_equals_sequential():
    base = cfg.load().with_overrides({"sim.t_end": 0.05, "sim.steps": [[0.005, 41.0]],
                                      "gpc.Np": 300, "sim.noise_std_rad_s": 0.02})
    scen = grid({"sim.seed": [1, 2], "sim.J_load_ratio": [0.8, 1.2], "sim.controller": ["gpc",
                                                                                       "pi"]})
    seq = run_batch(base, scen, workers=1, progress=False)
    par = run_batch(base, scen, workers=2, progress=False)
    assert seq == par
    assert len({json.dumps(r["steps"]) for r in seq}) == 8  # all scenarios differ
    # one row equals a direct run of the same configuration
    direct = base.with_overrides(scen[3]).simulate().metrics()
    assert seq[3]["iae"] == direct["iae"] and seq[3]["steps"] == direct["steps"]


def test_batch_rejects_bad_scenario_before_running():
    base = cfg.load()
    with pytest.raises(ConfigError, match="gpc.Np"):
        run_batch(base, [{"gpc.Np": 300}, {"gpc.Np": -1}], workers=1, progress=False)
    with pytest.raises(ConfigError, match="section.key"):
        scenario_metrics(base.data, {"Np": 3})


def test_j_load_ratio_is_model_mismatch():
    """The controller stays designed for the configured plant; only the simulated one changes."""
    c = cfg.load().with_overrides({"sim.J_load_ratio": 1.5})
    assert c.mechanics().params.J_load == pytest.approx(1.5 * c.plant().J_load)
    nom = cfg.load()
    sc = simmod.pack_two_mass(c.mechanics(), c.controller(), c.scenario())
    sc_nom = simmod.pack_two_mass(nom.mechanics(), nom.controller(), nom.scenario())
    np.testing.assert_array_equal(sc.coef, sc_nom.coef)
    assert sc.mp[1] == pytest.approx(1.5 * sc_nom.mp[1])


def test_unknown_plant_or_controller_object_is_a_parameter_error():
    """The object API dispatches on the plant's and controller's types; anything else is
    named with the allowed types (the config path can only build the known ones)."""
    c = cfg.load()
    with pytest.raises(ParameterError, match="plant = .* allowed a TwoMassParams"):
        simmod.simulate("two_mass", c.design(), c.scenario())
    with pytest.raises(ParameterError, match="controller = .* allowed a GPCDesign"):
        simmod.simulate(c.plant(), 3.0, c.scenario())
    with pytest.raises(ParameterError, match="scenario = "):
        simmod.simulate(c.plant(), c.design(), c.data)


def test_batch_checks_combinations_not_single_keys():
    base = cfg.load()  # reference steps at 0.01 and 0.15 s
    # t_end = 0.1 alone would clash with the base steps; together with its own steps it is fine
    rows = run_batch(base, [{"sim.t_end": 0.1, "sim.steps": [[0.05, 41.0]]}], workers=1,
                     progress=False)
    assert rows[0]["sim.t_end"] == 0.1
    # a bad combination in the middle (not caught by the fast pre-check) raises from the pool
    with pytest.raises(ConfigError, match="after sim.t_end"):
        run_batch(base, [{"gpc.Np": 300}, {"sim.t_end": 0.1}, {"gpc.Np": 400}],
                  workers=2, progress=False)
