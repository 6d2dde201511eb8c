"""The app's JSON API against the CLI (the reference: the same library call printed by
``gpcdrive design --json`` / ``simulate --json``), over real HTTP to the running app."""

from __future__ import annotations

import base64
import json
import time
import tomllib
import urllib.parse

import numpy as np
import pytest

from gpcdrive import config
from gpcdrive.analysis.robustness import load_ratio_sweep

from .conftest import cli_json, cli_run, http

DESIGN_CASES = [
    {"gpc.Np": "300"},
    {"gpc.Np": "150", "gpc.lam": "5", "gpc.T_order": "1", "plant.c_T": "17000.0"},
    {"gpc.Nu": "3", "gpc.delta": "0.8", "gpc.scaling": "pu", "control.dead_time": "2"},
]


def _query(ov: dict[str, str]) -> str:
    return urllib.parse.urlencode(list(ov.items()))


def _sets(ov: dict[str, str]) -> list[str]:
    out = []
    for k, v in ov.items():
        out += ["--set", f"{k}={v}"]
    return out


@pytest.mark.parametrize("ov", DESIGN_CASES)
def test_design_equals_cli(app_url, ov):
    status, body, headers = http(f"{app_url}api/design?{_query(ov)}")
    assert status == 200, body
    assert headers["content-type"].startswith("application/json")
    assert json.loads(body) == cli_json("design", "--json", *_sets(ov))
    # byte for byte: the same serialiser (gpcdrive.jsonio) as echo_json, minus its newline
    assert body + "\n" == cli_run("design", "--json", *_sets(ov)).stdout


@pytest.mark.parametrize("ov", [
    {"gpc.Np": "300"},
    {"plant.backlash_deg": "2.52", "sim.t_end": "0.5", "sim.steps": "[[0.01, 50.0]]",
     "sim.noise_std_rad_s": "0.05", "sim.seed": "3"},
    {"sim.controller": "pi", "sim.J_load_ratio": "1.4"},
])
def test_simulate_equals_cli(app_url, ov):
    status, body, _ = http(f"{app_url}api/simulate?{_query(ov)}")
    assert status == 200, body
    ref = cli_json("simulate", "--json", *_sets(ov))
    assert ref["files"] == []
    assert json.loads(body) == ref


@pytest.mark.parametrize("ov, field", [
    ({"gpc.Np": "0"}, "gpc.Np"),
    ({"gpc.tau": "1.5"}, "gpc.tau"),
    ({"gpc.Npp": "3"}, "gpc.Npp"),
    ({"sim.controller": "lqr"}, "sim.controller"),
    ({"gpc.Nu": "700"}, "N"),  # a ValueError of the design itself (Nu > N2 - N1 + 1)
])
def test_bad_input_is_400_with_the_cli_line(app_url, ov, field):
    for cmd in ("design", "simulate"):
        status, body, _ = http(f"{app_url}api/{cmd}?{_query(ov)}")
        r = cli_run(cmd, "--json", *_sets(ov))
        assert r.exit_code == 2 and r.stdout == ""
        assert status == 400
        assert body.count("\n") == 1 and body.startswith("error: ") and field in body
        assert body.strip() == r.stderr.strip().splitlines()[-1]


