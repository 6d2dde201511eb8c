"""Codegen benchmark: ns per generated ``gpc_step`` call vs N_p, double and float, cc -O2.

Run: ``python benchmarks/bench_codegen.py [--quick]`` → results/codegen.json, results/codegen.md.

The generated ``gpc.c`` is compiled as its own translation unit (no LTO), so each period is a
real, not inlined, function call. Inputs are a precomputed table of 4096 speed samples (40 rad/s
± 0.5 rad/s ripple and noise, the reference toggling 40/50 rad/s every 512 periods, so the limit
is active part of the time); every output is summed into a ``volatile`` sink so the loop cannot
be optimised away. All C variants are built first and then run round-robin (the machine is
shared); the best round is reported. Alongside, in the same
run: the Python ``RSTController.step`` per call and the numba kernel ``rst_step`` in a compiled
loop, and the paper's DS1103 figures (Table II; different hardware: a 1 GHz PowerPC 750GX board
evaluating the literal law with its O(N_p) free response, not this RST form).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from _common import best_of, write
from numba import njit

from gpcdrive import config
from gpcdrive.cli.codegen import codegen_args
from gpcdrive.codegen import generate_c, verify
from gpcdrive.control import kernels as k
from gpcdrive.control.rst import RSTController
from gpcdrive.errors import UnstableDesignWarning

TARGET_NS = 20.0
PAPER_US = {(2000, 150): 29.0, (2000, 1000): 113.0, (3000, 200): 35.0, (3000, 600): 73.0}
CASES = [(2000, 150), (2000, 600), (2000, 1000), (3000, 200), (3000, 600)]

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "gpc.h"

#define NTAB 4096
static double ytab[NTAB], wtab[NTAB];
volatile double sink;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 10000000L;
    int reps = argc > 2 ? atoi(argv[2]) : 5;
    unsigned long x = 12345u;
    double best = 1e30;
    int i, r;
    gpc_state_t s;
    for (i = 0; i < NTAB; ++i) {
        x = x * 6364136223846793005ul + 1442695040888963407ul;
        wtab[i] = ((i / 512) % 2) ? 50.0 : 40.0;
        ytab[i] = 40.0 + 0.5 * (double)((i % 97) - 48) / 48.0
                  + 1e-3 * ((double)(x >> 11) / 9007199254740992.0 - 0.5);
    }
    for (r = 0; r < reps; ++r) {
        double acc = 0.0, t0, t1;
        long t;
        gpc_init(&s, 40.0, 0.0);
        t0 = now();
        for (t = 0; t < n; ++t) {
            acc += gpc_step(&s, ytab[t & (NTAB - 1)], wtab[t & (NTAB - 1)]);
        }
        t1 = now();
        sink = acc;
        if ((t1 - t0) / (double)n < best) best = (t1 - t0) / (double)n;
    }
    printf("%.6g %u\n", best * 1e9, (unsigned)s.fault);
    return 0;
}
"""


@njit(cache=True)
def _numba_loop(coef, state, ys, ws, n):
    acc = 0.0
    m = ys.size
    for t in range(n):
        acc += k.rst_step(coef, state, ys[t % m], ws[t % m])
    return acc


