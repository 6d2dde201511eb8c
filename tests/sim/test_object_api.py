"""The object-level simulation API (#12): no Config, no strings — and the same figures as the
CLI for the same settings.

Independent cross-checks: the CLI path (``gpcdrive simulate --json``: TOML → Config →
objects) and the object path (objects built by hand) share only the kernel, so equal
metrics and bit-identical signals say the Config builds exactly the objects a user would.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import gpcdrive as g
import gpcdrive.config as cfg
from gpcdrive.cli.main import cli
from gpcdrive.errors import ParameterError
from gpcdrive.jsonio import jsonable

FIG7 = {"sim.t_end": 2.0, "sim.w0": 40.0, "sim.steps": [[0.02, 50.0], [1.02, 40.0]],
        "control.i_max": 8.0}


def _cli_json(overrides: dict) -> dict:
    args = ["simulate", "--json"]
    for k, v in overrides.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    out.pop("files")
    return out


def test_issue_snippet_matches_cli_json():
    """The snippet of issue #12, verbatim, against ``gpcdrive simulate --json``."""
    plant = g.TwoMassParams.kiel2010()
    design = g.design_gpc(g.discretize(plant, Ts=1 / 3000, d=1), g.GPCSettings())
    result = g.simulate(plant, design, g.Scenario(t_end=2.0, w0=40.0,
                                                  steps=[(0.02, 50.0), (1.02, 40.0)],
                                                  i_max_A=8.0))
    m = result.metrics()
    assert json.loads(json.dumps(jsonable(m))) == _cli_json(FIG7)
    # and the signals are the config path's, bit for bit
    c = cfg.load().with_overrides(FIG7)
    ref = c.simulate()
    for name, col in ref.columns().items():
        np.testing.assert_array_equal(result.columns()[name], col, err_msg=name)


def test_objects_combine_freely_with_backlash_pi_and_mismatch():
    """NonlinearTwoMass + PIController + a J_load mismatch: same run as the config keys
    plant.backlash_deg, sim.controller = 'pi', sim.J_load_ratio, sim.current_loop."""
    over = {**FIG7, "sim.t_end": 0.4, "sim.steps": [[0.02, 50.0], [0.2, 40.0]],
            "plant.backlash_deg": 2.52, "sim.controller": "pi", "sim.J_load_ratio": 1.3,
            "sim.current_loop": "first_order", "sim.noise_std_rad_s": 0.01, "sim.seed": 7}
    c = cfg.load().with_overrides(over)
    ref = c.simulate()
    p = g.TwoMassParams.kiel2010()
    kp, ki = c.pi_gains()  # the tuning rule is a config-level choice; the gains are numbers
    r = g.simulate(g.NonlinearTwoMass(p.with_load_ratio(1.3), backlash_deg=2.52),
                   g.PIController(kp, ki, 1 / 3000),
                   g.Scenario(t_end=0.4, steps=[(0.02, 50.0), (0.2, 40.0)],
                              current_loop="first_order", noise_std_rad_s=0.01, seed=7))
    np.testing.assert_array_equal(r.w_drive, ref.w_drive)
    np.testing.assert_array_equal(r.i_sq_ref, ref.i_sq_ref)
    # an RST object runs like the design it came from
    d = c.with_overrides({"sim.controller": "gpc"}).design()
    r1 = g.simulate(p, d, g.Scenario(t_end=0.1, steps=[(0.01, 45.0)]))
    r2 = g.simulate(p, d.rst, g.Scenario(t_end=0.1, steps=[(0.01, 45.0)]))
    np.testing.assert_array_equal(r1.w_drive, r2.w_drive)


def test_scenario_validates_with_the_config_message_format():
    """One message format for both paths: ``<section.key> = <value> is invalid: allowed``."""
    with pytest.raises(ParameterError, match=r"^sim\.t_end = -1\.0 is invalid: allowed a "
                                             r"number > 0 and <= 3600 \(s\)$"):
        g.Scenario(t_end=-1.0)
    with pytest.raises(cfg.ConfigError, match=r"^sim\.t_end = -1\.0 is invalid: allowed a "
                                              r"number > 0 and <= 3600 \(s\)$"):
        cfg.load(overrides=["sim.t_end=-1.0"])
    with pytest.raises(ParameterError, match="control.i_max"):
        g.Scenario(i_max_A=0.0)
    with pytest.raises(ParameterError, match="after sim.t_end"):
        g.Scenario(t_end=0.1, steps=[(0.2, 50.0)])
    with pytest.raises(ParameterError, match="plant.backlash_deg"):
        g.NonlinearTwoMass(g.TwoMassParams.kiel2010(), backlash_deg=-1.0)
    sc = g.Scenario(steps=[[0.01, 45]])  # lists and ints are normalised
    assert sc.steps == ((0.01, 45.0),) and isinstance(hash(sc), int)


def test_config_builds_the_objects():
    c = cfg.load().with_overrides({"sim.drive": "foc", "plant.backlash_deg": 1.0,
                                   "sim.J_load_ratio": 0.8})
    sc = c.scenario()
    assert (sc.t_end, sc.i_max_A, sc.dead_time) == (c["sim"]["t_end"], 8.0, 1)
    drive = c.simulated_plant()
    assert isinstance(drive, g.FOCDrive) and drive.mechanics.backlash_deg == 1.0
    assert drive.mechanics.params.J_load == pytest.approx(0.8 * c.plant().J_load)
    # Scenario.record() holds exactly the config keys it was built from (the plausibility
    # bound with its default resolved: 4 x plant.speed_rated_rad_s, Config.w_max_rad_s)
    rec = sc.record()
    for sec, body in rec.items():
        for k, v in body.items():
            want = c.w_max_rad_s() if (sec, k) == ("control", "w_max_rad_s") else c[sec][k]
            assert want == v, f"{sec}.{k}"
