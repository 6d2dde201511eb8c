"""The robust auto-tuning study of a configuration: what ``gpcdrive tune`` and the
reproduction report compute, in one place.

* :func:`tune_study`: the GPC and PI searches of :func:`gpcdrive.tuner.duel.tune` with the
  effort and specification of ``[tune]`` (verification over ``analysis.ratio_points``);
* :func:`comparison`: the simulated runs of the chosen GPC, the paper's operating point, the
  tuned PI and the PI baseline on every plant of the set, their summaries and the duel's
  sensitivity functions (the figures' data);
* :func:`tuned_config`: the configuration with the tuned ``[gpc]`` section.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gpcdrive.config import Config
from gpcdrive.tuner.duel import comparison_runs, duel_sensitivities
from gpcdrive.tuner.duel import tune as run_tune
from gpcdrive.tuner.evaluate import TuneProblem, design_candidate
from gpcdrive.tuner.spec import PAPER_OPERATING_POINT


def tune_study(c: Config, problem: TuneProblem, workers: int | None = None,
               progress: bool = False, log: Callable[[str], None] | None = None,
               executor: Any = None) -> dict[str, Any]:
    """Run the duel search of ``problem`` with the effort settings of ``c["tune"]``.

    Parameters
    ----------
    c : Config
        Gives ``tune.samples``, ``refine_budget``, ``refine_starts``, ``seed``,
        ``max_pareto``, ``pi_samples``, ``pi_refine_budget``, ``duel_budget`` and
        ``analysis.ratio_points`` (verification grid).
    problem : TuneProblem
        Usually ``TuneProblem.from_config(c)``.
    workers : int, optional
        Worker processes (None: the tuner's default).
    progress, log
        Progress bar on stderr; a callable receiving log lines.
    executor : gpcdrive.exec.Executor, optional
        Where the candidates are evaluated (None: ``workers`` local processes).

    Returns
    -------
    dict
        The ``tune --json`` object (see :func:`gpcdrive.tuner.duel.tune`).
    """
    e = c.tune_effort()
    return run_tune(problem, n_samples=e.samples, refine_budget=e.refine_budget,
                    n_starts=e.refine_starts, seed=e.seed, workers=workers,
                    executor=executor, progress=progress,
                    verify_points=c["analysis"]["ratio_points"],
                    max_pareto=e.max_pareto, pi_samples=e.pi_samples,
                    pi_refine_budget=e.pi_refine_budget, duel_budget=e.duel_budget,
                    log=log)


def comparison(problem: TuneProblem, s: dict[str, Any]
               ) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """``(runs, summaries, sens)`` of a tuning result ``s``: the simulated comparison runs
    (tuned GPC, paper point, tuned PI, PI baseline), their summaries by name and the duel's
    sensitivity functions."""
    cand = s["parameters"]
    runs = comparison_runs(problem, {"tuned": cand, "paper": dict(PAPER_OPERATING_POINT)},
                           {"pi_tuned": s["pi_tuned"]["parameters"],
                            "pi": s["pi_baseline"]["parameters"]}, s["verify_ratio_points"])
    summaries = {"tuned": s, "paper": s["paper_operating_point"], "pi_tuned": s["pi_tuned"],
                 "pi": s["pi_baseline"]}
    sens = duel_sensitivities(problem, cand, s["pi_tuned"]["parameters"])
    return runs, summaries, sens


def tuned_config(c: Config, problem: TuneProblem, cand: dict[str, Any]) -> Config:
    """The configuration ``c`` with its ``[gpc]`` section set to the tuned candidate, ready
    for ``--config`` of every other command (SI weights; explicit T, N1, N2 and weight lists
    where the candidate uses them)."""
    st = problem.space.settings(cand, c["control"]["dead_time"])
    des = design_candidate(cand, problem)

    def plain(v: Any) -> Any:
        return [float(x) for x in v] if isinstance(v, tuple) else float(v)

    return c.with_overrides({"gpc.Np": st.N_p, "gpc.Nu": st.N_u, "gpc.lam": plain(st.lam),
                             "gpc.delta": plain(st.delta), "gpc.tau": float(st.tau),
                             "gpc.T_order": int(st.T_order),
                             "gpc.T": [float(x) for x in des.T],
                             "gpc.N1": int(des.N1), "gpc.N2": int(des.N2),
                             "gpc.scaling": "si"})
