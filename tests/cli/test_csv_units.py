"""Issue 11: every CSV a gpcdrive command writes has ``name [unit]`` in every header cell (the
style of ``sim.csv``; dimensionless ``[-]``) and no number with a ``repr`` artefact.

The commands run with small budgets (simulate, FOC simulate, sweep, analyze, montecarlo);
``tune`` (pareto.csv) and ``excite`` (excitation.csv, experiment.csv) are checked through their
writers, fed with values that have repr artefacts (0.1 + 0.2 = 0.30000000000000004)."""

import csv
import io
import re

import numpy as np
from click.testing import CliRunner

from gpcdrive.cli.main import cli
from gpcdrive.cli.tune import _candidates_csv
from gpcdrive.ident.dataio import ExperimentData, read_csv, to_csv
from gpcdrive.tuner.search import PARETO_KEYS
from gpcdrive.tuner.spec import PARAMETERS

SHORT = ["--set", "sim.t_end=0.05", "--set", "sim.steps=[[0.005, 41.0], [0.03, 40.0]]",
         "--set", "gpc.Np=300"]
HEADER = re.compile(r"^\S[^\[\]]* \[[^\[\]]+\]$")  # `name [unit]`
# a decimal number with 15 or more significant digits (repr of 0.1 + 0.2 has 17)
REPR = re.compile(r"(?<![\w.])-?(?:0\.0*)?[1-9]\d*\.?\d*(?:e[-+]?\d+)?(?![\w.])")


def significant_digits(token: str) -> int:
    mant = token.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(mant)


def check_csv(text: str, name: str) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    assert rows and len(rows) > 1, f"{name}: no data rows"
    bad = [h for h in rows[0] if not HEADER.match(h)]
    assert not bad, f"{name}: header cells without a unit: {bad}"
    for row in rows[1:]:
        for cell in row:
            long = [t for t in REPR.findall(cell) if significant_digits(t) >= 15]
            assert not long, f"{name}: repr artefact {long} in {cell!r}"
    return rows


def invoke(*args):
    r = CliRunner().invoke(cli, list(args))
    assert r.exit_code in (0, 1), r.output  # 1: a verdict (e.g. an unstable sweep point)
    return r


def test_detector_catches_the_artefacts():
    assert significant_digits(repr(0.1 + 0.2)) == 17 and significant_digits("1.2") == 2
    assert significant_digits("-2.842e-13") == 4 and significant_digits("0.0004") == 1
    assert not HEADER.match("ratio") and HEADER.match("ratio [-]")
    assert HEADER.match("S_un_db [dB (A per rad/s)]") and HEADER.match("gpc.Np [samples]")


def test_every_command_csv_has_units_and_no_repr(tmp_path):
    invoke("simulate", *SHORT, "--out", str(tmp_path / "sim"))
    invoke("simulate", *SHORT, "--set", "sim.drive=foc", "--out", str(tmp_path / "foc"))
    invoke("sweep", *SHORT, "--grid", "gpc.delta=0.4,1.2000000000000002", "--grid",
           "plant.backlash_deg=0,2.52", "--workers", "1", "--quiet", "--out",
           str(tmp_path / "sweep"))
    invoke("analyze", "--set", "analysis.freq_points=200", "--set", "analysis.ratio_points=3",
           "--tune", "Nu=1,2", "--tune", "delta=0.30000000000000004,1", "--quiet", "--out",
           str(tmp_path / "an"))
    invoke("montecarlo", *SHORT, "--n", "3", "--workers", "1", "--out", str(tmp_path / "mc"))
    files = sorted(tmp_path.rglob("*.csv"))
    names = {p.relative_to(tmp_path).as_posix() for p in files}
    assert {"sim/sim.csv", "foc/sim.csv", "sweep/sweep.csv", "an/sensitivity.csv",
            "an/robustness.csv", "an/poles.csv", "an/tuning_Nu.csv", "an/tuning_delta.csv",
            "mc/results.csv"} <= names, names
    for p in files:
        if "parts" in p.parts:  # sweep/montecarlo chunk files (resume), not outputs
            continue
        check_csv(p.read_text(), str(p.relative_to(tmp_path)))
    foc = check_csv((tmp_path / "foc" / "sim.csv").read_text(), "foc")[0]
    assert "M_motor [Nm]" in foc and "psi_R [Vs]" in foc  # the examples
    sweep = check_csv((tmp_path / "sweep" / "sweep.csv").read_text(), "sweep")
    assert sweep[0][:2] == ["gpc.delta [(scaled y)^-2]", "plant.backlash_deg [deg]"]
    assert {r[0] for r in sweep[1:]} == {"0.4", "1.2"}  # written without the repr tail


def test_tune_and_ident_writers_have_units_and_no_repr(tmp_path):
    third = 0.1 + 0.2  # 0.30000000000000004
    row = {k: third for k in (*PARAMETERS, *PARETO_KEYS)}
    rows = check_csv(_candidates_csv([row, row]), "pareto.csv")
    assert rows[1][0] == "0.3" and rows[0][0] == "Np [samples]"
    t = np.arange(20) / 1000.0 + third
    data = ExperimentData(t, t * 3, t / 7, t + 40.0, t - 40.0)
    text = to_csv(data)
    rows = check_csv(text, "experiment.csv")
    assert rows[0] == ["t_s [s]", "r_A [A]", "i_sq_ref_A [A]", "w_M_rad_s [rad/s]",
                       "w_L_rad_s [rad/s]"]
    # identify reads what excite writes (the bracket is ignored when names are matched)
    (tmp_path / "e.csv").write_text(text)
    np.testing.assert_allclose(read_csv(tmp_path / "e.csv").w_M_rad_s, t + 40.0, rtol=1e-11)