def _inputs(m: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    i = np.arange(m)
    w = np.where((i // 512) % 2 == 1, 50.0, 40.0)
    y = 40.0 + 0.5 * ((i % 97) - 48) / 48.0 + 1e-3 * (np.random.default_rng(1).random(m) - 0.5)
    return y, w


def c_build(cc: str, code, d: Path) -> tuple[Path, int]:
    """Compile the generated code (as gpc.*) with the bench main; the exe and its text bytes."""
    d.mkdir()
    (d / "gpc.h").write_text(code.header)
    (d / "gpc.c").write_text(code.source)
    (d / "bench.c").write_text(BENCH_C)
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    subprocess.run([cc, *flags, "-c", str(d / "gpc.c"), "-o", str(d / "gpc.o")], check=True)
    subprocess.run([cc, "-std=c99", "-O2", "-o", str(d / "bench"), str(d / "bench.c"),
                    str(d / "gpc.o")], check=True)
    size = 0
    if shutil.which("size"):
        out = subprocess.run(["size", str(d / "gpc.o")], capture_output=True, text=True)
        if out.returncode == 0:
            size = int(out.stdout.splitlines()[1].split()[0])
    return d / "bench", size


def c_ns(exe: Path, n: int) -> float:
    """ns per call of one run of ``n`` periods (best of 2 inside the program)."""
    out = subprocess.run([str(exe), str(n), "2"], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


def float_accuracy(cc: str, work: Path) -> tuple[list[list[object]], dict[str, object]]:
    """Max |u_float - u_double| (A) in closed loop on the paper's designs, linear regime."""
    rows, res = [], {}
    n = 3000
    w = np.full(n, 40.0)
    w[100:] = 41.0
    noise = np.random.default_rng(5).normal(0.0, 0.01, n)
    dist = np.zeros(n)
    dist[n // 2:] = 1.0
    for fs, Np in ((2000, 150), (3000, 600)):
        c = config.load(overrides=[f"control.fs={fs}", f"gpc.Np={Np}"])
        rst = c.design().rst
        ref, bound = verify.float_error_bound(rst, 8.0, rst.model, 40.0, w, noise, dist)
        exe = verify.build(generate_c(**codegen_args(c), real="float"), work / f"acc_{fs}_{Np}",
                           cc=cc)
        got = np.array(verify.run(exe, verify.plant_commands(rst.model, 40.0, w, noise, dist)))
        inc = verify.float32_closed_loop(rst, 8.0, rst.model, 40.0, w, noise, dist, "increment")
        direct = verify.float32_closed_loop(rst, 8.0, rst.model, 40.0, w, noise, dist, "direct")
        e_c = float(np.max(np.abs(got[:, 0] - ref[:, 0])))
        e_dir = float(np.max(np.abs(direct - ref[:, 0])))
        res[f"{fs}_{Np}"] = {
            "max_abs_u_A": float(np.max(np.abs(ref[:, 0]))),
            "increment_form_c_float_err_A": e_c,
            "emulation_equals_c_bitwise": bool(np.array_equal(inc, got[:, 0])),
            "first_order_bound_A": bound,
            "direct_form_float_err_A": e_dir,
            "direct_over_increment": e_dir / e_c,
        }
        rows.append([fs, Np, float(np.max(np.abs(ref[:, 0]))), e_c, bound, e_dir, e_dir / e_c,
                     "yes" if res[f"{fs}_{Np}"]["emulation_equals_c_bitwise"] else "NO"])
    return rows, res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    cc = shutil.which("cc")
    if cc is None:
        print("no C compiler `cc` on PATH: nothing to measure", file=sys.stderr)
        sys.exit(1)
    n = 2_000_000 if args.quick else 10_000_000
    reps = 3 if args.quick else 9
    cases = CASES[:3] if args.quick else CASES
    y, w = _inputs()
    rows, res = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        exes, sizes, designs = {}, {}, {}
        for fs, Np in cases:
            c = config.load(overrides=[f"control.fs={fs}", f"gpc.Np={Np}"])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UnstableDesignWarning)  # reported as a column
                designs[fs, Np] = c.design(warn_unstable=False)
                for real in ("double", "float"):
                    code = generate_c(**codegen_args(c), real=real)
                    exes[fs, Np, real], sizes[fs, Np, real] = c_build(
                        cc, code, work / f"{fs}_{Np}_{real}")
        # all C variants interleaved, round-robin, best of `reps` rounds: the machine is shared
        best = dict.fromkeys(exes, float("inf"))
        for _ in range(reps):
            for key, exe in exes.items():
                best[key] = min(best[key], c_ns(exe, n))
        for fs, Np in cases:
            d = designs[fs, Np]
            ns = {real: best[fs, Np, real] for real in ("double", "float")}
            size = sizes[fs, Np, "double"]
            ctl = RSTController(d, 8.0, y0=40.0)
            coef, state = ctl.coef.copy(), ctl.state.copy()
            _numba_loop(coef, state, y, w, 10)  # compile / load cache
            nn = n // 4
            numba_ns = best_of(lambda c=coef, s=state, m=nn: _numba_loop(c, s, y, w, m),
                               repeat=reps) / nn * 1e9
            yl, wl = y.tolist(), w.tolist()

            def py_loop(ctl=ctl, yl=yl, wl=wl) -> None:
                for yi, wi in zip(yl, wl, strict=True):
                    ctl.step(yi, wi)

            py_ns = best_of(py_loop, repeat=reps) / len(yl) * 1e9
            paper = PAPER_US.get((fs, Np))
            res[f"{fs}_{Np}"] = {
                "fs_hz": fs, "Np": Np, "c_double_ns": ns["double"], "c_float_ns": ns["float"],
                "numba_kernel_ns": numba_ns, "python_call_ns": py_ns,
                "text_bytes_double": size, "text_bytes_float": sizes[fs, Np, "float"],
                "paper_ds1103_us": paper,
                "paper_over_c_double": (paper * 1e3 / ns["double"]) if paper else None,
                "stable": d.rst.stable,
            }
            rows.append([fs, Np, ns["double"], ns["float"], numba_ns, py_ns,
                         size, "yes" if d.rst.stable else "NO", paper if paper else "-",
                         f"{paper * 1e3 / ns['double']:.0f}x" if paper else "-"])
        acc_rows, acc = float_accuracy(cc, work)
    c_all = [v["c_double_ns"] for v in res.values()] + [v["c_float_ns"] for v in res.values()]
    at = {v["Np"]: v["c_double_ns"] for v in res.values() if v["fs_hz"] == 2000}
    summary = {
        "compiler": subprocess.run([cc, "--version"], capture_output=True,
                                   text=True).stdout.splitlines()[0],
        "flags": "-std=c99 -O2 (gpc.c as its own translation unit, no LTO)",
        "calls_per_run": n, "rounds": reps,
        "cases": res,
        "float_accuracy": acc,
        "flat_ratio_double_1000_150": at[1000] / at[150],
        "target_ns": TARGET_NS,
        "met": {"max_ns": max(c_all) <= TARGET_NS},
        "timestamp_unix": time.time(),
    }
    write("codegen", summary, [
        ("ns per control period, side by side (best of reps)",
         ["fs [Hz]", "Np", "C double [ns]", "C float [ns]", "numba kernel [ns]",
          "Python call [ns]", "gpc.o text [B]", "nominally stable", "paper DS1103 [µs]",
          "paper / C double"],
         rows),
        ("float32 controller vs double, closed loop (step 40 -> 41 rad/s, 1 A load step, "
         "0.01 rad/s noise; limit inactive), max |u_float - u_double| [A]",
         ["fs [Hz]", "Np", "max abs u [A]", "increment form (gpc.c float)",
          "first-order bound", "direct RST form (emulated)", "direct / increment",
          "emulation == C bitwise"], acc_rows),
        ("Targets", ["what", "target", "measured", "met"], [
            ["max ns per gpc_step (C, both precisions)", TARGET_NS, max(c_all),
             summary["met"]["max_ns"]],
            ["C double ns Np=1000 / Np=150 (flat in Np)", 1.0,
             summary["flat_ratio_double_1000_150"], "-"],
        ]),
    ])


if __name__ == "__main__":
    main()
