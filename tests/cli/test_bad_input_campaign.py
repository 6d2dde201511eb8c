"""Issue #11 §5.5-5.7 and §4: the bad inputs of the fault campaign that did not conform, and
the CLI rough edges — each one line on stderr, exit 2, empty stdout, naming the field.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

import gpcdrive as g
from gpcdrive.cli.main import cli
from gpcdrive.fileio import csv_cell, format_number

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "sim.t_end=0.05", "--set", "sim.steps=[[0.01, 41.0]]"]


def run(*args):
    return CliRunner().invoke(cli, list(args))


# ---- §5.7: numerics that rejected input with an anonymous message or a crash ----------------

@pytest.mark.parametrize("override,needle", [
    ("control.fs=1e-300", "control.fs = 1e-300"),
    ("plant.J_load=1e-300", "plant.J_load = 1e-300"),
    ("plant.J_drive=1e-300", "plant.J_drive = 1e-300"),
    ("plant.c_T=1e300", "plant.c_T = 1e+300"),
    ("plant.d_T=1e300", "plant.d_T = 1e+300"),
    ("plant.k_T=1e300", "plant.k_T = 1e+300"),
    ("plant.k_T=1e-300", "plant.k_T = 1e-300"),
    ("plant.J_drive=1e300", "J_drive + J_load = 1e+300"),
])
def test_unrepresentable_models_name_the_keys(override, needle):
    # before: "A, B = 'non-finite'" or a ZeroDivisionError traceback
    r = run("design", "--set", override)
    assert_bad_input(r, needle)
    assert "allowed" in r.stderr


def test_horizon_inside_the_dead_time_is_bad_input_not_a_crash():
    # found by a wider campaign: Np = 1 (d = 1) made every gain zero and then divided by zero
    assert_bad_input(run("design", "--set", "gpc.Np=1"), "gpc.Np = 1")


def test_fir_t_filter_is_accepted_by_codegen(tmp_path):
    # gpc.tau = 0 gives T = 1 + 0 z^-1 + 0 z^-2 (roots at 0): log(0) used to crash codegen
    r = run("codegen", "--out", str(tmp_path), "--set", "gpc.tau=0")
    assert r.exit_code == 0, r.output
    from gpcdrive.control.rst import inverse_T_l1
    assert inverse_T_l1([1.0, 0.0, 0.0]) == 1.0  # 1/T = 1 exactly


# ---- §5.5: accepted but wrong -----------------------------------------------------------------

def test_tune_values_are_not_truncated():
    assert_bad_input(run("analyze", "--tune", "Np=1.5,2.7"), "gpc.Np = 1.5")


def test_empty_preset_is_not_the_default():
    assert_bad_input(run("design", "--preset", ""), "unknown preset ''")


@pytest.mark.parametrize("value", ["200\ngpc.Nu=3", "200\r", "2\x000"])
def test_line_break_in_set_value_is_refused(value):
    assert_bad_input(run("design", "--set", f"gpc.Np={value}"), "--set gpc.Np")


@pytest.mark.parametrize("cls", [g.RSTController, g.TimeDomainGPC])
def test_runtime_step_with_a_string_is_one_line(cls):
    d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
                     g.GPCSettings(N_p=150))
    c = cls(d, y0=40.0)
    for call, field in ((lambda: c.step("40", 50), "y, w"), (lambda: c.compute(40, None), "y, w"),
                        (lambda: c.update("1"), "u_realised")):
        with pytest.raises(g.ParameterError) as e:
            call()
        assert "\n" not in str(e.value) and str(e.value).startswith(field)
    # state untouched by the refused calls: still in steady state (literal law: rounding)
    assert c.step(40.0, 40.0) == pytest.approx(0.0, abs=1e-8)


# ---- §5.6 / §5.7: input files -------------------------------------------------------------

@pytest.fixture()
def bad_utf8(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b"[sweep]\n# Kennlinie f\xfcr den Antrieb\n\"gpc.Np\" = [200]\n")
    return p


def test_special_files_as_config_are_refused_without_reading(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    code = ("import sys; from gpcdrive.cli.main import main; "
            "sys.argv = ['gpcdrive', 'design', '--config', sys.argv[1]]; main()")
    for path, needle in (("/dev/zero", "character device"), (str(fifo), "a FIFO"),
                         (str(tmp_path), "a directory")):
        # a subprocess with a timeout: before the fix /dev/zero grew to a MemoryError and a
        # FIFO hung forever
        r = subprocess.run([sys.executable, "-c", code, path], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2 and r.stdout == ""
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: --config") and needle in lines[0]


def test_oversized_config_is_refused(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(64 * 1024 * 1024)  # sparse
    assert_bad_input(run("design", "--config", str(big)), "larger than the limit")


@pytest.mark.parametrize("args", [
    ["design", "--config", "{f}"],
    ["config", "show", "{f}"],
    ["sweep", "--grid-file", "{f}", "--quiet"],
])
def test_non_utf8_file_names_the_file(bad_utf8, args):
    r = run(*[a.format(f=bad_utf8) for a in args])
    assert_bad_input(r, "latin1.toml")
    assert "not UTF-8" in r.stderr and "line 2" in r.stderr


# ---- §5.6: cost bounds before big work --------------------------------------------------------

@pytest.mark.parametrize("args,needle", [
    (["simulate", "--set", "sim.substeps=10000", "--set", "sim.t_end=3600"],
     "limits.max_sim_periods"),
    (["simulate", "--set", "sim.substeps=10000", "--set", "sim.t_end=60"],
     "limits.max_sim_substeps"),
    (["tune", "--set", "tune.samples=10000000"], "limits.max_tune_candidates"),
    (["sweep", "--grid", "sim.t_end=1,3000", "--quiet"], "limits.max_sim_periods"),
    (["sweep", "--grid", "gpc.Np=" + ",".join(map(str, range(10, 1010))),
      "--grid", "gpc.lam=" + ",".join(map(str, range(1, 1002))), "--quiet"],
     "limits.max_sweep_points"),
])
def test_big_work_is_refused_before_it_starts(args, needle):
    r = run(*args)
    assert_bad_input(r, needle)


def test_limits_are_configurable():
    # the same run is accepted once the bound is raised (0.05 s · 3000 Hz = 150 periods)
    assert_bad_input(run("simulate", *SHORT, "--set", "limits.max_sim_periods=100"),
                     "limits.max_sim_periods")
    assert run("simulate", *SHORT, "--quiet", "--set", "limits.max_sim_periods=150"
               ).exit_code == 0


def test_sweep_worker_error_is_bad_input_not_a_broken_pool():
    # §5.2: ParameterError from a worker used to end as BrokenProcessPool, exit 1
    # ... and it is refused before the progress bar starts (no bar remnants on stderr)
    assert_bad_input(run("sweep", "--grid", "gpc.Nu=1,700", "--workers", "2"), "gpc.Nu = 700")


# ---- §4: rough edges --------------------------------------------------------------------------

def test_every_simulation_csv_column_has_a_unit(tmp_path):
    for drive in ("two_mass", "foc"):
        out = tmp_path / drive
        r = run("simulate", *SHORT, "--set", f"sim.drive={drive}", "--out", str(out), "--quiet")
        assert r.exit_code == 0, r.output
        header = (out / "sim.csv").read_text().splitlines()[0].split(",")
        missing = [h for h in header if not re.fullmatch(r"\w+ \[[^\]]+\]", h)]
        assert missing == [], missing
        if drive == "foc":
            assert {"M_motor [Nm]", "i_sd [A]", "psi_R [Vs]", "u_sd [V]"} <= set(header)


def test_csv_numbers_have_no_repr_artefacts():
    assert format_number(0.1 + 1.1) == "1.2"  # repr: 1.2000000000000002
    assert format_number(3 * 0.1) == "0.3"    # repr: 0.30000000000000004
    # rounding never lands on 1: a pole magnitude just below or above 1 keeps its side
    assert float(format_number(1 - 1e-15)) < 1 and float(format_number(1 + 1e-14)) > 1
    assert csv_cell(None) == "" and csv_cell([0.1 + 1.1, 2]) == "[1.2, 2]"
    from gpcdrive.cli.sweep import rows_csv
    lines = list(rows_csv([{"gpc.delta": 0.1 + 1.1, "max_pole_magnitude": 0.7 + 0.1}],
                          ["gpc.delta"]))
    assert lines[1].startswith("1.2,") and lines[1].rstrip().endswith(",0.8")
    # metric columns without a unit suffix carry it in the header
    head = lines[0].rstrip().split(",")
    assert "iae [rad]" in head and "final_speed_error [rad/s]" in head


def test_config_show_states_each_unit_once():
    r = run("config", "show")
    assert r.exit_code == 0
    comments = [ln for ln in r.stdout.splitlines() if ln.startswith("# ")]
    for unit in ("kg m^2", "Nm/rad", "rad/s", "Hz"):
        for ln in comments:
            assert ln.count(f"({unit})") + ln.count(f"[{unit}]") <= 1, ln


def test_config_list_describes_each_preset_in_one_line():
    r = run("config", "list")
    lines = r.stdout.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == ["kiel2010", "kiel2010-table"]
    assert all(len(ln.split(maxsplit=1)) == 2 and ln.endswith(".") for ln in lines)
    assert "17000" in lines[1]  # the misprint preset says what it is


def test_simulate_help_lists_the_tour_keys():
    r = run("simulate", "--help")
    assert "sim.drive" in r.stdout and "sim.controller" in r.stdout


def _readme():
    return (ROOT / "README.md").read_text("utf-8")


def test_readme_tour_writes_into_out_and_gitignore_covers_it():
    tour = _readme().split("## A short tour", 1)[1].split("##", 1)[0]
    tour = "\n".join(ln for ln in tour.splitlines() if ln.startswith("    gpcdrive "))
    outs = re.findall(r"--out (\S+)", tour) + re.findall(r"--config (\S+)", tour)
    assert outs and all(o.startswith("out/") for o in outs), outs
    quick = re.findall(r"reproduce --out (\S+)", _readme())
    assert quick and all(o.startswith("out/") for o in quick)
    ignored = subprocess.run(["git", "check-ignore", "out/run1/sim.csv",
                              "gpcdrive-reproduce/report.html", "x/.gpcdrive-staging-ab/"],
                             cwd=ROOT, capture_output=True, text=True)
    if ignored.returncode == 128:
        pytest.skip("not a git checkout")
    assert len(ignored.stdout.split()) == 3


def test_readme_python_example_runs_and_explains_its_number():
    code = _readme().split("```python", 1)[1].split("```", 1)[0]
    code = code.replace("print(", "(lambda *a: None)(")  # keep the test quiet
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)  # noqa: S102
    # from steady state at y0 = 40 a reference step of 10 rad/s with y unchanged gives exactly
    # reference_gain · 10 (S acts on y deviations only): the "6.75 A" of the comment
    gain = ns["design"].rst.reference_gain
    assert ns["i_sq_ref"] == pytest.approx(10 * gain, rel=1e-12)
    assert f"{ns['i_sq_ref']:.2f} A" in _readme()
