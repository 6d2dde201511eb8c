"""Issue 6: invalid configurations and overrides give exit 2 and exactly one line, no traceback."""

import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

from gpcdrive.cli.main import cli

# (override, text the one-line message must contain)
BAD_OVERRIDES = [
    ("plant.J_drive=0", "plant.J_drive"),
    ("plant.J_drive=-3", "plant.J_drive"),
    ("plant.J_load=\"heavy\"", "plant.J_load"),
    ("plant.c_T=inf", "plant.c_T"),
    ("plant.d_T=-0.01", "plant.d_T"),
    ("plant.k_T=0", "plant.k_T"),
    ("plant.backlash_deg=-1", "plant.backlash_deg"),
    ("plant.backlash_deg=400", "plant.backlash_deg"),
    ("control.fs=-3000", "control.fs"),
    ("control.fs=true", "control.fs"),
    ("control.dead_time=0.5", "control.dead_time"),
    ("control.i_max=0", "control.i_max"),
    ("gpc.Np=-5", "gpc.Np"),
    ("gpc.Np=1.5", "gpc.Np"),
    ("gpc.Nu=0", "gpc.Nu"),
    ("gpc.lam=[]", "gpc.lam"),
    ("gpc.lam=[1, \"a\"]", "gpc.lam"),
    ("gpc.delta=nan", "gpc.delta"),
    ("gpc.tau=1.2", "gpc.tau"),
    ("gpc.T_order=-1", "gpc.T_order"),
    ("gpc.T=[]", "gpc.T"),
    ("gpc.scaling=\"percent\"", "gpc.scaling"),
    ("sim.t_end=0", "sim.t_end"),
    ("sim.t_end=-1", "sim.t_end"),
    ("sim.steps=[]", "sim.steps"),
    ("sim.steps=[[0.1]]", "sim.steps"),
    ("sim.steps=[[0.2, 50], [0.1, 40]]", "sim.steps"),
    ("sim.steps=[[5.0, 50]]", "after sim.t_end"),
    ("sim.substeps=0", "sim.substeps"),
    ("sim.controller=\"lqr\"", "sim.controller"),
    ("sim.current_loop=\"ideal\"", "sim.current_loop"),
    ("sim.noise_std_rad_s=-1", "sim.noise_std_rad_s"),
    ("analysis.ratio_points=1", "analysis.ratio_points"),
    ("analysis.ratio_min=2", "analysis.ratio_min"),
    ("gpc.lamda=3", "did you mean 'gpc.lam'"),
    ("plant.Jdrive=3", "did you mean 'plant.J_drive'"),
    ("gcp.Np=3", "unknown config section [gcp]"),
    ("gpc=3", "section.key=value"),
    ("noequals", "section.key=value"),
]

BAD_FILES = [
    ("[plant\nJ_drive = 1\n", "malformed TOML"),
    ("[plant]\nJ_drive = \n", "malformed TOML"),
    ("[plant]\nJ_drive = \"0.1\"\n", "plant.J_drive"),
    ("[plantt]\nJ_drive = 0.1\n", "did you mean"),
    ("plant = 3\n", "[plant] must be a table"),
    ("[sim]\nsteps = [[0.1, 50], [0.05, 40]]\n", "sim.steps"),
]


@pytest.mark.parametrize("command", [["config", "show"], ["design", "--json"],
                                     ["simulate", "--json"], ["analyze", "--json"]])
@pytest.mark.parametrize("override,needle", BAD_OVERRIDES)
def test_bad_override(command, override, needle):
    r = CliRunner().invoke(cli, [*command, "--set", override])
    assert_bad_input(r, needle)


@pytest.mark.parametrize("text,needle", BAD_FILES)
def test_bad_config_file(tmp_path, text, needle):
    f = tmp_path / "c.toml"
    f.write_text(text)
    r = CliRunner().invoke(cli, ["design", "--config", str(f)])
    assert_bad_input(r, needle)


def test_config_and_preset_exclusive(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("")
    r = CliRunner().invoke(cli, ["design", "--config", str(f), "--preset", "kiel2010"])
    assert_bad_input(r, "mutually exclusive")


def test_count_of_cases():
    # issue 6 asks for at least 30 invalid configs/overrides
    assert len(BAD_OVERRIDES) + len(BAD_FILES) >= 30
