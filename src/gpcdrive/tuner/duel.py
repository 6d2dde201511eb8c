"""The fair duel: GPC and PI tuned the same way, compared on five figures over the same set.

:func:`tune` (the entry point of ``gpcdrive tune``):

1. **PI search** — Sobol points of :class:`~gpcdrive.tuner.pi_tune.PISpace` (gains and
   filters) plus the untuned ``[pi]`` rule, evaluated by
   :func:`~gpcdrive.tuner.pi_tune.evaluate_pi` (same spec, plants and figures as the GPC),
   compass refinement from the best few; the PI's Pareto front over the five figures of
   :data:`~gpcdrive.tuner.pareto.DUEL_KEYS`; its members (spread + knee) and the baseline
   re-verified on the dense grid; ``pi_tuned`` is the knee of the verified front.
2. **GPC search** — :func:`~gpcdrive.tuner.search.search` (coarse Sobol + refinement on the
   configured objective) over the GPC structures of the search space.
3. **Duel refinements** — the GPC refinement again, now against the spec tightened to the
   figures of ``pi_tuned`` and ``pi_baseline`` (each bound just beyond the better PI's
   value), from the GPC candidates nearest to meeting it: a directed search for a GPC that
   dominates both; once with the paper's S_un, S_yn (the duel's figures) and once with the
   standard forms |CS|, |S| in their place (``standard_forms_winner``: for a GPC, whose T is
   not 1, the two pairs differ; for the PI they are equal).
4. **GPC front and choice** — the GPC's Pareto front over the five figures; the best
   candidates, the duel's best, spread front members and the knee are re-verified; the
   chosen GPC is, among the verified designs meeting the spec, the best by the objective of
   those that dominate both PIs on all five figures, else the knee of the verified front.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import numpy as np
from scipy.stats import qmc

from gpcdrive.analysis.sensitivity import sensitivities
from gpcdrive.errors import ParameterError
from gpcdrive.tuner import pareto as pa
from gpcdrive.tuner.evaluate import TuneProblem, design_candidate, objective, verify, violation
from gpcdrive.tuner.pi_tune import (
    PI_PARAMETERS,
    PISpace,
    baseline_candidate,
    evaluate_pi_batch,
    pi_rst_of,
    refine_unit,
    verify_pi,
)
from gpcdrive.tuner.search import (
    FIGURE_KEYS,
    Evaluator,
    _summary,
    pareto_fields,
    refine,
    score,
    search,
)
from gpcdrive.tuner.spec import PAPER_OPERATING_POINT, PARAMETERS, TuneSpec

DUEL_MARGIN: dict[str, float] = {"settling_time_s": 1.0, "min_damping_over_set": 0.005,
                                 "peak_shaft_torque_Nm": 0.005, "S_un_peak_db": 0.1,
                                 "S_yn_peak_db": 0.1}
"""How far beyond the better PI's figure the duel refinement's bounds lie (settling: samples;
damping: absolute; torque: relative; peaks: dB): the search grid is coarser than the
verification's, so a bare tie would not survive it."""


def duel_spec(problem: TuneProblem, rivals: Sequence[dict[str, Any]],
              standard: bool = False) -> TuneSpec:
    """``problem.spec`` tightened so that meeting it means beating every rival on all five
    figures (by :data:`DUEL_MARGIN`); with ``standard`` the noise figures are the standard
    forms |CS| and |S| (:data:`~gpcdrive.tuner.pareto.STANDARD_KEYS`) instead of the paper's
    S_un and S_yn (whose spec bounds then stay as configured)."""
    sp = problem.spec
    Ts = problem.Ts
    keys = pa.STANDARD_KEYS if standard else pa.DUEL_KEYS

    def tight(cur: float | None, v: float) -> float:
        return v if cur is None else min(cur, v)

    best = {k: min(pa.duel_vector(r, keys)[i] for r in rivals) for i, k in enumerate(keys)}
    common = dict(
        settling_time_s_max=tight(sp.settling_time_s_max,
                                  best["settling_time_s"] - DUEL_MARGIN["settling_time_s"] * Ts),
        zeta_min=max(sp.zeta_min, -best["min_damping_over_set"]
                     + DUEL_MARGIN["min_damping_over_set"]),
        peak_shaft_torque_Nm_max=tight(sp.peak_shaft_torque_Nm_max,
                                       best["peak_shaft_torque_Nm"]
                                       * (1.0 - DUEL_MARGIN["peak_shaft_torque_Nm"])))
    if standard:
        return sp.replace(
            **common,
            CS_peak_db_max=tight(sp.CS_peak_db_max,
                                 best["CS_peak_db"] - DUEL_MARGIN["S_un_peak_db"]),
            S_peak_db_max=tight(sp.S_peak_db_max,
                                best["S_peak_db"] - DUEL_MARGIN["S_yn_peak_db"]))
    return sp.replace(
        **common,
        S_un_peak_db_max=tight(sp.S_un_peak_db_max,
                               best["S_un_peak_db"] - DUEL_MARGIN["S_un_peak_db"]),
        S_yn_peak_db_max=tight(sp.S_yn_peak_db_max,
                               best["S_yn_peak_db"] - DUEL_MARGIN["S_yn_peak_db"]),
    )


