"""Bad data: one-line error (exit 2, no output written) or a warning in the output, never a
silent fit. One test per case of issue 13."""

import json

import numpy as np
import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner
from ident_cases import REALISTIC, UNLIKE, experiment
from scipy.signal import butter, sosfilt

from gpcdrive.cli.main import cli
from gpcdrive.ident.dataio import ExperimentData, columns_csv, to_csv


def _write(tmp_path, cols, name="bad.csv"):
    p = tmp_path / name
    p.write_text(columns_csv(cols) if isinstance(cols, list) else cols)
    return p


def _cols(d: ExperimentData, **change):
    base = {"t_s": d.t_s, "r_A": d.r_A, "i_sq_ref_A": d.i_sq_ref_A, "w_M_rad_s": d.w_M_rad_s}
    base.update(change)
    return [(k, np.asarray(v, float)) for k, v in base.items()]


def _identify(path, *extra):
    return CliRunner().invoke(cli, ["identify", str(path), *extra])


@pytest.fixture(scope="module")
def data(realistic_multisine):
    return realistic_multisine[1]


def test_nan_row(tmp_path, data):
    w = data.w_M_rad_s.copy()
    w[1234] = np.nan
    out = tmp_path / "out"
    r = _identify(_write(tmp_path, _cols(data, w_M_rad_s=w)), "--out", str(out))
    assert_bad_input(r, "w_M_rad_s")
    assert "row 1235" in r.stderr
    assert not out.exists()  # no half-written output


def test_non_monotonic_time(tmp_path, data):
    t = data.t_s.copy()
    t[50], t[51] = t[51], t[50]
    assert_bad_input(_identify(_write(tmp_path, _cols(data, t_s=t))), "t_s is not increasing")


def test_non_uniform_time(tmp_path, data):
    t = data.t_s.copy()
    t[5000:] += 0.3 * data.Ts  # a logger that skipped a third of a period
    assert_bad_input(_identify(_write(tmp_path, _cols(data, t_s=t))), "t_s is not uniformly")


def test_too_short_for_the_lowest_frequency(tmp_path, data):
    k = 2 * 3000  # two periods of a 1 Hz multisine: not enough for 1 Hz
    cols = [(n, v[:k]) for n, v in _cols(data)]
    assert_bad_input(_identify(_write(tmp_path, cols)), "too short for the lowest frequency")


def test_no_excitation(tmp_path, data):
    assert_bad_input(_identify(_write(tmp_path, _cols(data, r_A=np.zeros(data.n)))), "r_A")


def test_excitation_not_correlated_with_speed(tmp_path, data):
    # r of another (PRBS) experiment beside i and w of the multisine one
    _, other = experiment(UNLIKE + REALISTIC + ["excite.signal=prbs", "sim.seed=7"])
    r = np.resize(other.r_A, data.n)
    assert_bad_input(_identify(_write(tmp_path, _cols(data, r_A=r))), "not correlated")


def test_current_saturated(tmp_path):
    # 9 A of excitation against control.i_max = 8 A: i_sq* clipped for long stretches
    _, d = experiment(UNLIKE + REALISTIC + ["excite.amplitude_A=9", "excite.periods=4"])
    assert np.mean(np.abs(d.i_sq_ref_A) >= 8.0 - 1e-9) > 0.01
    assert_bad_input(_identify(_write(tmp_path, to_csv(d))), "saturated")


def test_low_coherence_around_the_resonance_is_a_warning(tmp_path, data):
    # a disturbance in the speed measurement concentrated at 45..55 Hz (around the 49.7 Hz
    # resonance): the fit still runs on the rest, the output must say the resonance is unsure
    rng = np.random.default_rng(5)
    sos = butter(8, [45.0, 55.0], btype="bandpass", fs=data.fs, output="sos")
    dist = sosfilt(sos, rng.normal(size=data.n))
    dist *= 5.0 / np.std(dist)
    r = _identify(_write(tmp_path, _cols(data, w_M_rad_s=data.w_M_rad_s + dist)), "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert any("coherence around the resonance" in w for w in s["warnings"]), s["warnings"]
    assert "warning: coherence around the resonance" in r.stderr


def test_missing_column_and_unreadable_file(tmp_path, data):
    cols = [c for c in _cols(data) if c[0] != "i_sq_ref_A"]
    assert_bad_input(_identify(_write(tmp_path, cols)), "i_sq_ref_A")
    assert_bad_input(_identify(tmp_path / "nope.csv"), "nope.csv")
    p = _write(tmp_path, "t_s,r_A,i_sq_ref_A,w_M_rad_s\n0,1,2,x\n", "text.csv")
    assert_bad_input(_identify(p), "w_M_rad_s")
