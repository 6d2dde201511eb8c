"""The robust tuning search: coarse global stage, local refinement, Pareto set, rejected regions.

1. **Coarse stage** — scrambled Sobol points (``scipy.stats.qmc``) in the unit cube of
   :class:`~gpcdrive.tuner.spec.SearchSpace`, mapped to candidates, evaluated by
   :func:`~gpcdrive.tuner.evaluate.evaluate` in batches on an executor (default a local
   ``ProcessPoolExecutor``; anything with ``submit() -> Future`` can be plugged in, e.g. a
   distributed one), with a tqdm progress bar.
2. **Refinement** — a parallel pattern (compass) search from the best few candidates: each
   iteration evaluates the ± moves of every coordinate at once (continuous N_p, λ, τ in unit
   coordinates; ±1 for N_u and the T order), accepts the best improvement of the penalised
   objective and halves the step when nothing improves. Unlike Nelder-Mead, all moves of an
   iteration are independent tasks, so it uses every worker.
3. **Pareto set** of the feasible candidates over (worst-case settling time, worst-case pole
   magnitude = 1 - robustness margin, worst-case S_un peak = noise gain), all minimised.
4. **Rejected regions** — for bins of every parameter, how many candidates failed and why.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
from scipy.stats import qmc
from tqdm import tqdm

from gpcdrive.errors import ParameterError
from gpcdrive.exec import LocalExecutor
from gpcdrive.tuner.evaluate import TuneProblem, design_candidate, evaluate, objective, verify
from gpcdrive.tuner.spec import (
    CANDIDATE_DEFAULTS,
    PAPER_OPERATING_POINT,
    PARAMETERS,
    REASONS,
    SearchSpace,
)

PARETO_KEYS: tuple[str, ...] = ("settling_time_s", "max_pole_magnitude_over_set", "S_un_peak_db")
"""Objectives of the Pareto set (all minimised)."""

INFEASIBLE_OFFSET = 1e3
"""Penalised objective of an infeasible candidate: this offset plus its violation."""


def evaluate_batch(cands: Sequence[dict[str, Any]], problem: TuneProblem) -> list[dict[str, Any]]:
    """:func:`evaluate` for several candidates (one task for an executor)."""
    return [evaluate(c, problem) for c in cands]


def score(r: dict[str, Any]) -> float:
    """Penalised objective: the candidate's objective if feasible, else offset + violation."""
    if r["feasible"]:
        return float(r["objective"])
    return INFEASIBLE_OFFSET + float(r.get("violation", 1e6))


def _key(c: dict[str, Any]) -> tuple:
    return tuple((k, round(float(c[k]), 12)) for k in sorted(c))


class Evaluator:
    """Runs candidate evaluations on an executor, in batches, caching by candidate.

    Parameters
    ----------
    problem : TuneProblem
    executor : Executor or None
        Where the batches run; ``None`` runs them in this process.
    batch_size : int
        Candidates per task.
    progress : bool
        Show a tqdm progress bar.
    task : callable
        The picklable top-level function ``task(candidates, problem) -> results`` a batch
        runs (default :func:`evaluate_batch`, the GPC; the PI tuner passes its own).
    """

    def __init__(self, problem: TuneProblem, executor: Executor | None = None,
                 batch_size: int = 16, progress: bool = False,
                 task: Callable[..., list[dict[str, Any]]] | None = None) -> None:
        self.task = evaluate_batch if task is None else task
        self.problem = problem
        self.executor = executor
        self.batch_size = max(1, int(batch_size))
        self.progress = progress
        self.cache: dict[tuple, dict[str, Any]] = {}
        self.order: list[tuple] = []

    def __call__(self, cands: Iterable[dict[str, Any]], desc: str = "") -> list[dict[str, Any]]:
        """Results of ``cands`` in order (cached candidates are not evaluated again)."""
        cands = list(cands)
        todo, seen = [], set()
        for c in cands:
            k = _key(c)
            if k not in self.cache and k not in seen:
                seen.add(k)
                todo.append(c)
        batches = [todo[i : i + self.batch_size] for i in range(0, len(todo), self.batch_size)]
        bar = tqdm(total=len(todo), desc=desc, disable=not self.progress or not todo,
                   leave=False, unit="cand")
        try:
            if self.executor is None:
                outs = []
                for b in batches:
                    outs.append(self.task(b, self.problem))
                    bar.update(len(b))
            else:
                futs = [self.executor.submit(self.task, b, self.problem) for b in batches]
                outs = []
                for f, b in zip(futs, batches, strict=True):
                    outs.append(f.result())
                    bar.update(len(b))
        finally:
            bar.close()
        for b, res in zip(batches, outs, strict=True):
            for c, r in zip(b, res, strict=True):
                k = _key(c)
                self.cache[k] = r
                self.order.append(k)
        return [self.cache[_key(c)] for c in cands]

    @property
    def results(self) -> list[dict[str, Any]]:
        """Every evaluated candidate, in evaluation order."""
        return [self.cache[k] for k in self.order]


