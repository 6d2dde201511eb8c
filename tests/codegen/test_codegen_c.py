"""Generated C controller vs the Python RSTController (the numba kernel), compiled with cc.

Expected values: the double variant must reproduce the Python kernel (same operations in the
same order, IEEE-754 binary64, no FMA contraction under -std=c99), so the reference is the
Python run itself and the tolerance 1e-12 relative to the output range i_max (relative to |u|
is meaningless where u crosses zero). The float variant is checked against a first-order
worst-case rounding bound computed from the design (see ``float_error_bound``) and, where no
bound is derived (open-loop random sequences), against a stated empirical bound.
"""

from __future__ import annotations

import re
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from tooling import require_tools

from gpcdrive import __version__, config
from gpcdrive.cli.codegen import codegen, codegen_args
from gpcdrive.codegen import CCode, generate_c
from gpcdrive.codegen.verify import (
    CC,
    CFLAGS,
    build,
    float32_closed_loop,
    float_error_bound,
    plant_commands,
    python_closed_loop,
    python_reference,
    random_session,
    run,
)
from gpcdrive.errors import ParameterError


@pytest.fixture()
def _need_cc() -> None:
    require_tools("cc")  # CI=true: a missing compiler fails; locally: skip with the reason


needs_cc = pytest.mark.usefixtures("_need_cc")

I_MAX = 8.0
DESIGNS = {
    "paper_Np150": ["gpc.Np=150"],
    "paper_Np600": ["gpc.Np=600"],
    "noT_d0": ["gpc.Np=40", "gpc.T_order=0", "control.dead_time=0"],  # zero-length v history
    "Nu2_d2": ["gpc.Np=100", "gpc.Nu=2", "control.dead_time=2", "gpc.lam=[20.0, 40.0]"],
}


def generate_from_config(c: config.Config, **kw) -> CCode:
    """The CLI's objects for ``c`` (design, plant, i_max, w_max), then ``generate_c``."""
    a = codegen_args(c)
    a.pop("w_max_rad_s")  # the Python reference runs with the default bound Y_MAX_DEFAULT
    return generate_c(**a, **kw)


def _config(name: str) -> config.Config:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every test design is nominally stable
        return config.load(overrides=DESIGNS[name])


@pytest.fixture(scope="module")
def exes(tmp_path_factory) -> dict[tuple[str, str], Path]:
    require_tools("cc")
    out = {}
    for name in DESIGNS:
        for real in ("double", "float"):
            code = generate_from_config(_config(name), real=real)
            out[name, real] = build(code, tmp_path_factory.mktemp(f"{name}_{real}"))
    return out


# sensor noise (rad/s); the design without T-filter amplifies noise ~100x more: less noise
NOISE = {"noT_d0": 1e-4}


