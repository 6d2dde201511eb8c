"""Robust auto-tuning of the GPC — and of the PI, the same way — over a load-inertia (and c_T,
d_T, dead-time) uncertainty set.

``tune(problem)`` (:func:`gpcdrive.tuner.duel.tune`) searches the GPC (N_p, N_u, λ(j), δ(j),
τ, T order, a free T root pair, N1; coarse Sobol stage in parallel + pattern-search
refinement) and the PI (gains, feedback low-pass / notch, reference prefilter) against one
:class:`TuneSpec` on every plant of an :class:`UncertaintySet`, builds both Pareto fronts over
five figures, re-verifies by analysis and time simulation, and chooses the GPC that dominates
the tuned and the baseline PI if one exists, else the knee of its front.
"""

from gpcdrive.tuner.duel import tune
from gpcdrive.tuner.evaluate import TuneProblem, evaluate, verify
from gpcdrive.tuner.pi_tune import PISpace, evaluate_pi
from gpcdrive.tuner.search import pareto_front, search
from gpcdrive.tuner.spec import (
    PAPER_OPERATING_POINT,
    REASONS,
    PlantCase,
    SearchSpace,
    TuneSpec,
    UncertaintySet,
)

__all__ = [
    "PAPER_OPERATING_POINT",
    "PISpace",
    "REASONS",
    "PlantCase",
    "SearchSpace",
    "TuneProblem",
    "TuneSpec",
    "UncertaintySet",
    "evaluate",
    "evaluate_pi",
    "pareto_front",
    "search",
    "tune",
    "verify",
]