# ---- coarse stage ---------------------------------------------------------------------------


def sobol_candidates(space: SearchSpace, n: int, seed: int = 0) -> list[dict[str, Any]]:
    """``n`` scrambled-Sobol candidates of ``space`` (duplicates after rounding removed)."""
    m = max(1, math.ceil(math.log2(max(n, 1))))
    pts = qmc.Sobol(d=space.dim, scramble=True, seed=seed).random_base2(m)[:n]
    out, seen = [], set()
    for u in pts:
        c = space.from_unit(u)
        k = _key(c)
        if k not in seen:
            seen.add(k)
            out.append(c)
    return out


# ---- refinement -----------------------------------------------------------------------------

_CONT = ("Np", "lam", "tau", "delta_ramp", "T2_r", "T2_theta", "lam_ramp", "prefilter_hz")
_INT = ("Nu", "T_order", "N1_extra")


def _to_unit(space: SearchSpace, c: dict[str, Any]) -> dict[str, float]:
    lnp = (math.log(c["Np"]) - math.log(space.Np_min)) / max(
        math.log(space.Np_max) - math.log(space.Np_min), 1e-12)
    llam = (math.log10(c["lam"]) - math.log10(space.lam_min)) / max(
        math.log10(space.lam_max) - math.log10(space.lam_min), 1e-12)
    tau = (c["tau"] - space.tau_min) / max(space.tau_max - space.tau_min, 1e-12)
    out = {"Np": lnp, "lam": llam, "tau": tau}
    act = space.active
    for name, hi in (("delta_ramp", space.delta_ramp_max), ("T2_r", space.T2_r_max),
                     ("T2_theta", math.pi), ("lam_ramp", space.lam_ramp_max)):
        if name in act:
            out[name] = float(c.get(name, 0.0)) / hi
    if "prefilter_hz" in act:
        out["prefilter_hz"] = space.prefilter_to_unit(float(c.get("prefilter_hz", 0.0)))
    return out


def _from_unit(space: SearchSpace, c: dict[str, Any], u: dict[str, float]) -> dict[str, Any]:
    out = dict(c)
    uu = {k: min(max(v, 0.0), 1.0) for k, v in u.items()}
    out["Np"] = math.exp(math.log(space.Np_min)
                         + uu["Np"] * (math.log(space.Np_max) - math.log(space.Np_min)))
    out["lam"] = 10 ** (math.log10(space.lam_min)
                        + uu["lam"] * (math.log10(space.lam_max) - math.log10(space.lam_min)))
    out["tau"] = space.tau_min + uu["tau"] * (space.tau_max - space.tau_min)
    for name, hi in (("delta_ramp", space.delta_ramp_max), ("T2_r", space.T2_r_max),
                     ("T2_theta", math.pi), ("lam_ramp", space.lam_ramp_max)):
        if name in uu:
            out[name] = uu[name] * hi
    if "prefilter_hz" in uu:
        out["prefilter_hz"] = space.prefilter_from_unit(min(uu["prefilter_hz"], 1.0 - 1e-12))
    return space.clip(out)


