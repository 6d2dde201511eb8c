"""Issue 11: the simulated speed controller uses the configured plausibility bound
``control.w_max_rad_s`` (default 4 x plant.speed_rated_rad_s), the bound of the generated code,
the FMU and ``RSTController`` built from the configuration — the simulated loop is the
deployed loop.

Cross-check: the simulation's recorded measurement and reference, replayed through the Python
runtime ``RSTController`` with ``y_max = config.w_max_rad_s()``, give the simulated current
reference sample for sample; with a bound the reference exceeds, the runtime holds its output
(fault), and so does the simulation."""

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.codegen.from_config import w_max_rad_s
from gpcdrive.control.rst import Y_MAX_DEFAULT, RSTController
from gpcdrive.errors import ParameterError
from gpcdrive.sim.scenario import Scenario

BASE = {"sim.t_end": 0.04, "sim.steps": [[0.005, 41.0], [0.02, 46.0]], "gpc.Np": 300}


def replay(c, r, y_max):
    ctl = RSTController(c.design(), u_max=c["control"]["i_max"], y0=c["sim"]["w0"], u0=0.0,
                        y_max=y_max)
    return np.array([ctl.step(y, w) for y, w in zip(r.w_meas, r.w_ref, strict=True)])


def test_config_scenario_carries_the_deployed_bound():
    c = cfg.load()
    # default 4 x plant.speed_rated_rad_s (151.8 rad/s, config.RATED_SPEED_RAD_S)
    assert c.scenario().w_max_rad_s == pytest.approx(4 * 151.8, rel=1e-15)
    assert c.scenario().w_max_rad_s == w_max_rad_s(c)  # what codegen / FMU use
    assert c.with_overrides({"control.w_max_rad_s": 300.0}).scenario().w_max_rad_s == 300.0
    assert Scenario().w_max_rad_s is None  # object API alone: RSTController's default


def test_simulated_loop_equals_runtime_with_the_configured_bound():
    c = cfg.load().with_overrides(BASE)
    r = c.simulate()
    assert np.max(np.abs(r.w_meas - 40.0)) > 0.5  # the loop moves
    np.testing.assert_allclose(r.i_sq_ref, replay(c, r, c.w_max_rad_s()), rtol=0, atol=1e-12)

    # a bound of 45 rad/s: the step to 46 rad/s is implausible -> the runtime holds its output
    low = c.with_overrides({"control.w_max_rad_s": 45.0})
    r45 = low.simulate()
    u = replay(low, r45, 45.0)
    np.testing.assert_allclose(r45.i_sq_ref, u, rtol=0, atol=1e-12)
    k = int(np.ceil(0.02 / c.Ts - 1e-9))  # first sample with w = 46
    assert np.all(r45.i_sq_ref[k:] == r45.i_sq_ref[k - 1])  # held from the fault on
    assert np.max(np.abs(r.i_sq_ref[k:] - r.i_sq_ref[k - 1])) > 0.1  # the default tracks
    # with the library default 1e4 (the old simulated bound) the runtime would not fault
    assert np.max(np.abs(replay(low, r45, Y_MAX_DEFAULT) - u)) > 0.1


def test_simulated_bound_is_checked_like_the_runtime():
    c = cfg.load().with_overrides({**BASE, "control.w_max_rad_s": 1e300})
    with pytest.raises(ParameterError, match="control.w_max_rad_s"):
        c.simulate()
