"""Analysis benchmark: paper Table II (per-step time vs N_p, both runtime forms) and the speed of
the analysis calls an auto-tuner makes in its inner loop.

Run: ``python benchmarks/bench_analysis.py [--quick]`` → results/analysis.json, .md.
Table II times are per Python call of ``ctl.step(y, w)`` (call overhead included) from
:func:`gpcdrive.studies.tuning.computation_time_table`; the RST and literal forms are measured
side by side for each N_p in the same run.
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import best_of, write

from gpcdrive import config as cfg
from gpcdrive.analysis.robustness import (
    load_ratio_sweep,
    resonant_pole_damping,
    stability_boundary,
)
from gpcdrive.analysis.sensitivity import sensitivities
from gpcdrive.studies.tuning import computation_time_table

# paper Table II: (fs kHz, Np, t_calc us) on the dSPACE DS1103
PAPER = {(2, 150): 29.0, (2, 1000): 113.0, (3, 200): 35.0, (3, 600): 73.0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    n_steps = 3000 if args.quick else 20000
    repeat = 3 if args.quick else 7

    table_rows = []
    payload_rows = []
    for fs_khz, nps in ((2, [150, 1000]), (3, [200, 600])):
        c = cfg.load(overrides=[f"control.fs={fs_khz * 1000.0}"])
        for r in computation_time_table(c, nps, n_steps=n_steps, repeat=repeat):
            paper = PAPER[(fs_khz, r["Np"])]
            payload_rows.append({"fs_khz": fs_khz, **r, "paper_t_calc_us": paper})
            table_rows.append([fs_khz, r["Np"], r["t_rst_us"], r["t_time_domain_us"],
                               r["ratio"], paper])

    c = cfg.load()
    d = c.design()
    plant = c.plant()
    ratios = np.linspace(0.5, 1.5, 11)
    rep = 5 if args.quick else 20
    calls = {
        "design (Np = 600)": lambda: c.design(),
        "sensitivities, 2000 frequencies": lambda: sensitivities(d.rst, n_freq=2000),
        "sensitivities + 6 peaks": lambda: sensitivities(d.rst, n_freq=2000).summary(),
        "closed-loop poles (nominal)": lambda: d.rst.poles(),
        "resonant_pole_damping": lambda: resonant_pole_damping(d.rst.poles(), d.Ts),
        "load_ratio_sweep, 11 ratios (incl. small gain)": lambda: load_ratio_sweep(
            d, plant, ratios, n_freq=2000),
        "stability_boundary J_load [0.5, 1.5]": lambda: stability_boundary(d, plant, 0.5, 1.5),
    }
    speed = {name: best_of(fn, repeat=rep) * 1e3 for name, fn in calls.items()}

    write("analysis", {"table_ii": payload_rows, "analysis_call_ms": speed}, [
        ("Table II: per-step computation time vs N_p (this machine, per Python call)",
         ["fs kHz", "Np", "RST us", "literal law us", "literal / RST", "paper t_calc us"],
         table_rows),
        (f"Analysis calls (best of {rep}, ms)", ["call", "ms"],
         [[k, v] for k, v in speed.items()]),
    ])


if __name__ == "__main__":
    main()
