"""The float controller on an ARM Cortex-M4F (QEMU mps2-an386), against the host float build.

Expected values: target and host must print the same float bit patterns (IEEE binary32 on both,
no FMA contraction, same operation order) — shown to be a real check by the FMA mutant, which
differs. Size and instruction targets are the issue's (≤ 2 kB .text, ≤ 200 instructions per
step); the QEMU count is cross-checked against the static disassembly (a step cannot execute
more instructions than the straight-line function holds) and is flat in N_p because the RST
degrees do not depend on N_p.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner
from tooling import require_tools

import gpcdrive as g
from gpcdrive.cli.codegen import codegen
from gpcdrive.codegen.cortex_m4 import TOOLS, build_and_run, recorded_inputs

W_MAX = 607.2
I_MAX = 8.0


@pytest.fixture(autouse=True)
def _tools():
    require_tools("cc", *TOOLS)


def _design(Np: int):
    m = g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Np = 1000 is nominally unstable at these weights
        return g.design_gpc(m, g.GPCSettings(N_p=Np), warn_unstable=False)


def test_cli_cortex_m4_bit_identical_small_and_fast(tmp_path):
    out = tmp_path / "m4"
    r = CliRunner().invoke(codegen, ["--target", "cortex-m4", "--out", str(out), "--json",
                                     "--set", "gpc.Np=600"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.output)
    assert info["bit_identical"] is True and info["steps"] == 3000 and info["float"] == "float"
    assert info["ctl_text_bytes"] <= 2048 and info["insns_per_step_max"] <= 200
    assert info["insns_per_step_max"] <= info["step_fn_insns_static"]
    saved = json.loads((out / "cortex_m4.json").read_text())
    assert saved["insns_per_step_max"] == info["insns_per_step_max"]
    for name in ("gpc.c", "gpc.h", "harness.c", "startup.c", "mps2_an386.ld", "harness.elf"):
        assert (out / name).is_file()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # temp dir removed
    r = CliRunner().invoke(codegen, ["--target", "cortex-m4", "--out", str(tmp_path / "x"),
                                     "--float", "double"])
    assert r.exit_code == 2 and r.output.strip().startswith("error: ")


def test_flat_in_Np_and_equal_to_python_within_float_rounding():
    """Np = 50, 150, 600, 1000: the same code size and the same instructions per step; the
    target's outputs stay within 1e-3 i_max of the double Python controller that recorded the
    inputs (open loop replay: no a-priori bound, stated as in test_codegen_c)."""
    seen = set()
    for Np in (50, 150, 600, 1000):
        d = _design(Np)
        y, w = recorded_inputs(d, I_MAX, W_MAX, 40.0, 600)
        r = build_and_run(d, y, w, y0=40.0, i_max_A=I_MAX, w_max_rad_s=W_MAX, count_steps=20)
        assert r.identical, Np
        assert len(r.insns_per_step) == 20 and len(set(r.insns_per_step)) == 1
        seen.add((r.ctl_text_bytes, r.step_fn_bytes, r.insns_per_step[0]))
        py = g.RSTController(d, I_MAX, y0=40.0, y_max=W_MAX).run(y, w)
        assert np.max(np.abs(r.outputs() - py)) <= 1e-3 * I_MAX
        fc = [int(ln.split()[1]) for ln in r.target_lines]
        assert fc[-1] == 2  # the NaN and the implausible sample were held
    assert len(seen) == 1, seen  # flat in Np
    (ctl_bytes, fn_bytes, insns), = seen
    assert ctl_bytes <= 2048 and fn_bytes < ctl_bytes and 50 <= insns <= 200


def test_fma_contraction_breaks_bit_identity():
    """Mutation check: the comparison detects a target built with FMA contraction
    (-ffp-contract=fast fuses v -= c*x into VFMS), so 'identical' is not vacuous."""
    d = _design(150)
    y, w = recorded_inputs(d, I_MAX, W_MAX, 40.0, 400)
    r = build_and_run(d, y, w, y0=40.0, w_max_rad_s=W_MAX, target_flags=("-ffp-contract=fast",))
    assert not r.identical
    assert sum(a != b for a, b in zip(r.target_lines, r.host_lines, strict=True)) > 40
