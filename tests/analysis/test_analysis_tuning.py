"""Tuning sweeps: the T-polynomial identity, consistency with direct calls, Table II rows."""

import math

import numpy as np
import pytest

from gpcdrive import config as cfg
from gpcdrive import poly
from gpcdrive.analysis.metrics import run_metrics
from gpcdrive.errors import ConfigError, ParameterError
from gpcdrive.studies.tuning import (
    ANALYSIS_COLUMNS,
    SIM_COLUMNS,
    computation_time_table,
    n_p_min,
    swept_config,
    tuning_sweep,
)

SMALL = ["gpc.Np=150", "sim.t_end=0.05", "sim.steps=[[0.005, 45.0]]"]


@pytest.fixture(scope="module")
def config():
    return cfg.load(overrides=SMALL)


def test_T_polynomial_only_adds_its_roots_to_the_nominal_loop(config):
    # Known GPC property (Clarke & Mohtadi; Camacho & Bordons, ch. 4): nominally
    # P = T · P_c with P_c independent of T, so max |pole| is unchanged while T varies.
    base = swept_config(config, "n", 0).design(warn_unstable=False).rst
    Pc = base.characteristic_polynomial()
    for n, tau in ((1, 0.9), (2, 0.97)):
        c = swept_config(swept_config(config, "n", n), "tau", tau)
        r = c.design(warn_unstable=False).rst
        P = r.characteristic_polynomial()
        ref = poly.mul(r.T, Pc)
        k = max(P.size, ref.size)
        np.testing.assert_allclose(np.pad(P, (0, k - P.size)), np.pad(ref, (0, k - ref.size)),
                                   atol=1e-9 * np.max(np.abs(ref)))
    tab = tuning_sweep(config, "n", [0, 1, 2], robustness=False)
    mags = tab.column("max_pole_magnitude")
    tau = config["gpc"]["tau"]
    pc_max = float(np.max(np.abs(poly.roots_z(Pc))))
    expected = [pc_max, max(pc_max, tau), max(pc_max, tau)]  # T = (1 - tau z^-1)^n
    np.testing.assert_allclose(mags, expected, rtol=1e-6)  # double root of T: ~sqrt(eps)


def test_sweep_columns_match_direct_calls(config):
    tab = tuning_sweep(config, "delta", [0.4, 5.0])
    assert tab.columns == ANALYSIS_COLUMNS
    for v, row in zip(tab.values, tab.rows, strict=True):
        d = config.with_overrides({"gpc.delta": v}).design(warn_unstable=False)
        assert row["max_pole_magnitude"] == pytest.approx(d.rst.max_pole_magnitude(), rel=1e-12)
        assert row["reference_gain"] == pytest.approx(d.reference_gain, rel=1e-12)
        assert row["stable"] == d.rst.is_stable()
    csv_lines = tab.to_csv().splitlines()
    assert csv_lines[0].split(",")[0] == "delta [(scaled y)^-2]" and len(csv_lines) == 3
    assert tab.to_markdown().count("\n") == 3
    assert tab.as_dict()["values"] == [0.4, 5.0]


def test_sweep_with_simulation(config):
    tab = tuning_sweep(config, "lam", [20.0], simulate=True, robustness=False)
    assert tab.columns == ANALYSIS_COLUMNS + SIM_COLUMNS
    c = config.with_overrides({"gpc.lam": 20.0})
    m = run_metrics(c.simulate(c.design(warn_unstable=False)))
    row = tab.rows[0]
    assert row["peak_current_A"] == m["run_peak_current_A"]
    assert row["overshoot_pct"] == m["overshoot_pct"]


def test_swept_config_and_errors(config):
    assert swept_config(config, "Np", 90)["gpc"]["Np"] == 90
    assert swept_config(config, "n", 1)["gpc"]["T_order"] == 1
    with pytest.raises(ParameterError):
        swept_config(config, "gain", 1.0)
    with pytest.raises(ConfigError):
        swept_config(config, "tau", 1.5)  # outside [0, 1)


def test_n_p_min_eq16(config):
    r = n_p_min(config)
    p = config["plant"]
    # eq. (15)-(16) written out: T_load = J_load N_N / M_N is the slowest here
    t_load = p["J_load"] * p["speed_rated_rad_s"] / p["torque_rated_Nm"]
    assert r["Np_min"] == math.ceil(t_load / config.Ts - 1e-9)


def test_computation_time_table_rows(config):
    rows = computation_time_table(config, [20, 60], n_steps=50, repeat=1)
    assert [r["Np"] for r in rows] == [20, 60]
    for r in rows:  # no wall-clock thresholds: only that numbers were measured
        assert r["t_rst_us"] > 0 and r["t_time_domain_us"] > 0
        assert r["ratio"] == pytest.approx(r["t_time_domain_us"] / r["t_rst_us"])
