"""Robust auto-tuning of the GPC over a load-inertia (and c_T, d_T, dead-time) uncertainty set.

``tune(problem)`` searches N_p, N_u, λ, τ and the T order n (coarse Sobol stage in parallel +
pattern-search refinement) against a :class:`TuneSpec` on every plant of an
:class:`UncertaintySet`, and re-verifies what it returns by analysis and time simulation.
"""

from gpcdrive.tune.evaluate import TuneProblem, evaluate, verify
from gpcdrive.tune.search import pareto_front, search, tune
from gpcdrive.tune.spec import (
    PAPER_OPERATING_POINT,
    REASONS,
    PlantCase,
    SearchSpace,
    TuneSpec,
    UncertaintySet,
)

__all__ = [
    "PAPER_OPERATING_POINT",
    "REASONS",
    "PlantCase",
    "SearchSpace",
    "TuneProblem",
    "TuneSpec",
    "UncertaintySet",
    "evaluate",
    "pareto_front",
    "search",
    "tune",
    "verify",
]
