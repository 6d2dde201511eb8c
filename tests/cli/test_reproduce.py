"""`gpcdrive reproduce` and `gpcdrive bench`: complete outputs, no partial report on failure."""

import json
import os
import stat

import pytest
from click.testing import CliRunner

from gpcdrive.cli.main import cli
from gpcdrive.errors import ParameterError
from gpcdrive.report import reproduce as rp

EXPECTED_PNGS = {
    "fig2b_foc_vs_design_model.png", "fig4_sensitivities.png", "fig6a_pole_map.png",
    "fig6bc_critical_poles.png", "fig7_backlash.png", "fig8_delta_Np600.png",
    "fig9_delta_Np200.png", "gpc_vs_pi.png", "tuning_robustness.png", "tuning_responses.png",
}


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    r = CliRunner().invoke(cli, ["reproduce", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    return out


def test_all_outputs_written(reproduced):
    names = {p.name for p in reproduced.iterdir()}
    assert EXPECTED_PNGS | {"report.html", "summary.json"} <= names
    assert not [n for n in names if n.startswith(".")]  # no hidden staging/temp folder left
    mask = os.umask(0)
    os.umask(mask)
    for p in reproduced.iterdir():  # files follow the umask (not mkstemp's 0600)
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask, p
    for png in EXPECTED_PNGS:
        assert (reproduced / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_is_self_contained(reproduced):
    html = (reproduced / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= len(EXPECTED_PNGS)
    assert "src='http" not in html and 'src="http' not in html
    assert "Configuration used" in html and "gpcdrive: " in html


def test_summary_numbers_are_consistent(reproduced):
    s = json.loads((reproduced / "summary.json").read_text())
    assert s["plant"]["resonance_hz"] == pytest.approx(40.3, abs=0.05)  # paper Sec. V
    rob = s["fig6"]
    assert len(rob["ratios"]) == len(rob["max_pole_magnitude"]) == len(rob["stable"])
    # stable flags agree with the magnitudes they come from
    assert rob["stable"] == [m < 1 for m in rob["max_pole_magnitude"]]
    # the bisection boundary is consistent with the grid: every grid ratio inside it is stable
    lo, hi = rob["min_stable_ratio"], rob["max_stable_ratio"]
    for r, st in zip(rob["ratios"], rob["stable"], strict=True):
        if lo < r < hi:
            assert st
    verdicts = {c["verdict"] for c in s["claims"]}
    assert verdicts <= {"reproduced", "partly reproduced", "not reproduced"}
    assert len(s["claims"]) >= 10
    rows = s["table2"]["rows"]
    assert [r["Np"] for r in rows] == [150, 200, 600, 1000]


def test_failed_run_leaves_no_partial_report(tmp_path, monkeypatch):
    def boom(c):
        raise ParameterError("sim.t_end", -1, "a number > 0 (s)")

    monkeypatch.setattr(rp, "STAGES", [*rp.STAGES[:2], ("boom", boom)])
    out = tmp_path / "rep"
    r = CliRunner().invoke(cli, ["reproduce", "--out", str(out), "--quiet"])
    assert r.exit_code == 2 and r.stderr.startswith("error: ")
    assert not any(out.iterdir())


def test_a_bug_is_an_internal_error_not_bad_input(tmp_path, monkeypatch):
    # a plain ValueError from the numerics is a bug: exit 1 with the report hint, no traceback
    def bug(c):
        raise ValueError("operands could not be broadcast together")

    monkeypatch.setattr(rp, "STAGES", [*rp.STAGES[:1], ("bug", bug)])
    out = tmp_path / "rep"
    r = CliRunner().invoke(cli, ["reproduce", "--out", str(out), "--quiet"])
    assert r.exit_code == 1 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("internal error: ValueError: operands")
    assert "please report it" in lines[0] and "Traceback" not in r.stderr
    assert not any(out.iterdir())


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write to read-only directories")
def test_unwritable_out_dir_nonroot(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    r = CliRunner().invoke(cli, ["reproduce", "--out", str(ro / "x"), "--quiet"])
    assert r.exit_code == 2 and "--out" in r.stderr


def test_out_is_a_file(tmp_path):
    # works as root too: a regular file cannot be used as the output directory
    f = tmp_path / "file"
    f.write_text("x")
    r = CliRunner().invoke(cli, ["reproduce", "--out", str(f), "--quiet"])
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0]


def test_bench_json():
    r = CliRunner().invoke(cli, ["bench", "--json", "--np", "50,100", "--steps", "200",
                                 "--quiet"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)["rows"]
    assert [x["Np"] for x in rows] == [50, 100]
    assert all(x["t_rst_us"] > 0 and x["t_time_domain_us"] > 0 for x in rows)
    r = CliRunner().invoke(cli, ["bench", "--np", "0,x"])
    assert r.exit_code == 2


def test_simulate_require_stable_exit_codes():
    # the default design is unstable for J_load ratio 0.5 (max |z| = 1.0008, see Fig. 6 stage):
    # the run diverges and --require-stable turns that into exit 1; the nominal run exits 0
    args = ["simulate", "--json", "--require-stable", "--set", "sim.t_end=2.0",
            "--set", "sim.steps=[[0.02, 50.0]]"]
    bad = CliRunner().invoke(cli, [*args, "--set", "sim.J_load_ratio=0.5"])
    assert bad.exit_code == 1 and json.loads(bad.stdout)["stable"] is False
    good = CliRunner().invoke(cli, args)
    assert good.exit_code == 0 and json.loads(good.stdout)["stable"] is True


def test_report_reads_as_words_not_python(reproduced):
    # issue #11 §3: no Python literals in table cells, a caption per figure (not a file name)
    import re  # noqa: PLC0415

    html = (reproduced / "report.html").read_text()
    cells = re.findall(r"<td>(.*?)</td>", html)
    assert cells
    bad = [c for c in cells if c in ("None", "nan", "inf", "True", "False")
           or re.fullmatch(r"-?\d\.\d+e-1\d", c)]
    assert not bad, bad
    caps = re.findall(r"<figcaption>(.*?) <small>\((.*?)\)</small></figcaption>", html)
    names = [name for _, name in caps]
    assert EXPECTED_PNGS <= set(names) and len(names) == html.count("<figure>")
    assert all(len(text) > 40 and not text.endswith(".png") for text, _ in caps)
    assert html.count("<div class='scroll'><table>") >= 10


def test_title_claim_is_judged_on_the_papers_design(reproduced):
    s = json.loads((reproduced / "summary.json").read_text())
    title = [c for c in s["claims"] if c["source"] == "Title, Sec. IV"]
    paper_claim = next(c for c in title if "the paper's tuning" in c["statement"]
                       and "search" not in c["statement"])
    paper = s["robust_tuning"]["paper_operating_point"]
    if paper["max_pole_magnitude_over_set"] >= 1.0:  # the paper's design is unstable on the set
        assert paper_claim["verdict"] == "not reproduced"