def _closed_loop_inputs(name: str, n: int = 3000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference 40 -> 50 -> 40 rad/s (saturates at i_max = 8 A), 4 A load step, sensor
    noise (0.01 rad/s) and one NaN sample."""
    w = np.full(n, 40.0)
    w[100:] = 50.0
    w[n // 2:] = 40.0
    noise = np.random.default_rng(3).normal(0.0, NOISE.get(name, 0.01), n)
    noise[700] = np.nan
    dist = np.zeros(n)
    dist[n // 3:] = 4.0
    return w, noise, dist


# ---- double: identical to the Python kernel ------------------------------------------------
@needs_cc
@pytest.mark.parametrize("name", list(DESIGNS))
def test_double_matches_python_on_random_sessions(exes, name):
    rst = _config(name).design().rst
    for seed in range(3):
        cmds = random_session(seed, 4000, I_MAX)
        lines, expect = python_reference(rst, I_MAX, cmds)
        got = run(exes[name, "double"], lines)
        assert len(got) == len(expect)
        u_c = np.array([g[0] for g in got])
        u_py = np.array([e[0] for e in expect])
        assert np.max(np.abs(u_c - u_py)) <= 1e-12 * I_MAX
        # fault flag and counter: exactly the Python kernel's
        assert [g[1:] for g in got if len(g) == 3] == [e[1:] for e in expect if len(e) == 3]
        # the session really exercises faults (held periods) and large outputs
        steps = np.array([e for e in expect if len(e) == 3])
        assert np.sum(np.diff(steps[:, 2]) > 0) > 10
        assert np.sum(np.abs(steps[:, 0]) >= 0.5 * I_MAX) > 50


@needs_cc
@pytest.mark.parametrize("name", list(DESIGNS))
def test_double_closed_loop_matches_python(exes, name):
    rst = _config(name).design().rst
    w, noise, dist = _closed_loop_inputs(name)
    got = np.array(run(exes[name, "double"], plant_commands(rst.model, 40.0, w, noise, dist)))
    ref = python_closed_loop(rst, I_MAX, rst.model, 40.0, w, noise, dist)
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) <= 1e-12 * I_MAX
    assert np.max(np.abs(got[:, 1] - ref[:, 1])) <= 1e-12 * np.max(np.abs(ref[:, 1]))
    assert np.any(np.abs(ref[:, 0]) >= I_MAX)  # the limitation network was active
    assert abs(ref[-1, 1] - 40.0) < 1.0  # and the loop settles (integral action)


# ---- float: within a derived bound ------------------------------------------------------------
@needs_cc
@pytest.mark.parametrize("name", list(DESIGNS))
def test_float_closed_loop_within_rounding_bound(exes, name):
    rst = _config(name).design().rst
    # linear regime (limit inactive): the bound is a first-order worst-case bound
    n = 3000
    w = np.full(n, 40.0)
    w[100:] = 41.0
    noise = np.random.default_rng(5).normal(0.0, NOISE.get(name, 0.01), n)
    dist = np.zeros(n)
    dist[n // 2:] = 1.0
    ref, bound = float_error_bound(rst, I_MAX, rst.model, 40.0, w, noise, dist)
    assert np.max(np.abs(ref[:, 0])) < I_MAX
    got = np.array(run(exes[name, "float"], plant_commands(rst.model, 40.0, w, noise, dist)))
    err = np.max(np.abs(got[:, 0] - ref[:, 0]))
    assert 0.0 < err <= bound  # > 0: the float variant really computes in float
    assert bound < 0.1 * I_MAX  # and the bound says something
    # with saturation and a NaN sample the same bound is not proven (clip, held period) but
    # holds on these designs; the fault handling is exact
    w, noise, dist = _closed_loop_inputs(name)
    ref, bound = float_error_bound(rst, I_MAX, rst.model, 40.0, w, noise, dist)
    got = np.array(run(exes[name, "float"], plant_commands(rst.model, 40.0, w, noise, dist)))
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) <= bound


@needs_cc
@pytest.mark.parametrize("name", list(DESIGNS))
def test_float_c_equals_independent_float32_evaluation(exes, name):
    """The compiled float code is exactly IEEE binary32 evaluation of the recursion: numpy
    float32 scalars doing the same operations give the same bits (saturating loop, no NaN)."""
    rst = _config(name).design().rst
    w, noise, dist = _closed_loop_inputs(name)
    noise[~np.isfinite(noise)] = 0.0
    got = np.array(run(exes[name, "float"], plant_commands(rst.model, 40.0, w, noise, dist)))
    emu = float32_closed_loop(rst, I_MAX, rst.model, 40.0, w, noise, dist, "increment")
    assert np.any(np.abs(emu) >= I_MAX)
    np.testing.assert_array_equal(got[:, 0], emu)


def test_float_direct_form_is_much_worse():
    """Why the increment form: on the paper's design the textbook recursion R Δu = gTw - Sy
    in float32 deviates > 100x more from the double controller (measured 550x-3200x,
    benchmarks/results/codegen.md)."""
    rst = _config("paper_Np150").design().rst
    n = 1500
    w = np.full(n, 40.0)
    w[100:] = 41.0
    noise = np.random.default_rng(5).normal(0.0, 0.01, n)
    dist = np.zeros(n)
    ref = python_closed_loop(rst, I_MAX, rst.model, 40.0, w, noise, dist)[:, 0]
    assert np.max(np.abs(ref)) < I_MAX  # linear regime: the direct form has no limit here
    inc = float32_closed_loop(rst, I_MAX, rst.model, 40.0, w, noise, dist, "increment")
    direct = float32_closed_loop(rst, I_MAX, rst.model, 40.0, w, noise, dist, "direct")
    e_inc, e_dir = np.max(np.abs(inc - ref)), np.max(np.abs(direct - ref))
    assert 0.0 < e_inc and e_dir > 100.0 * e_inc


@needs_cc
@pytest.mark.parametrize("name", ["paper_Np150", "paper_Np600", "Nu2_d2"])
def test_float_random_sessions_empirical_bound(exes, name):
    """Open loop (no feedback on the controller's integrator) the rounding accumulates between
    saturation episodes; no a-priori bound is derived. Stated bound 1e-3 i_max for 4000-step
    sessions: measured at most 4.7e-3 A (= 5.9e-4 i_max) on these designs and seeds."""
    rst = _config(name).design().rst
    for seed in range(3):
        cmds = random_session(seed, 4000, I_MAX)
        lines, expect = python_reference(rst, I_MAX, cmds)
        got = run(exes[name, "float"], lines)
        u_c = np.array([g[0] for g in got])
        u_py = np.array([e[0] for e in expect])
        assert np.max(np.abs(u_c - u_py)) <= 1e-3 * I_MAX
        assert [g[1:] for g in got if len(g) == 3] == [e[1:] for e in expect if len(e) == 3]


# ---- build rules -----------------------------------------------------------------------------
@needs_cc
@pytest.mark.parametrize("real", ["double", "float"])
def test_strict_warnings_and_fast_math_refused(tmp_path, real):
    code = generate_from_config(_config("paper_Np150"), prefix="spd", real=real)
    for n, t in code.files().items():
        (tmp_path / n).write_text(t)
    src = str(tmp_path / code.source_name)
    strict = [*CFLAGS, "-Wconversion", "-Wdouble-promotion", "-Wshadow", "-ffreestanding"]
    subprocess.run([CC, *strict, "-c", src, "-o", str(tmp_path / "a.o")], check=True)
    r = subprocess.run([CC, *CFLAGS, "-ffast-math", "-c", src, "-o", str(tmp_path / "b.o")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "fast-math" in r.stderr
    # no libc: the object references no external symbol (nm: "U" lines)
    nm = subprocess.run(["nm", str(tmp_path / "a.o")], capture_output=True, text=True)
    if nm.returncode == 0:
        assert not [ln for ln in nm.stdout.splitlines() if " U " in ln]


def test_generated_text_rules():
    c = _config("paper_Np600")
    d = c.design()
    code = generate_from_config(c, prefix="spd", real="double")
    text = code.header + code.source
    for banned in ("malloc", "#include <math.h>", "stdlib", "stdio", "isfinite(", "gpc_"):
        assert banned not in text
    for api in ("spd_state_t;", "void spd_init(spd_state_t *s, double y0, double u0);",
                "double spd_step(spd_state_t *s, double y, double w);",
                "void spd_set_limit(spd_state_t *s, double u_max);", "uint32_t fault;"):
        assert api in code.header
    for rec in ("fs ", "Np, Nu     600, 1", "lambda     20.0", "delta      0.4",
                "tau = 0.97, order 2", "i_max      8.0 A", f"gpcdrive {__version__}",
                "J_drive = 0.03338"):
        assert rec in code.header
    # coefficients are written exactly: parse the double literals back
    dev = d.rst.deviation_form()
    for cname, key in (("St", "St"), ("gTt", "gTt"), ("Gamma", "Gamma")):
        m = re.search(rf"spd_{cname}\[\d+\] = \{{([^}}]*)\}}", code.source)
        vals = np.array([float(v) for v in m.group(1).split(",")])
        np.testing.assert_array_equal(vals, dev[key])
    m = re.search(r"spd_gT1 = ([^;]*);", code.source)
    assert float(m.group(1)) == dev["gT1"]
    f = generate_from_config(c, real="float")
    lits = re.findall(r"gpc_St\[\d+\] = \{([^}]*)\}", f.source)[0].split(",")
    assert all(v.strip().endswith("f") for v in lits)
    assert np.all(np.float32([float(v.strip()[:-1]) for v in lits]) == np.float32(dev["St"]))


def test_bad_arguments_raise_parameter_error():
    rst = _config("paper_Np150").design().rst
    for bad in ("9x", "", "a-b", "int", "x" * 40, 3):
        with pytest.raises(ParameterError, match="--prefix"):
            generate_c(rst, prefix=bad)
    with pytest.raises(ParameterError, match="--float"):
        generate_c(rst, real="half")
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ParameterError, match="i_max"):
            generate_c(rst, i_max_A=bad)


def test_cli_writes_files_or_nothing(tmp_path):
    r = CliRunner()
    out = tmp_path / "c"
    res = r.invoke(codegen, ["--out", str(out), "--set", "gpc.Np=150", "--prefix", "spd",
                         "--float", "float", "--json"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["spd.c", "spd.h"]
    assert "typedef float spd_real_t;" in (out / "spd.h").read_text()
    for args in (["--prefix", "1x"], ["--float", "half"], ["--set", "gpc.Np=0"],
                 ["--set", "gpc.tau=1.5"], ["--target", "avr"],
                 ["--set", "control.w_max_rad_s=1e40"], ["--set", "control.w_max_rad_s=-1"]):
        bad = tmp_path / ("bad" + str(abs(hash(tuple(args)))))
        res = r.invoke(codegen, ["--out", str(bad), *args])
        assert res.exit_code == 2
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ")
        assert not bad.exists() or not any(bad.iterdir())


@needs_cc
def test_comparison_detects_a_wrong_limitation_network(tmp_path):
    """Mutation check: feeding the *computed* increment v instead of the clipped one into the
    a-history (no limitation network) must be detected by the session comparison."""
    c = _config("paper_Np150")
    rst = c.design().rst
    code = generate_from_config(c)
    good = "const gpc_real_t a = u - s->u_prev;"
    assert good in code.source
    mutant = type(code)(code.prefix, code.real, code.header,
                        code.source.replace(good, "const gpc_real_t a = s->v_pend;"))
    exe = build(mutant, tmp_path)
    lines, expect = python_reference(rst, I_MAX, random_session(0, 4000, I_MAX))
    got = run(exe, lines)
    assert np.max(np.abs(np.array([g[0] for g in got]) - [e[0] for e in expect])) > 0.1


def test_cli_require_stable(tmp_path):
    # fs = 3 kHz, Np = 200 with the preset weights: nominal max |pole| = 1.000056 (> 1)
    r = CliRunner()
    out = tmp_path / "u"
    res = r.invoke(codegen, ["--out", str(out), "--set", "gpc.Np=200",
                         "--require-stable"])
    assert res.exit_code == 1
    assert "unstable" in res.output and not out.exists()
    res = r.invoke(codegen, ["--out", str(out), "--set", "gpc.Np=200"])
    assert res.exit_code == 0 and "warning: nominal closed loop is unstable" in res.output


@needs_cc
def test_c_specific_input_handling(exes):
    """Where C cannot raise: a non-finite gpc_init argument is replaced by 0, fault flag set;
    invalid gpc_set_limit values are ignored (the Python class raises for both)."""
    exe = exes["paper_Np150", "double"]
    out = run(exe, ["i nan 1.0", "s 0.0 0.0", "i 40.0 inf", "s 40.0 40.0",
                    "i 40.0 100.0", "s 40.0 40.0",           # u0 clipped to i_max = 8
                    "l 0.0", "l -3.0", "l nan", "l inf", "s 40.0 40.0",
                    "l 2.0", "s 40.0 40.0"])
    assert out[0] == [1.0, 1.0, 0.0]            # y0 -> 0, u0 = 1 kept: steady at (0, 1 A)
    assert out[1] == [0.0, 1.0, 0.0]            # y0 = 40 kept, u0 -> 0: steady at (40, 0)
    assert out[2][0] == 8.0 and out[2][1] == 0.0
    assert out[3][0] == 8.0                      # invalid limits ignored: still +-8 A
    assert out[4][0] == 2.0                      # valid limit applied


@needs_cc
def test_two_prefixes_link_into_one_program(tmp_path):
    """Two controllers (e.g. two axes) in one firmware: no symbol clashes."""
    objs = []
    for prefix, ov in (("ax1", ["gpc.Np=150"]), ("ax2", ["gpc.Np=600"])):
        code = generate_from_config(config.load(overrides=ov), prefix=prefix)
        for n, t in code.files().items():
            (tmp_path / n).write_text(t)
        o = tmp_path / f"{prefix}.o"
        subprocess.run([CC, *CFLAGS, "-c", str(tmp_path / code.source_name), "-o", str(o)],
                       check=True)
        objs.append(str(o))
    (tmp_path / "main.c").write_text(
        '#include "ax1.h"\n#include "ax2.h"\nint main(void) { ax1_state_t a; ax2_state_t b;\n'
        'ax1_init(&a, 40.0, 0.0); ax2_init(&b, 40.0, 0.0);\n'
        'return (ax1_step(&a, 40.0, 41.0) > 0.0 && ax2_step(&b, 40.0, 41.0) > 0.0) ? 0 : 1; }\n')
    exe = tmp_path / "main"
    subprocess.run([CC, *CFLAGS, "-o", str(exe), str(tmp_path / "main.c"), *objs], check=True)
    assert subprocess.run([str(exe)]).returncode == 0
