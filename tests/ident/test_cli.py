"""gpcdrive excite / identify: outputs, exact JSON fields, identified.toml usable everywhere."""

import json

import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

from gpcdrive import config
from gpcdrive.cli.main import cli
from gpcdrive.ident.dataio import read_csv
from gpcdrive.tuner.evaluate import TuneProblem

UNLIKE_SET = ["--set", "plant.J_load=0.08", "--set", "plant.c_T=3000",
              "--set", "sim.noise_std_rad_s=0.03", "--set", "sim.current_loop=first_order"]


def test_excite_json_and_files(tmp_path):
    r = CliRunner().invoke(cli, ["excite", "--json", "--out", str(tmp_path),
                                 "--set", "excite.signal=prbs"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["signal"] == "prbs" and s["predicted"]["i_sq_peak_A"] <= 0.8 * 8.0 + 1e-9
    for name in ("excitation.csv", "spectrum.png", "excite.json"):
        assert (tmp_path / name).stat().st_size > 0
    head = (tmp_path / "excitation.csv").read_text().splitlines()[0]
    assert head == "t_s [s],r_A [A]"  # units in the header, as sim.csv
    rows = (tmp_path / "excitation.csv").read_text().splitlines()[1:]
    assert len(rows) == s["period_samples"] * s["periods"]


def test_excite_bad_input():
    assert_bad_input(CliRunner().invoke(cli, ["excite", "--set", "excite.f_max_hz=2000"]),
                     "excite.f_max_hz")
    assert_bad_input(CliRunner().invoke(cli, ["excite", "--set", "excite.signal=chirp"]),
                     "excite.signal")


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp")
    r = CliRunner().invoke(cli, ["excite", "--simulate", "--quiet", "--out", str(out),
                                 *UNLIKE_SET])
    assert r.exit_code == 0, r.output
    return out


def test_excite_simulate_writes_the_identify_format(simulated):
    head = (simulated / "experiment.csv").read_text().splitlines()[0]
    assert head == "t_s [s],r_A [A],i_sq_ref_A [A],w_M_rad_s [rad/s],w_L_rad_s [rad/s]"
    d = read_csv(simulated / "experiment.csv")
    assert d.n == 30000 and abs(d.fs - 3000.0) < 1e-6
    assert (simulated / "experiment.png").stat().st_size > 0


def test_identify_json_fields_and_identified_toml(simulated, tmp_path):
    out = tmp_path / "id"
    r = CliRunner().invoke(cli, ["identify", str(simulated / "experiment.csv"), "--json",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert set(s["plant"]) == {"J_drive", "J_load", "c_T", "d_T"}
    for k in ("J_drive", "J_load", "c_T", "d_T", "resonance_hz", "antiresonance_hz"):
        lo, hi = s["ci95"][k]
        assert lo <= (s["plant"].get(k) or s[k]) <= hi
    assert {"nrmse_validation", "n_points", "coherence_median"} <= set(s["fit"])
    # true plant of the experiment: J_load 0.08, c_T 3000 (J_drive, d_T of the preset)
    true = config.load(overrides=["plant.J_load=0.08", "plant.c_T=3000"]).plant()
    assert s["resonance_hz"] == pytest.approx(true.resonance_hz, rel=0.01)
    assert s["plant"]["c_T"] == pytest.approx(3000.0, rel=0.05)
    for name in ("identified.toml", "bode.png", "validation.png", "identify.json"):
        assert (out / name).stat().st_size > 0
    # identified.toml is a configuration for every command
    toml = str(out / "identified.toml")
    d = CliRunner().invoke(cli, ["design", "--config", toml, "--json"])
    assert d.exit_code == 0, d.output
    dj = json.loads(d.stdout)
    assert dj["resonance_hz"] == pytest.approx(s["resonance_hz"], rel=1e-9)
    ic = config.load(toml)
    assert ic["plant"]["J_drive"] == pytest.approx(s["plant"]["J_drive"])
    assert ic["control"]["fs"] == 3000.0  # not the 12-digit CSV rounding of the rate
    assert ic["tune"]["c_T_scales"] == s["tune_uncertainty"]["tune.c_T_scales"]
    TuneProblem.from_config(ic)  # the suggested uncertainty set is a valid tune problem
    sim = CliRunner().invoke(cli, ["simulate", "--config", toml, "--json"])
    assert sim.exit_code == 0, sim.output
    # the fitted 500 Hz current-loop lag of the experiment is simulated from identified.toml
    assert ic["sim"]["current_loop"] == "first_order"
    assert ic["sim"]["current_bandwidth_hz"] == pytest.approx(500.0, rel=0.15)
    text = CliRunner().invoke(cli, ["identify", str(simulated / "experiment.csv")])
    assert text.exit_code == 0 and "resonance_hz" in text.stdout and "95 %" in text.stdout


def test_excite_simulate_with_an_excitation_file(tmp_path):
    # the experiment driven by r from a file (here the designed one, written by excite)
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["--set", "excite.periods=3", "--set", "excite.period_s=0.5",
            "--set", "excite.f_min_hz=2"]
    assert CliRunner().invoke(cli, ["excite", "--quiet", "--out", str(a), *args]).exit_code == 0
    r = CliRunner().invoke(cli, ["excite", "--simulate", "--json", "--out", str(b),
                                 "--excitation", str(a / "excitation.csv"), *args])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["experiment"]["excitation"] == str(a / "excitation.csv")
    ra = read_csv_columns(a / "excitation.csv")
    d = read_csv(b / "experiment.csv")
    assert d.n == ra.size and abs(d.r_A - ra).max() < 1e-9
    bad = CliRunner().invoke(cli, ["excite", "--excitation", str(a / "excitation.csv")])
    assert_bad_input(bad, "--excitation")
    wrong_rate = CliRunner().invoke(cli, ["excite", "--simulate", "--set", "control.fs=4000",
                                          "--excitation", str(a / "excitation.csv")])
    assert_bad_input(wrong_rate, "control.fs")


def read_csv_columns(path):
    from gpcdrive.ident.dataio import read_columns

    return read_columns(path, ("t_s", "r_A"), (), "test")["r_A"]