def _duel_refine(problem: TuneProblem, dspec: Any, results: Sequence[dict[str, Any]],
                 n_starts: int, budget: int, executor: Executor | None, progress: bool
                 ) -> list[dict[str, Any]]:
    """The GPC refinement against ``dspec`` from the ``results`` nearest to meeting it (one
    start per (N_u, T order)); returns every evaluation (judged by ``dspec``)."""
    if budget <= 0:
        return []
    sims = [r for r in results if r["stage"] == "simulation"]
    pool = sims or [r for r in results if r["reasons"] != ["invalid_settings"]]
    near = sorted(pool, key=lambda r: violation(r, dspec))
    starts, keys = [], set()
    for r in near:
        k = (r["candidate"]["Nu"], r["candidate"]["T_order"])
        if k not in keys:
            keys.add(k)
            starts.append(r["candidate"])
        if len(starts) >= n_starts:
            break
    ev = Evaluator(dataclasses.replace(problem, spec=dspec), executor, progress=progress)
    refine(ev, starts, budget)
    return ev.results


def _rejudge(r: dict[str, Any], problem: TuneProblem) -> dict[str, Any] | None:
    """A result of the duel refinement judged by the normal spec (None if its simulation did
    not run, so its figures are incomplete)."""
    if r["stage"] != "simulation":
        return None
    reasons = problem.spec.analysis_violations(r) + problem.spec.simulation_violations(r)
    out = {**r, "reasons": reasons, "feasible": not reasons,
           "violation": violation(r, problem.spec)}
    out["objective"] = objective(out, problem.objective) if out["feasible"] else math.inf
    return out


def _map(fn: Callable[..., Any], items: Sequence[Any], problem: TuneProblem, points: int,
         executor: Executor | None) -> list[Any]:
    if executor is None:
        return [fn(c, problem, points) for c in items]
    futs = [executor.submit(fn, c, problem, points) for c in items]
    return [f.result() for f in futs]


def summary(v: dict[str, Any], problem: TuneProblem) -> dict[str, Any]:
    """The JSON form of a verified result: GPC (``settings`` + figures, as
    :func:`~gpcdrive.tuner.search._summary`) or PI (``parameters`` + the same figure keys).
    Both carry ``controller`` and ``parameters`` (the searched candidate)."""
    if v.get("controller") == "pi":
        out: dict[str, Any] = {"settings": None}
        out.update({k: v[k] for k in FIGURE_KEYS})
        out["verified"] = bool(v["meets_spec"])
        out["reasons"] = list(v["reasons"])
        out["per_case"] = {
            "analysis": [{"case": c, "max_pole_magnitude": m, "damping": z,
                          "damping_all_modes": za}
                         for c, m, z, za in zip(v["cases"], v["max_pole_magnitude"],
                                                v["damping"], v["damping_all_modes"],
                                                strict=True)],
            "simulation": v["sim_cases"]}
    else:
        out = _summary(v, problem)
    out["controller"] = v.get("controller", "gpc")
    out["parameters"] = dict(v["candidate"])
    return out


def _front_rows(front: Sequence[dict[str, Any]], params: Sequence[str]) -> list[dict[str, Any]]:
    return [{**{k: r["candidate"][k] for k in params if k in r["candidate"]},
             **{k: float(r[k]) for k in pa.DUEL_KEYS},
             "max_pole_magnitude_over_set": float(r["max_pole_magnitude_over_set"])}
            for r in front]


