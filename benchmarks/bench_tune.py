"""Tuning benchmark: wall time of the default ``gpcdrive tune`` search and candidates per second.

Run: ``python benchmarks/bench_tune.py [--quick]`` → results/tune.json, results/tune.md.

Measured in one run, side by side:

* per-candidate cost of the two stages (analysis only: design + poles + sensitivities of every
  plant of the set; full: + 6 time simulations), in this process;
* the same coarse batch on 1 worker (in-process) and on 2 worker processes (speed-up);
* the default search of the kiel2010 preset (``[tune]`` defaults: 2048 Sobol points + 150
  refinement candidates, then re-verification) on 2 workers — target <= 60 s.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

from _common import best_of, write

from gpcdrive import config as cfg
from gpcdrive.tune import TuneProblem, TuneSpec, evaluate, search, tune
from gpcdrive.tune.search import sobol_candidates

TARGET_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    c = cfg.load()
    problem = TuneProblem.from_config(c)
    t = c["tune"]
    n_samples = 256 if args.quick else t["samples"]
    budget = 30 if args.quick else t["refine_budget"]

    # warm-up (numba kernels are cached on disk; this loads them)
    t0 = time.perf_counter()
    feasible = {"Np": 100, "Nu": 3, "lam": 2.5, "delta": 1.0, "tau": 0.97, "T_order": 2}
    evaluate(feasible, problem)
    warm_s = time.perf_counter() - t0

    ana = TuneProblem.from_config(c, simulate=False)
    cands = sobol_candidates(problem.space, 64, seed=1)
    t_ana = best_of(lambda: [evaluate(x, ana) for x in cands], repeat=3) / len(cands)
    # no analysis bounds: every stable candidate goes on to the 6 simulations
    loose = TuneProblem(c.data, problem.uncertainty,
                        TuneSpec(max_pole_magnitude=1.0, zeta_min=0.0, zeta_min_all_modes=0.0,
                                 S_un_peak_db_max=None,
                                 S_yn_peak_db_max=None), problem.space, problem.n_freq)
    r = evaluate(feasible, loose)
    t_full = best_of(lambda: evaluate(feasible, loose), repeat=5)
    n_runs = len(loose.simulation_cases())
    stage_rows = [["analysis only (design, poles, S_un/S_yn on 5 plants)", t_ana * 1e3],
                  [f"analysis + simulations (stage reached: {r['stage']}, {n_runs} runs of "
                   f"{2 * problem.hold_s:g} s)", t_full * 1e3]]

    n_cmp = 128 if args.quick else 512
    scal = {}
    t0 = time.perf_counter()
    rec = search(problem, n_samples=n_cmp, refine_budget=0, workers=1)
    scal[1] = (time.perf_counter() - t0, rec["n_evaluated"])
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as ex:
        list(ex.map(evaluate, [feasible] * 2, [problem] * 2))  # start + warm both workers
        pool_start_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        rec = search(problem, n_samples=n_cmp, refine_budget=0, executor=ex)
        scal[2] = (time.perf_counter() - t0, rec["n_evaluated"])
    speedup = scal[1][0] / scal[2][0]
    scal_rows = [[w, n, s, n / s] for w, (s, n) in scal.items()]

    t0 = time.perf_counter()
    s = tune(problem, n_samples=n_samples, refine_budget=budget, n_starts=t["refine_starts"],
             seed=t["seed"], workers=2, verify_points=c["analysis"]["ratio_points"],
             max_pareto=t["max_pareto"])
    wall = time.perf_counter() - t0
    st = s["settings"]
    summary = {
        "quick": args.quick,
        "load_average_1min_at_end": os.getloadavg()[0],
        "warm_up_s": warm_s,
        "per_candidate_ms": {"analysis_only": t_ana * 1e3, "full": t_full * 1e3},
        "scaling": {str(w): {"wall_s": v[0], "candidates": v[1]} for w, v in scal.items()},
        "speedup_2_workers": speedup,
        "pool_start_s": pool_start_s,
        "default_search": {
            "samples": n_samples, "refine_budget": budget,
            "candidates_evaluated": s["candidates_evaluated"],
            "candidates_feasible": s["candidates_feasible"],
            "search_time_s": s["search_time_s"], "wall_time_s": wall,
            "candidates_per_s": s["candidates_per_s"], "found": s["found"],
            "settings": st,
            **{k: s[k] for k in ("max_pole_magnitude_over_set", "min_damping_over_set",
                                 "overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm",
                                 "S_un_peak_db", "S_yn_peak_db")},
        },
        "target_wall_s": TARGET_S,
        "met": wall <= TARGET_S,
    }
    load = os.getloadavg()[0]
    write("tune", summary, [
        ("Machine load", ["1-min load average at the end (2 cores; other jobs share them)"],
         [[load]]),
        ("Per-candidate cost (one process)", ["stage", "ms per candidate"], stage_rows),
        (f"Coarse stage, {n_cmp} Sobol candidates, side by side (pool started and warmed "
         f"beforehand: {pool_start_s:.2f} s, not included)",
         ["workers", "candidates", "wall [s]", "candidates/s"], scal_rows),
        ("Default search (kiel2010, [tune] defaults), 2 workers",
         ["samples", "refine budget", "evaluated", "feasible", "search [s]",
          "total incl. re-verification [s]", "candidates/s", "target [s]", "met"],
         [[n_samples, budget, s["candidates_evaluated"], s["candidates_feasible"],
           s["search_time_s"], wall, s["candidates_per_s"], TARGET_S, wall <= TARGET_S]]),
        ("Chosen design", ["Np", "Nu", "lam", "delta", "tau", "n", "max|z|", "zeta_min",
                           "settling [s]", "overshoot [%]", "S_un peak [dB]"],
         [[st["Np"], st["Nu"], st["lam"], st["delta"], st["tau"], st["T_order"],
           s["max_pole_magnitude_over_set"], s["min_damping_over_set"], s["settling_time_s"],
           s["overshoot_pct"], s["S_un_peak_db"]]]),
    ])


if __name__ == "__main__":
    main()
