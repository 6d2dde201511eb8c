"""Glitch safety of the generated C (issue #11, 5.1), double and float, against the Python
runtime: the same plausibility bound, clamp and hold, bit for bit, and bounded recovery.

Expected values: the double C closed loop must equal :func:`python_closed_loop` exactly (same
operations, IEEE binary64, no FMA contraction); the float C loop must equal the independent
numpy-float32 evaluation :func:`float32_closed_loop` exactly (it emulates the hold too). The
recovery bound N is :func:`recovery_steps` (stated in docs/codegen.md), the tolerance 1e-3 A.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tooling import require_tools

import gpcdrive as g
from gpcdrive.codegen import generate_c
from gpcdrive.codegen.verify import (
    build,
    float32_closed_loop,
    plant_commands,
    python_closed_loop,
    recovery_steps,
    run,
)

W_MAX = 607.2  # rad/s: config default 4 x plant.speed_rated_rad_s
I_MAX = 8.0
TOL = 1e-3
G_FIRST, G_LAST = 20, 300
HUGE = [math.nan, math.inf, -math.inf, 1e300, -2e306, 1.78e308, 5e36, 1e6, 1e3]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    require_tools("cc")
    m = g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1)
    d = g.design_gpc(m, g.GPCSettings(N_p=100), warn_unstable=False)  # max |z| = 0.98992
    N = recovery_steps(d.rst, I_MAX, TOL)
    n = G_LAST + N + 20
    exes = {}
    for real in ("double", "float"):
        code = generate_c(d, real=real, i_max_A=I_MAX, w_max_rad_s=W_MAX)
        exes[real] = build(code, tmp_path_factory.mktemp(f"glitch_{real}"))
    w = np.full(n, 40.0)
    w[10:] = 45.0
    zeros = np.zeros(n)
    refs = {real: np.array(run(exe, plant_commands(d.rst.model, 40.0, w, zeros, zeros)))[:, 0]
            for real, exe in exes.items()}
    return d, N, n, w, exes, refs


glitch_value = st.one_of(st.sampled_from(HUGE), st.floats(-550.0, 550.0, allow_nan=False))
glitch = st.tuples(st.integers(G_FIRST, G_LAST - 1), st.sampled_from(["y", "w"]), glitch_value)


@settings(max_examples=15, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(gl=st.lists(glitch, min_size=1, max_size=5))
def test_c_glitch_sequences_match_python_and_recover(setup, gl):
    """Random glitches on the measurement (additive: NaN, ±inf, huge finite, or a plausible
    wrong value within ±550 rad/s of the true speed) and on the reference."""
    d, N, n, w0, exes, refs = setup
    w, noise, dist = w0.copy(), np.zeros(n), np.zeros(n)
    for t, ch, val in gl:
        if ch == "y":
            noise[t] = val
        else:
            w[t] = val if not (abs(val) < 550.0) else w[t] + val
    cmds = plant_commands(d.rst.model, 40.0, w, noise, dist)
    got_d = np.array(run(exes["double"], cmds))[:, 0]
    got_f = np.array(run(exes["float"], cmds))[:, 0]
    py = python_closed_loop(d.rst, I_MAX, d.rst.model, 40.0, w, noise, dist, y_max=W_MAX)[:, 0]
    np.testing.assert_array_equal(got_d, py)                      # double: bit-identical
    emu = float32_closed_loop(d.rst, I_MAX, d.rst.model, 40.0, w, noise, dist, y_max=W_MAX)
    np.testing.assert_array_equal(got_f, emu)                     # float: bit-identical
    t_rec = max(t for t, _, _ in gl) + N
    for got, real in ((got_d, "double"), (got_f, "float")):
        assert np.all(np.isfinite(got)) and np.all(np.abs(got) <= I_MAX)
        assert np.max(np.abs(got[t_rec:] - refs[real][t_rec:])) <= TOL, real


def test_c_issue_examples(setup):
    """The campaign's single huge samples (y ≈ 2e306 double, 5e36 float, w ≈ 1.78e308): held
    one period, then the C run continues exactly like the glitch-free one (state frozen)."""
    d, N, n, w0, exes, refs = setup
    for ch, val in (("y", 2e306), ("y", 5e36), ("w", 1.78e308), ("y", -1e6)):
        w, noise = w0.copy(), np.zeros(n)
        if ch == "y":
            noise[150] = val
        else:
            w[150] = val
        cmds = plant_commands(d.rst.model, 40.0, w, noise, np.zeros(n))
        for real, exe in exes.items():
            got = np.array(run(exe, cmds))[:, 0]
            assert got[150] == got[149]  # held
            assert np.max(np.abs(got[150 + N:] - refs[real][150 + N:])) <= TOL


def test_c_huge_realised_output_is_clamped_like_python(setup):
    """#11 5.1 in C: gpc_compute(40, 40); gpc_update(1e308); then 2000 x gpc_step(40, 40): the
    same outputs and fault counts as the Python RSTController (no fault, no lock-up)."""
    d, N, n, w0, exes, refs = setup
    cmds = ["i 40 0", "c 40 40", "u 1e308"] + ["s 40 40"] * 2000
    ctl = g.RSTController(d, I_MAX, y0=40.0, y_max=W_MAX)
    ctl.compute(40.0, 40.0)
    ctl.update(1e308)
    py = [ctl.step(40.0, 40.0) for _ in range(2000)]
    got = run(exes["double"], cmds)
    assert len(got[0]) == 1  # the compute line (requested output)
    steps = np.array(got[1:])
    np.testing.assert_array_equal(steps[:, 0], py)
    assert np.all(steps[:, 2] == 0) and ctl.fault_count == 0
    assert abs(py[-1]) < I_MAX