def _verified_front(vs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    ok = [{**v, "feasible": True} for v in vs if v["meets_spec"]]
    return pa.front(ok)


def _distinct(cands: Sequence[dict[str, Any] | None]) -> list[dict[str, Any]]:
    out, seen = [], set()
    for c in cands:
        if c is None:
            continue
        k = tuple(sorted((a, round(float(b), 12)) for a, b in c.items()))
        if k not in seen:
            seen.add(k)
            out.append(c)
    return out


def tune(problem: TuneProblem, n_samples: int = 2048, refine_budget: int = 150,
         n_starts: int = 3, seed: int = 0, executor: Executor | None = None,
         workers: int | None = None, progress: bool = False, verify_points: int = 11,
         max_pareto: int = 8, n_verify: int = 6, pi_space: PISpace | None = None,
         pi_samples: int = 1024, pi_refine_budget: int = 150, duel_budget: int = 200,
         log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Tune the GPC and the PI on the same spec and plants; choose the GPC of the duel.

    Parameters
    ----------
    problem : TuneProblem
    n_samples, refine_budget, n_starts, seed : int
        GPC search effort (see :func:`~gpcdrive.tuner.search.search`).
    executor : Executor, optional
        Anything with ``submit(fn, *args) -> Future`` (default: a local process pool of
        ``workers``; ``workers=1``: in this process).
    verify_points : int
        J_load ratio grid of the re-verification.
    max_pareto, n_verify : int
        Front members (per controller) and best candidates re-verified.
    pi_space : PISpace, optional
        PI search space (default :class:`PISpace`).
    pi_samples, pi_refine_budget : int
        PI search effort (Sobol points, refinement evaluations).
    duel_budget : int
        Evaluations of the duel refinement (0: none).

    Returns
    -------
    dict
        The chosen GPC at the top level (``settings``, figures, ``verified``, ``reasons``,
        ``per_case``, ``parameters``) and ``found``, ``dominates_pi``, ``duel`` (per rival
        margins), ``pi_tuned``, ``pi_baseline``, ``paper_operating_point``, ``fronts``
        (``keys``, ``gpc``, ``pi``: search-grid members; ``gpc_verified``,
        ``pi_verified``), ``choice`` (how the GPC was chosen), the search record keys of
        the GPC tuner (``pareto``, ``pareto_search``, ``rejected_regions``, …) and timing.
    """
    t0 = time.perf_counter()
    pi_space = PISpace() if pi_space is None else pi_space
    own = None
    if executor is None and (workers is None or workers > 1):
        own = executor = ProcessPoolExecutor(max_workers=workers)
    try:
        # ---- 1. PI --------------------------------------------------------------------------
        ev_pi = Evaluator(problem, executor, progress=progress, task=evaluate_pi_batch)
        m = max(1, math.ceil(math.log2(max(pi_samples, 1))))
        pts = qmc.Sobol(d=pi_space.dim, scramble=True, seed=seed + 1).random_base2(m)
        base = baseline_candidate(problem)
        ev_pi([pi_space.from_unit(u, problem) for u in pts[:pi_samples]] + [base],
              desc="PI coarse")
        ranked = sorted(ev_pi.results, key=score)
        starts = [r["candidate"] for r in ranked if r["reasons"] != ["invalid_settings"]]
        refine_unit(ev_pi, lambda u: pi_space.from_unit(u, problem),
                    lambda c: pi_space.to_unit(c, problem), starts[:n_starts],
                    pi_refine_budget, score)
        pi_results = ev_pi.results
        pi_front = pa.front(pi_results)
        t_pi = time.perf_counter() - t0
        if log:
            log(f"PI: {len(pi_results)} candidates, "
                f"{sum(r['feasible'] for r in pi_results)} feasible, front {len(pi_front)}, "
                f"{t_pi:.1f} s")
        pi_items = _distinct([*[r["candidate"] for r in pa.spread(pi_front, max_pareto)],
                              (pa.knee(pi_front) or {}).get("candidate"), base])
        pi_checked = _map(verify_pi, pi_items, problem, verify_points, executor)
        v_base = pi_checked[-1] if pi_items[-1] is base else verify_pi(base, problem,
                                                                       verify_points)
        pi_front_v = _verified_front(pi_checked)
        v_pi = pa.knee(pi_front_v) or min(pi_checked, key=lambda v: violation(v, problem.spec))
        # ---- 2. GPC ---------------------------------------------------------------------------
        rec = search(problem, n_samples=n_samples, refine_budget=refine_budget,
                     n_starts=n_starts, seed=seed, executor=executor, progress=progress,
                     extra=[PAPER_OPERATING_POINT], log=log)
        # ---- 3. duel refinements (paper forms, then standard forms) ------------------------
        dspec = duel_spec(problem, [v_pi, v_base])
        duel_results = _duel_refine(problem, dspec, rec["results"], n_starts, duel_budget,
                                    executor, progress)
        sspec = duel_spec(problem, [v_pi, v_base], standard=True)
        std_results = _duel_refine(problem, sspec, rec["results"], n_starts, duel_budget,
                                   executor, progress)
        duel_feasible = [r for r in duel_results if r["feasible"]]
        std_feasible = [r for r in std_results if r["feasible"]]
        rejudged = [x for x in (_rejudge(r, problem) for r in duel_results + std_results)
                    if x is not None]
        gpc_results = rec["results"] + rejudged
        gpc_front = pa.front(gpc_results)
        if log:
            log(f"duel: {len(duel_results)} + {len(std_results)} candidates, "
                f"{len(duel_feasible)} beat both PIs on the search grid ({len(std_feasible)} "
                f"with the standard forms); GPC front {len(gpc_front)}")
        # ---- 4. verify and choose -----------------------------------------------------------
        by_obj = sorted([r for r in gpc_results if r["feasible"]], key=score)
        duel_best = sorted(duel_feasible, key=score)
        g_items = _distinct([*[r["candidate"] for r in by_obj[:n_verify]],
                             *[r["candidate"] for r in duel_best[:n_verify]],
                             *[r["candidate"] for r in sorted(std_feasible,
                                                              key=score)[:n_verify]],
                             *[r["candidate"] for r in pa.spread(gpc_front, max_pareto)],
                             (pa.knee(gpc_front) or {}).get("candidate")])
        g_checked = _map(verify, [*g_items, PAPER_OPERATING_POINT], problem, verify_points,
                         executor)
        v_paper, g_checked = g_checked[-1], g_checked[:-1]
        passing = [v for v in g_checked if v["meets_spec"]]
        winners = [v for v in passing
                   if pa.dominates_all(v, v_pi) and pa.dominates_all(v, v_base)]
        winners_std = [v for v in passing
                       if pa.dominates_all(v, v_pi, pa.STANDARD_KEYS)
                       and pa.dominates_all(v, v_base, pa.STANDARD_KEYS)]
        gpc_front_v = _verified_front(g_checked)
        if winners:
            chosen = min(winners, key=lambda v: objective(v, problem.objective))
            how = "dominates pi_tuned and pi_baseline on all five figures (best " \
                  f"{problem.objective} of {len(winners)} such verified designs)"
        elif gpc_front_v:
            chosen = pa.knee(gpc_front_v)
            how = "knee of the verified GPC front (no verified GPC dominates both PIs)"
        else:
            valid = sorted([r for r in gpc_results if r["reasons"] != ["invalid_settings"]],
                           key=score)
            if not valid:
                raise ParameterError("tune search space", "every candidate",
                                     "at least one valid GPC setting (check Np_min >= Nu_max)")
            chosen = verify(valid[0]["candidate"], problem, verify_points)
            how = "least-violating candidate (nothing verified meets the spec)"
    finally:
        if own is not None:
            own.shutdown()
    found = bool(chosen["meets_spec"])
    rivals = {"pi_tuned": v_pi, "pi_baseline": v_base}
    duel = pa.verdict(chosen, rivals)
    duel_std = pa.verdict(chosen, rivals, pa.STANDARD_KEYS)
    # front against front (verified members): how many PI members some GPC beats on all
    # five figures, and the other way round — the evidence behind "no dominating GPC"
    g_pass = [v for v in g_checked if v["meets_spec"]]
    p_pass = [v for v in pi_checked if v["meets_spec"]]
    cross = {
        "pi_members_beaten_by_a_gpc": sum(any(pa.dominates_all(g, p) for g in g_pass)
                                          for p in p_pass),
        "gpc_members_beaten_by_a_pi": sum(any(pa.dominates_all(p, g) for p in p_pass)
                                          for g in g_pass),
        "pi_verified": len(p_pass), "gpc_verified": len(g_pass),
        "best_gpc": {k: min(pa.duel_vector(g, (k,))[0] for g in g_pass) * pa.DUEL_SENSE[k]
                     for k in (*pa.DUEL_KEYS, "CS_peak_db", "S_peak_db")} if g_pass else {},
        "best_pi": {k: min(pa.duel_vector(p, (k,))[0] for p in p_pass) * pa.DUEL_SENSE[k]
                    for k in (*pa.DUEL_KEYS, "CS_peak_db", "S_peak_db")} if p_pass else {},
    }
    out = summary(chosen, problem)
    out.update({
        "found": found,
        "dominates_pi": bool(duel["dominates"]),
        "duel": duel,
        "duel_standard_forms": duel_std,
        "standard_forms_winner": None if not winners_std else summary(
            min(winners_std, key=lambda v: objective(v, problem.objective)), problem),
        "fronts_cross_check": cross,
        "choice": how,
        "pi_tuned": summary(v_pi, problem),
        "pi_baseline": summary(v_base, problem),
        "paper_operating_point": summary(v_paper, problem),
        "fronts": {
            "keys": list(pa.DUEL_KEYS),
            "gpc": _front_rows(gpc_front, PARAMETERS),
            "pi": _front_rows(pi_front, [*PI_PARAMETERS, "kp", "ki"]),
            "gpc_verified": [summary(v, problem) for v in gpc_front_v],
            "pi_verified": [summary(v, problem) for v in pi_front_v],
        },
        **pareto_fields(rec, [summary(v, problem) for v in g_checked]),
        "candidates_evaluated": rec["n_evaluated"] + len(duel_results) + len(std_results),
        "candidates_coarse": rec["n_coarse"],
        "candidates_feasible": sum(1 for r in gpc_results if r["feasible"]),
        "pi_candidates_evaluated": len(pi_results),
        "pi_candidates_feasible": sum(1 for r in pi_results if r["feasible"]),
        "duel_candidates_evaluated": len(duel_results) + len(std_results),
        "duel_candidates_beating_both": len(duel_feasible),
        "duel_standard_candidates_beating_both": len(std_feasible),
        "duel_spec": {k: getattr(dspec, k) for k in (
            "settling_time_s_max", "zeta_min", "peak_shaft_torque_Nm_max", "S_un_peak_db_max",
            "S_yn_peak_db_max")},
        "duel_spec_standard": {k: getattr(sspec, k) for k in (
            "settling_time_s_max", "zeta_min", "peak_shaft_torque_Nm_max", "CS_peak_db_max",
            "S_peak_db_max")},
        "search_time_s": rec["wall_time_s"],
        "pi_search_time_s": t_pi,
        "coarse_time_s": rec["coarse_time_s"],
        "wall_time_s": time.perf_counter() - t0,
        "candidates_per_s": rec["n_evaluated"] / max(rec["wall_time_s"], 1e-9),
        "verify_ratio_points": int(verify_points),
    })
    return out


def comparison_runs(problem: TuneProblem, gpc: dict[str, dict[str, Any] | None],
                    pi: dict[str, dict[str, Any]], ratio_points: int = 11
                    ) -> dict[str, dict[str, Any]]:
    """Verified runs with the simulation results kept, for the report: GPC candidates
    (``None``: skipped) and PI candidates on the same plants."""
    out = {n: verify(c, problem, ratio_points, keep_results=True)
           for n, c in gpc.items() if c is not None}
    out.update({n: verify_pi(c, problem, ratio_points, keep_results=True)
                for n, c in pi.items()})
    return out


def duel_sensitivities(problem: TuneProblem, gpc_cand: dict[str, Any],
                       pi_cand: dict[str, Any], n_freq: int = 1024
                       ) -> dict[str, dict[str, Any]]:
    """|S_un|, |S_yn| and |S| (dB) of the GPC and the PI on the linear plant of the set where
    the GPC's S_yn peak is largest (same functions as the search: the PI as its feedback RST).
    Returns ``{"gpc"|"pi": {"f_hz", "S_un_db", "S_yn_db", "S_db", "case"}}``."""
    des = design_candidate(gpc_cand, problem)
    rst_pi = pi_rst_of(pi_cand, problem)
    cases = problem.linear_cases()
    peaks = [float(np.max(sensitivities(des.rst, m, 256).magnitude_db("S_yn")))
             for m in problem.linear_models]
    i = int(np.argmax(peaks))
    out = {}
    for name, rst in (("gpc", des.rst), ("pi", rst_pi)):
        sr = sensitivities(rst, problem.linear_models[i], n_freq)
        out[name] = {"f_hz": sr.f_hz, "S_un_db": sr.magnitude_db("S_un"),
                     "S_yn_db": sr.magnitude_db("S_yn"), "S_db": sr.magnitude_db("S"),
                     "case": cases[i].label}
    return out
