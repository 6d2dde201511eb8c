"""Core benchmark: GPC design time vs N_p, and per-step time of both runtime forms.

Run: ``python benchmarks/bench_core.py [--quick]`` → results/core.json, results/core.md.
Per-step times are per *Python call* of ``ctl.step(y, w)`` (loop overhead included), both
forms measured side by side in the same run by
:func:`gpcdrive.studies.tuning.computation_time_table` (also behind ``gpcdrive bench`` and
Table II of ``gpcdrive reproduce``).
"""

from __future__ import annotations

import argparse
import time

from _common import best_of, write

import gpcdrive as g
from gpcdrive import config
from gpcdrive.studies.tuning import computation_time_table

TARGETS = {"rst_ratio_1000_150": 1.1, "rst_step_us": 1.5, "design_ms_1000": 2.0,
           "design_ms_10000": 20.0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    model = g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1)
    # warm-up: JIT compile (cached on disk after the first run)
    t0 = time.perf_counter()
    d0 = g.design_gpc(model, g.GPCSettings(N_p=150), warn_unstable=False)
    g.RSTController(d0).step(0.0, 1.0)
    g.TimeDomainGPC(d0).step(0.0, 1.0)
    jit_s = time.perf_counter() - t0

    design_rows, design = [], {}
    for Np in (150, 600, 1000, 10000):
        s = g.GPCSettings(N_p=Np)
        t = best_of(lambda s=s: g.design_gpc(model, s, warn_unstable=False),
                    repeat=5 if args.quick else 20)
        design[Np] = t
        design_rows.append([Np, t * 1e3])

    n = 20000 if args.quick else 100000
    rep = 3 if args.quick else 7
    step_rows, steps = [], {}
    # the same timing as `gpcdrive bench` and Table II of `gpcdrive reproduce`
    for r in computation_time_table(config.load(), (150, 600, 1000), n_steps=n, repeat=rep):
        steps[r["Np"]] = {"rst_us": r["t_rst_us"], "literal_us": r["t_time_domain_us"]}
        step_rows.append([r["Np"], r["t_rst_us"], r["t_time_domain_us"], r["ratio"]])

    ratio = steps[1000]["rst_us"] / steps[150]["rst_us"]
    summary = {
        "jit_and_first_call_s": jit_s,
        "design_ms": {str(k): v * 1e3 for k, v in design.items()},
        "step_us": {str(k): v for k, v in steps.items()},
        "rst_ratio_1000_150": ratio,
        "targets": TARGETS,
        "met": {
            "rst_ratio_1000_150": ratio <= TARGETS["rst_ratio_1000_150"],
            "rst_step_us": max(v["rst_us"] for v in steps.values()) <= TARGETS["rst_step_us"],
            "design_ms_1000": design[1000] * 1e3 <= TARGETS["design_ms_1000"],
            "design_ms_10000": design[10000] * 1e3 <= TARGETS["design_ms_10000"],
        },
    }
    write("core", summary, [
        ("GPC design time (Nu = 1, default preset)", ["Np", "design [ms]"], design_rows),
        ("Per-step time per Python call, side by side",
         ["Np", "RST [µs]", "literal law [µs]", "literal / RST"], step_rows),
        ("Targets", ["what", "target", "measured", "met"], [
            ["RST step ratio Np=1000/150", 1.1, ratio, summary["met"]["rst_ratio_1000_150"]],
            ["RST µs per call (max)", 1.5, max(v["rst_us"] for v in steps.values()),
             summary["met"]["rst_step_us"]],
            ["design ms Np=1000", 2.0, design[1000] * 1e3, summary["met"]["design_ms_1000"]],
            ["design ms Np=10000", 20.0, design[10000] * 1e3, summary["met"]["design_ms_10000"]],
        ]),
    ])


if __name__ == "__main__":
    main()