def _f32(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f4")


def test_views_agree_with_the_cli_and_identities(app_url):
    status, body, _ = http(f"{app_url}api/views?gpc.Np=300&app.pi=1")
    assert status == 200, body
    v = json.loads(body)
    des = cli_json("design", "--json", "--set", "gpc.Np=300")
    sim = cli_json("simulate", "--json", "--set", "gpc.Np=300")
    pi = cli_json("simulate", "--json", "--set", "gpc.Np=300", "--set", "sim.controller=pi")
    assert v["design"] == des
    f = v["figures"]
    assert f["max_pole_magnitude"] == des["max_pole_magnitude"]
    assert f["overshoot_pct"] == sim["overshoot_pct"]
    assert f["settling_time_s"] == sim["settling_time_s"]
    assert f["peak_shaft_torque_Nm"] == sim["run_peak_shaft_torque_Nm"]
    assert f["pi"]["peak_shaft_torque_Nm"] == pi["run_peak_shaft_torque_Nm"]
    # the plotted series (float32) carry the same run: its peak equals the CLI's metric
    m = _f32(v["step"]["M_shaft"])
    c = config.load(overrides=["gpc.Np=300"])
    assert m.size == round(c["sim"]["t_end"] * c["control"]["fs"]) + 1
    assert np.max(np.abs(m)) == pytest.approx(sim["run_peak_shaft_torque_Nm"], rel=1e-6)
    assert np.max(np.abs(_f32(v["step"]["pi"]["M_shaft"]))) == pytest.approx(
        pi["run_peak_shaft_torque_Nm"], rel=1e-6)
    # pole band: the J_load ratio grid of [analysis]; at ratio 1 the real plant is the design
    # model, so those poles are the nominal ones (identity)
    P = v["poles"]
    ratios = np.array(P["ratios"])
    assert np.allclose(ratios, np.linspace(0.5, 1.5, 11))
    k = int(np.argmin(np.abs(ratios - 1.0)))
    nominal = np.sort_complex(np.array([complex(*p) for p in des["closed_loop_poles"]]))
    band1 = np.sort_complex(np.array([complex(*p) for p in P["band"][k]]))
    assert np.allclose(band1, nominal, atol=1e-9)
    # worst case over the set, cross-checked with the library's full sweep
    sweep = load_ratio_sweep(c.design(), c.plant(), ratios)
    assert f["max_pole_magnitude_over_set"] == pytest.approx(
        float(np.max(sweep.max_pole_magnitude)), rel=1e-12)
    assert f["min_damping_over_set"] == pytest.approx(
        float(np.min(sweep.resonant_damping)), rel=1e-9)
    # Bode: eqs. (20) and (22) evaluated here from the CLI's A, B, R, S, T (independent
    # of the analysis module): P = R (1 - z^-1) A + z^-(d+1) B S, S_G = z^-(d+1) B S / P,
    # S_yn = T R (1 - z^-1) A / P; S_un = -T S A / P
    f_hz = _f32(v["bode"]["f_hz"]).astype(float)
    zi = np.exp(-2j * np.pi * f_hz * des["Ts"])          # z^-1 on the grid

    def ev(c):
        return sum(ck * zi**k for k, ck in enumerate(c))

    A, B, R, S, T = (ev(des[k]) for k in ("A", "B", "R", "S", "T"))
    N = zi ** (des["d"] + 1) * B
    P = R * (1 - zi) * A + N * S
    ref = {"S_G": N * S / P, "S_yn": T * R * (1 - zi) * A / P, "S_un": -T * S * A / P}
    for name, h in ref.items():
        db = 20 * np.log10(np.abs(h))
        assert np.allclose(_f32(v["bode"][name]), db, atol=1e-3, rtol=1e-5), name


def test_toml_export_round_trips(app_url, tmp_path):
    status, body, headers = http(f"{app_url}api/toml?gpc.Np=300&plant.backlash_deg=2.52")
    assert status == 200 and "attachment" in headers["content-disposition"]
    doc = tomllib.loads(body)
    assert doc["gpc"]["Np"] == 300 and doc["plant"]["backlash_deg"] == 2.52
    p = tmp_path / "exported.toml"
    p.write_text(body)
    # the exported file reproduces the CLI's design for the same overrides
    assert cli_json("design", "--json", "--config", str(p)) == cli_json(
        "design", "--json", "--set", "gpc.Np=300", "--set", "plant.backlash_deg=2.52")


def test_c_export_equals_codegen_cli(app_url, tmp_path):
    r = cli_run("codegen", "--out", str(tmp_path), "--set", "gpc.Np=300")
    assert r.exit_code == 0, r.output
    for name in ("gpc.h", "gpc.c"):
        status, body, _ = http(f"{app_url}api/codegen?gpc.Np=300&app.file={name}")
        assert status == 200, body
        assert body == (tmp_path / name).read_text()
    status, body, _ = http(f"{app_url}api/codegen?app.file=evil.sh")
    assert status == 400 and "app.file" in body


def test_schema_carries_the_config_ranges(app_url):
    status, body, _ = http(f"{app_url}api/schema")
    ctl = {c["key"]: c for c in json.loads(body)["controls"]}
    for key in ("gpc.Np", "gpc.Nu", "gpc.lam", "gpc.delta", "gpc.tau", "gpc.T_order",
                "gpc.N1", "plant.J_drive", "plant.J_load", "plant.c_T", "plant.d_T",
                "plant.backlash_deg", "sim.J_load_ratio"):
        sec, name = key.split(".")
        f = config.SCHEMA[sec][name]
        assert ctl[key]["allowed"] == f.allowed() and ctl[key]["unit"] == f.unit
        assert ctl[key]["value"] == config.load()[sec][name]
    assert ctl["gpc.tau"]["max"] == 1.0 and ctl["gpc.tau"]["max_open"] is True


def test_tune_job_runs_and_its_result_checks_out(app_url):
    # a tiny search through the [tune] budget keys, one worker process
    ov = {"tune.samples": "16", "tune.refine_budget": "0", "tune.max_pareto": "1",
          "tune.workers": "1", "tune.ratio_points": "3", "analysis.ratio_points": "5",
          "tune.pi_samples": "16", "tune.pi_refine_budget": "0", "tune.duel_budget": "8"}
    ov = {k: v for k, v in ov.items() if k.split(".")[1] in config.SCHEMA[k.split(".")[0]]}
    status, body, _ = http(f"{app_url}api/tune?{_query(ov)}&app.budget=full", method="POST")
    assert status == 200, body
    job = json.loads(body)["job"]
    t0 = time.monotonic()
    while True:
        st = json.loads(http(f"{app_url}api/tune/{job}")[1])
        if st["state"] != "running" or time.monotonic() - t0 > 60:
            break
        assert 0.0 <= st["progress"] < 1.0
        time.sleep(0.2)
    assert st["state"] == "done", st
    assert st["progress"] == 1.0 and st["tasks_done"] > 0
    res, apply = st["result"], st["apply"]
    assert res["candidates_evaluated"] >= 16
    # independent check: design the applied settings, sweep the verification grid
    # (analysis.ratio_points = 5 over 0.5..1.5) with the library: the same worst |z|
    c = config.load(overrides=[f"{k}={v}" for k, v in ov.items()]).with_overrides(
        {k: v for k, v in apply.items() if v is not None})
    sweep = load_ratio_sweep(c.design(), c.plant(), np.linspace(0.5, 1.5, 5))
    assert res["max_pole_magnitude_over_set"] == pytest.approx(
        float(np.max(sweep.max_pole_magnitude)), rel=1e-9)
    assert http(f"{app_url}api/tune/nope")[0] == 404


def test_serves_only_its_own_files(app_url):
    status, body, headers = http(app_url)
    assert status == 200 and "default-src 'self'" in headers["content-security-policy"]
    assert "http://" not in body and "https://" not in body
    for asset in ("app.js", "plot.js", "app.css"):
        s, text, _ = http(f"{app_url}static/{asset}")
        assert s == 200 and "https://" not in text and "http://" not in text
    assert http(f"{app_url}static/../server.py")[0] == 404