def _moves(space: SearchSpace, c: dict[str, Any], step: float) -> list[dict[str, Any]]:
    u = _to_unit(space, c)
    out = []
    for k in _CONT:
        if k in space.fixed or k not in u:
            continue
        for s in (-step, step):
            out.append(_from_unit(space, c, {**u, k: u[k] + s}))
    for k in _INT:
        if k in space.fixed or k not in space.active:
            continue
        for s in (-1, 1):
            out.append(space.clip({**c, k: c.get(k, 0) + s}))
    keys = {_key(c)}
    uniq = []
    for m in out:
        if _key(m) not in keys:
            keys.add(_key(m))
            uniq.append(m)
    return uniq


def refine(ev: Evaluator, starts: Sequence[dict[str, Any]], budget: int,
           step0: float = 0.08, step_min: float = 0.005) -> list[dict[str, Any]]:
    """Parallel pattern search from each start (penalised objective :func:`score`).

    Evaluates at most about ``budget`` new candidates over all starts; returns the final point
    of every start.
    """
    space = ev.problem.space
    finals = []
    n0 = len(ev.cache)
    per_start = max(1, budget // max(len(starts), 1))
    for i, start in enumerate(starts):
        cur = ev([start])[0]
        step = step0
        limit = n0 + per_start * (i + 1)
        while step >= step_min and len(ev.cache) < limit:
            moves = _moves(space, cur["candidate"], step)
            res = ev(moves, desc=f"refine {i + 1}/{len(starts)}")
            best = min(res, key=score) if res else None
            if best is not None and score(best) < score(cur):
                cur = best
            else:
                step *= 0.5
        finals.append(cur)
    return finals


# ---- Pareto set and rejected regions -----------------------------------------------------------


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """``a`` dominates ``b`` (all minimised): no worse in every objective, better in one."""
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(
        x < y for x, y in zip(a, b, strict=True))


def pareto_front(results: Sequence[dict[str, Any]],
                 keys: Sequence[str] = PARETO_KEYS) -> list[dict[str, Any]]:
    """The non-dominated feasible results over ``keys`` (all minimised), sorted by the first
    key; duplicates in objective space keep their first occurrence."""
    feas = [r for r in results if r["feasible"]]
    vecs = [tuple(float(r[k]) for k in keys) for r in feas]
    front, seen = [], set()
    for i, v in enumerate(vecs):
        if v in seen:
            continue
        if not any(dominates(w, v) for j, w in enumerate(vecs) if j != i):
            seen.add(v)
            front.append(feas[i])
    return sorted(front, key=lambda r: tuple(float(r[k]) for k in keys))


def _bins(space: SearchSpace) -> dict[str, list[tuple[float, float]]]:
    def geo(lo: float, hi: float, n: int) -> list[tuple[float, float]]:
        e = np.geomspace(lo, hi, n + 1)
        return [(float(a), float(b)) for a, b in zip(e[:-1], e[1:], strict=True)]

    def lin(lo: float, hi: float, n: int) -> list[tuple[float, float]]:
        e = np.linspace(lo, hi, n + 1)
        return [(float(a), float(b)) for a, b in zip(e[:-1], e[1:], strict=True)]

    return {
        "Np": geo(space.Np_min, space.Np_max, 4),
        "Nu": [(float(n), float(n)) for n in range(1, space.Nu_max + 1)],
        "lam": geo(space.lam_min, space.lam_max, 6),
        "tau": lin(space.tau_min, space.tau_max, 4),
        "T_order": [(float(n), float(n)) for n in range(space.T_order_max + 1)],
        **({"delta_ramp": lin(0.0, space.delta_ramp_max, 4)} if space.ramps else {}),
    }


def rejected_regions(results: Sequence[dict[str, Any]], space: SearchSpace) -> list[dict[str, Any]]:
    """For every parameter and bin of it: candidates, feasible ones, and rejection reasons.

    Each entry: ``{"param", "range": [lo, hi], "n", "n_feasible", "reasons": {reason:
    count}, "first_reasons", "dominant_reason"}``. In ``reasons`` a candidate with several
    reasons counts for each; ``first_reasons`` counts only its first (in the order of
    :data:`REASONS`: stability before damping before noise before the step response) and
    ``dominant_reason`` is the most frequent first reason.
    """
    out = []
    for p, bins in _bins(space).items():
        if p in space.fixed:
            continue
        for k, (lo, hi) in enumerate(bins):
            last = k == len(bins) - 1

            def inside(v: float, lo: float = lo, hi: float = hi, last: bool = last) -> bool:
                return lo <= v <= hi if (lo == hi or last) else lo <= v < hi

            sel = [r for r in results if inside(float(r["candidate"].get(p, 0.0)))]
            if not sel:
                continue
            cnt: Counter[str] = Counter()
            first: Counter[str] = Counter()
            for r in sel:
                cnt.update(r["reasons"])
                if r["reasons"]:
                    first[r["reasons"][0]] += 1
            reasons = {k2: cnt[k2] for k2 in REASONS if cnt[k2]}
            firsts = {k2: first[k2] for k2 in REASONS if first[k2]}
            out.append({
                "param": p, "range": [lo, hi], "n": len(sel),
                "n_feasible": sum(1 for r in sel if r["feasible"]),
                "reasons": reasons, "first_reasons": firsts,
                "dominant_reason": max(firsts, key=firsts.__getitem__) if firsts else None,
            })
    return out


# ---- the whole search ---------------------------------------------------------------------------


def search(problem: TuneProblem, n_samples: int = 1024, refine_budget: int = 120,
           n_starts: int = 3, seed: int = 0, executor: Executor | None = None,
           workers: int | None = None, progress: bool = False, batch_size: int = 16,
           extra: Sequence[dict[str, Any]] = (),
           log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Coarse Sobol stage + pattern-search refinement; returns the raw search record.

    Parameters
    ----------
    problem : TuneProblem
    n_samples : int
        Sobol points of the coarse stage.
    refine_budget : int
        Approximate number of extra candidates for the refinement (0: none).
    n_starts : int
        Refinement starts: the best feasible (else least-violating) coarse candidates.
    seed : int
        Sobol scrambling seed (the search is deterministic for a given seed).
    executor : Executor, optional
        Where evaluations run. Default: a local ``ProcessPoolExecutor(workers)`` created and
        shut down here (``workers=1``: in this process).
    extra : sequence of dict
        Candidates evaluated in the coarse stage too (e.g. the paper's operating point).

    Returns
    -------
    dict
        ``results`` (every evaluation, coarse ones first), ``n_coarse``, ``refined`` (final
        points of the starts), ``pareto`` (over all results), ``rejected_regions`` (over the
        coarse stage: a uniform sample), ``n_evaluated``, ``wall_time_s``, ``coarse_time_s``.
    """
    t0 = time.perf_counter()
    own = None
    if executor is None and (workers is None or workers > 1):
        own = executor = LocalExecutor(workers)  # workers die with this process
    try:
        ev = Evaluator(problem, executor, batch_size=batch_size, progress=progress)
        coarse = sobol_candidates(problem.space, n_samples, seed) + [dict(c) for c in extra]
        ev(coarse, desc="coarse")
        n_coarse = len(ev.cache)
        t_coarse = time.perf_counter() - t0
        if log:
            nf = sum(r["feasible"] for r in ev.results)
            log(f"coarse stage: {n_coarse} candidates, {nf} of them feasible, "
                f"{t_coarse:.1f} s (the refinement adds more; totals at the end)")
        ranked = sorted(ev.results, key=score)
        starts: list[dict[str, Any]] = []
        keys: set[Any] = set()
        for r in ranked:
            if len(starts) >= n_starts or refine_budget <= 0:
                break
            if r["reasons"] == ["invalid_settings"]:
                continue
            k = (r["candidate"]["Nu"], r["candidate"]["T_order"])
            if k in keys:  # diverse starts: one per (Nu, T order)
                continue
            keys.add(k)
            starts.append(r["candidate"])
        finals = refine(ev, starts, refine_budget) if starts else []
    finally:
        if own is not None:
            own.shutdown()
    results = ev.results
    wall = time.perf_counter() - t0
    if log:
        log(f"refine: {len(results) - n_coarse} candidates; total {wall:.1f} s")
    return {
        "results": results,
        "n_coarse": n_coarse,
        "refined": finals,
        "pareto": pareto_front(results),
        # over the coarse stage only: a uniform sample of the space, so the shares are unbiased
        # (the refinement crowds around the best points)
        "rejected_regions": rejected_regions(results[:n_coarse], problem.space),
        "n_evaluated": len(results),
        "wall_time_s": wall,
        "coarse_time_s": t_coarse,
    }


def parameters_of(r: dict[str, Any]) -> dict[str, Any]:
    """Just the searched parameters of a result's candidate."""
    return {k: r["candidate"][k] for k in PARAMETERS if k in r["candidate"]}


# ---- search + re-verification: the public entry point ----------------------------------------

FIGURE_KEYS: tuple[str, ...] = (
    "max_pole_magnitude_over_set", "min_damping_over_set", "min_damping_all_modes_over_set",
    "overshoot_pct", "settling_time_s",
    "peak_shaft_torque_Nm", "peak_current_A", "S_un_peak_db", "S_yn_peak_db", "S_peak_db",
    "CS_peak_db",
    "S_un_nyquist_db", "S_yn_nyquist_db",
)
"""Worst-case figures reported for every returned design."""


def settings_dict(cand: dict[str, Any], problem: TuneProblem) -> dict[str, Any]:
    """The GPC settings of a candidate as plain JSON values: a complete description — N1,
    N2, Nu, the explicit T polynomial, λ and δ as numbers or (for weight sequences) explicit
    lists — plus the search parameters they come from (τ, T order, ramps, T root pair) and
    the reference prefilter's corner ``prefilter_hz`` (0: none; outside the RST law)."""
    des = design_candidate(cand, problem)
    s = des.settings
    c = {**CANDIDATE_DEFAULTS, **cand}

    def num_or_list(v: Any) -> float | list[float]:
        return [float(x) for x in v] if isinstance(v, tuple) else float(v)

    return {"Np": s.N_p, "Nu": s.N_u, "lam": num_or_list(s.lam), "delta": num_or_list(s.delta),
            "delta_base": float(c.get("delta", problem.space.delta)),
            "delta_ramp": float(c["delta_ramp"]), "lam_ramp": float(c["lam_ramp"]),
            "tau": float(s.tau), "T_order": int(s.T_order), "T2_r": float(c["T2_r"]),
            "T2_theta": float(c["T2_theta"]), "N1_extra": int(c["N1_extra"]),
            "N1": des.N1, "N2": des.N2, "T": [float(x) for x in des.T],
            "prefilter_hz": float(c["prefilter_hz"])}


def _summary(v: dict[str, Any], problem: TuneProblem) -> dict[str, Any]:
    cand = v["candidate"]
    out: dict[str, Any] = {"settings": None if cand is None else settings_dict(cand, problem)}
    out.update({k: v[k] for k in FIGURE_KEYS})
    out["verified"] = bool(v["meets_spec"])
    out["reasons"] = list(v["reasons"])
    out["per_case"] = {
        "analysis": [{"case": c, "max_pole_magnitude": m, "damping": z,
                      "damping_all_modes": za}
                     for c, m, z, za in zip(v["cases"], v["max_pole_magnitude"], v["damping"],
                                            v["damping_all_modes"], strict=True)],
        "simulation": v["sim_cases"],
    }
    return out


def _spread(front: list[dict[str, Any]], n: int) -> list[dict[str, Any]]:
    if len(front) <= n:
        return list(front)
    idx = np.unique(np.round(np.linspace(0, len(front) - 1, n)).astype(int))
    return [front[i] for i in idx]


def _verify_all(items: Sequence[dict[str, Any] | None], problem: TuneProblem, points: int,
                executor: Executor | None) -> list[dict[str, Any]]:
    if executor is None:
        return [verify(c, problem, points) for c in items]
    futs = [executor.submit(verify, c, problem, points) for c in items]
    return [f.result() for f in futs]



def pareto_fields(rec: dict[str, Any], members: list[dict[str, Any]]) -> dict[str, Any]:
    """The Pareto and rejection fields of a ``tune`` result (GPC-only and duel alike).

    Parameters
    ----------
    rec : dict
        The search record (:func:`search`): ``pareto``, ``results``, ``rejected_regions``.
    members : list of dict
        The re-verified Pareto members (:func:`_summary` of each, with ``verified``).

    Returns
    -------
    dict
        ``pareto`` (the verified members), ``pareto_size``,
        ``pareto_rejected_on_verification``, ``pareto_keys``, ``pareto_search`` (search-grid
        figures), ``rejected_regions`` and ``rejection_counts`` (per reason, nonzero only).
    """
    counts: Counter[str] = Counter(k for r in rec["results"] for k in r["reasons"])
    return {
        "pareto": [p for p in members if p["verified"]],
        "pareto_size": len(rec["pareto"]),
        "pareto_rejected_on_verification": sum(1 for p in members if not p["verified"]),
        "pareto_keys": list(PARETO_KEYS),
        "pareto_search": [{**parameters_of(r), **{k: r[k] for k in PARETO_KEYS}}
                          for r in rec["pareto"]],
        "rejected_regions": rec["rejected_regions"],
        "rejection_counts": {k: counts[k] for k in REASONS if counts[k]},
    }

def tune(problem: TuneProblem, n_samples: int = 2048, refine_budget: int = 150,
         n_starts: int = 3, seed: int = 0, executor: Executor | None = None,
         workers: int | None = None, progress: bool = False, verify_points: int = 11,
         max_pareto: int = 8, n_verify: int = 6,
         log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Search robust GPC settings and re-verify what is returned.

    Runs :func:`search` (the paper's operating point is one of the coarse candidates), then
    re-verifies with :func:`~gpcdrive.tuner.evaluate.verify` — analysis on a ``verify_points``
    ratio grid and time simulation of every plant incl. the backlash case — the ``n_verify``
    best candidates of the search and up to ``max_pareto`` members of its Pareto set (spread
    along the settling time); the chosen design is the best of those that pass, by the
    objective on the *verified* figures (the worst case on the denser grid can be worse than
    on the search grid: settling time is not monotone in the ratio). The paper's operating
    point and the PI baseline are verified too, for comparison.

    Parameters
    ----------
    problem : TuneProblem
        Plant set, spec, search space and operating points.
    n_samples : int
        Sobol points of the coarse stage.
    refine_budget : int
        Approximate number of extra candidates for the refinement (0: none).
    n_starts : int
        Refinement starts.
    seed : int
        Sobol scrambling seed (deterministic for a given seed).
    executor : Executor, optional
        Where evaluations run (default: a local process pool of ``workers``).
    workers : int, optional
        ``None`` uses every core, ``1`` runs everything in this process.
    progress : bool
        Show progress bars.
    verify_points : int
        Ratio-grid points of the re-verification.
    max_pareto : int
        Pareto members re-verified.
    n_verify : int
        Best search candidates re-verified.
    log : callable, optional
        Called with one line of text per stage.

    Returns
    -------
    dict
        Top level: the chosen design — ``settings``, the worst-case figures of
        :data:`FIGURE_KEYS`, ``verified``, ``reasons``, ``per_case`` — and ``found`` (a
        verified design meets the spec), ``pareto`` (verified members, same form),
        ``pareto_size``, ``pareto_search`` (parameters and search-grid objectives of every
        member: *not* re-verified, for plots and CSV), ``rejected_regions``,
        ``rejection_counts``, ``paper_operating_point``, ``pi_baseline``,
        ``candidates_evaluated``, ``candidates_coarse``, ``candidates_feasible``,
        ``search_time_s``, ``wall_time_s``, ``candidates_per_s``.

    Examples
    --------
    A tiny search (a few candidates, no refinement, linear analysis only):

    >>> from gpcdrive import config
    >>> from gpcdrive.tuner.evaluate import TuneProblem
    >>> pr = TuneProblem(config.load().data, simulate=False)
    >>> r = tune(pr, n_samples=4, refine_budget=0, n_starts=1, workers=1, verify_points=3,
    ...          max_pareto=1, n_verify=1)
    >>> r["candidates_evaluated"] >= 4, "paper_operating_point" in r
    (True, True)
    """
    t0 = time.perf_counter()
    own = None
    if executor is None and (workers is None or workers > 1):
        own = executor = LocalExecutor(workers)  # workers die with this process
    try:
        rec = search(problem, n_samples=n_samples, refine_budget=refine_budget,
                     n_starts=n_starts, seed=seed, executor=executor, progress=progress,
                     extra=[PAPER_OPERATING_POINT], log=log)
        ranked = sorted(rec["results"], key=score)
        top = [r["candidate"] for r in ranked if r["feasible"]][:n_verify]
        members = [r["candidate"] for r in _spread(rec["pareto"], max_pareto)]
        items: list[dict[str, Any] | None] = [*top, *members, PAPER_OPERATING_POINT, None]
        checked = _verify_all(items, problem, verify_points, executor)
        v_top = checked[: len(top)]
        v_members = checked[len(top) : len(top) + len(members)]
        v_paper, v_pi = checked[-2], checked[-1]
        # the choice is made on the verified figures (denser grid), not the search's
        passing = [v for v in v_top + v_members if v["meets_spec"]]
        chosen = min(passing, key=lambda v: objective(v, problem.objective)) \
            if passing else None
        found = chosen is not None
        if chosen is None:  # nothing verified: report the least-violating candidate honestly
            valid = [r for r in ranked if r["reasons"] != ["invalid_settings"]]
            if not valid:
                raise ParameterError("tune search space", "every candidate",
                                     "at least one valid GPC setting (check Np_min >= Nu_max)")
            chosen = verify(valid[0]["candidate"], problem, verify_points)
    finally:
        if own is not None:
            own.shutdown()
    out = _summary(chosen, problem)
    out.update({
        "found": found,
        **pareto_fields(rec, [_summary(v, problem) for v in v_members]),
        "paper_operating_point": _summary(v_paper, problem),
        "pi_baseline": _summary(v_pi, problem),
        "candidates_evaluated": rec["n_evaluated"],
        "candidates_coarse": rec["n_coarse"],
        "candidates_feasible": sum(1 for r in rec["results"] if r["feasible"]),
        "search_time_s": rec["wall_time_s"],
        "coarse_time_s": rec["coarse_time_s"],
        "wall_time_s": time.perf_counter() - t0,
        "candidates_per_s": rec["n_evaluated"] / max(rec["wall_time_s"], 1e-9),
        "verify_ratio_points": int(verify_points),
    })
    return out
