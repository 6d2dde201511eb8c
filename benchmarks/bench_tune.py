"""Tuning benchmark: wall time of the default ``gpcdrive tune`` search and candidates per second.

Run: ``python benchmarks/bench_tune.py [--quick]`` → results/tune.json, results/tune.md.

Measured in one run, side by side:

* per-candidate cost of the two stages (analysis only: design + poles + sensitivities of every
  plant of the set; full: + 6 time simulations), in this process;
* the same coarse batch on 1 worker (in-process) and on 2 worker processes (speed-up);
* side by side on 2 workers: the GPC-only search + re-verification of the paper's structure
  (:func:`gpcdrive.tuner.search.tune`, the tuner before issue #14) and the default
  ``gpcdrive tune`` (:func:`gpcdrive.tuner.duel.tune`: PI search, GPC search over the open
  structures, duel refinement, re-verification of both fronts) — target <= 60 s for the
  latter, PI search included. The 1-min load average is recorded before and after: the
  machine is shared.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

from _common import best_of, write

from gpcdrive import config as cfg
from gpcdrive.tuner import TuneProblem, TuneSpec, evaluate, search, tune
from gpcdrive.tuner.pi_tune import baseline_candidate, evaluate_pi
from gpcdrive.tuner.search import sobol_candidates
from gpcdrive.tuner.search import tune as tune_gpc_only
from gpcdrive.tuner.spec import SearchSpace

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
    pi0 = baseline_candidate(loose)
    evaluate_pi(pi0, loose)
    t_pi = best_of(lambda: evaluate_pi(pi0, loose), repeat=5)
    n_runs = len(loose.simulation_cases())
    stage_rows = [["GPC analysis only (design, poles, S_un/S_yn on 5 plants)", t_ana * 1e3],
                  [f"GPC analysis + simulations (stage reached: {r['stage']}, {n_runs} runs of "
                   f"{2 * problem.hold_s:g} s)", t_full * 1e3],
                  [f"PI analysis + simulations (same {n_runs} runs)", t_pi * 1e3]]

    n_cmp = 128 if args.quick else 256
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

    # side by side: the GPC-only tuner on the paper's structure, then the default duel
    paper_space = SearchSpace(**{**{f: getattr(problem.space, f) for f in (
        "Np_min", "Np_max", "Nu_max", "lam_min", "lam_max", "delta", "tau_min", "tau_max",
        "T_order_max")}})
    paper_problem = TuneProblem(c.data, problem.uncertainty, problem.spec, paper_space,
                                problem.n_freq)
    load0 = os.getloadavg()[0]
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    t0 = time.perf_counter()
    g = tune_gpc_only(paper_problem, n_samples=n_samples, refine_budget=budget,
                      n_starts=t["refine_starts"], seed=t["seed"], workers=2,
                      verify_points=c["analysis"]["ratio_points"], max_pareto=t["max_pareto"])
    wall_gpc = time.perf_counter() - t0
    t0 = time.perf_counter()
    s = tune(problem, n_samples=n_samples, refine_budget=budget, n_starts=t["refine_starts"],
             seed=t["seed"], workers=2, verify_points=c["analysis"]["ratio_points"],
             max_pareto=t["max_pareto"], pi_samples=64 if args.quick else t["pi_samples"],
             pi_refine_budget=20 if args.quick else t["pi_refine_budget"],
             duel_budget=20 if args.quick else t["duel_budget"])
    wall = time.perf_counter() - t0
    st = s["settings"]
    duel_keys = ("settling_time_s", "min_damping_over_set", "peak_shaft_torque_Nm",
                 "S_un_peak_db", "S_yn_peak_db", "CS_peak_db", "S_peak_db",
                 "max_pole_magnitude_over_set")
    summary = {
        "quick": args.quick,
        "started_utc": started,
        "load_average_1min_at_start": load0,
        "load_average_1min_at_end": os.getloadavg()[0],
        "warm_up_s": warm_s,
        "per_candidate_ms": {"analysis_only": t_ana * 1e3, "full": t_full * 1e3,
                             "pi_full": t_pi * 1e3},
        "scaling": {str(w): {"wall_s": v[0], "candidates": v[1]} for w, v in scal.items()},
        "speedup_2_workers": speedup,
        "pool_start_s": pool_start_s,
        "gpc_only_paper_structure": {"wall_time_s": wall_gpc,
                                     "candidates_evaluated": g["candidates_evaluated"],
                                     "found": g["found"]},
        "default_search": {
            "samples": n_samples, "refine_budget": budget,
            "candidates_evaluated": s["candidates_evaluated"],
            "pi_candidates_evaluated": s["pi_candidates_evaluated"],
            "duel_candidates_evaluated": s["duel_candidates_evaluated"],
            "candidates_feasible": s["candidates_feasible"],
            "search_time_s": s["search_time_s"], "pi_search_time_s": s["pi_search_time_s"],
            "wall_time_s": wall,
            "candidates_per_s": s["candidates_per_s"], "found": s["found"],
            "dominates_pi": s["dominates_pi"], "choice": s["choice"],
            "settings": st,
            **{k: s[k] for k in ("max_pole_magnitude_over_set", "min_damping_over_set",
                                 "overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm",
                                 "S_un_peak_db", "S_yn_peak_db")},
            "pi_tuned": {k: s["pi_tuned"][k] for k in duel_keys},
            "pi_tuned_parameters": s["pi_tuned"]["parameters"],
            "pi_baseline": {k: s["pi_baseline"][k] for k in duel_keys},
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
        (f"Side by side on 2 workers, started {started} (1-min load {load0:.2f} before, "
         f"{load:.2f} after)",
         ["run", "samples", "evaluated (GPC / PI)", "wall incl. re-verification [s]",
          "target [s]", "met"],
         [["GPC only, paper's structure (tuner before #14)", n_samples,
           f"{g['candidates_evaluated']} / -", wall_gpc, "-", "-"],
          ["default gpcdrive tune: PI + GPC (open structures) + duel", n_samples,
           f"{s['candidates_evaluated']} / {s['pi_candidates_evaluated']}", wall, TARGET_S,
           wall <= TARGET_S]]),
        ("Default tune: stage times", ["PI search [s]", "GPC search [s]", "total [s]"],
         [[s["pi_search_time_s"], s["search_time_s"], wall]]),
        ("The duel (verified, worst case over the set)",
         ["controller", *duel_keys],
         [[name, *(v[k] for k in duel_keys)] for name, v in
          (("chosen GPC", s), ("tuned PI", s["pi_tuned"]), ("PI baseline", s["pi_baseline"]))]),
        ("Chosen design", ["Np", "Nu", "N1", "T", "prefilter [Hz]", "dominates_pi", "choice"],
         [[st["Np"], st["Nu"], st["N1"], " ".join(f"{x:.4g}" for x in st["T"]),
           st["prefilter_hz"], s["dominates_pi"], s["choice"]]]),
    ])


if __name__ == "__main__":
    main()
