"""Cost estimates before big work, checked against the ``[limits]`` configuration section.

A run that would take hours or fill memory is refused before it starts, with one line naming
the keys that set its size and the ``limits.*`` key that bounds it (raise the limit with
``--set limits.KEY=...`` to run it anyway). The estimates are exact counts, not timings:

- one simulation: ``sim.t_end · control.fs`` control periods (each stored: ~100-200 B) and
  ``· sim.substeps`` integration steps (~3-10 million per second on one core);
- one tune run: the candidates ``tune.samples + tune.refine_budget + tune.pi_samples +
  tune.pi_refine_budget + tune.duel_budget``;
- one sweep: the grid points (product of the value-list lengths).

Works on anything indexable like :class:`gpcdrive.config.Config` (``c["limits"]["..."]``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from gpcdrive.errors import CostLimitError

TUNE_KEYS = ("samples", "refine_budget", "pi_samples", "pi_refine_budget", "duel_budget")


def _limits(config: Any) -> Mapping[str, Any]:
    try:
        return config["limits"]
    except KeyError:  # a document without the section: the schema defaults apply upstream
        return {}


def simulation_cost(config: Any) -> dict[str, float]:
    """``{"periods": t_end·fs, "substeps": t_end·fs·substeps}`` of one ``[sim]`` run.

    Examples
    --------
    >>> simulation_cost({"sim": {"t_end": 2.0, "substeps": 10}, "control": {"fs": 3000.0}})
    {'periods': 6000.0, 'substeps': 60000.0}
    """
    periods = float(config["sim"]["t_end"]) * float(config["control"]["fs"])
    return {"periods": periods, "substeps": periods * int(config["sim"]["substeps"])}


def check_simulation(config: Any) -> dict[str, float]:
    """Raise :class:`CostLimitError` if one simulation exceeds ``limits.max_sim_periods`` or
    ``limits.max_sim_substeps``; returns :func:`simulation_cost`."""
    cost = simulation_cost(config)
    lim = _limits(config)
    if "max_sim_periods" in lim and cost["periods"] > lim["max_sim_periods"]:
        raise CostLimitError("control periods sim.t_end·control.fs", cost["periods"],
                             "limits.max_sim_periods", lim["max_sim_periods"])
    if "max_sim_substeps" in lim and cost["substeps"] > lim["max_sim_substeps"]:
        raise CostLimitError("integration steps sim.t_end·control.fs·sim.substeps",
                             cost["substeps"], "limits.max_sim_substeps",
                             lim["max_sim_substeps"])
    return cost


def check_tune(config: Any) -> int:
    """Raise :class:`CostLimitError` if a tune run's candidates exceed
    ``limits.max_tune_candidates``; returns the number of candidates."""
    t = config["tune"]
    n = sum(int(t.get(k, 0) or 0) for k in TUNE_KEYS)
    lim = _limits(config)
    if "max_tune_candidates" in lim and n > lim["max_tune_candidates"]:
        keys = " + ".join(f"tune.{k}" for k in TUNE_KEYS if k in t)
        raise CostLimitError(f"tune candidates {keys}", n, "limits.max_tune_candidates",
                             lim["max_tune_candidates"])
    return n


def check_sweep(config: Any, lengths: Mapping[str, int]) -> int:
    """Raise :class:`CostLimitError` if the grid of value lists (``{"key": len}``) has more
    points than ``limits.max_sweep_points``; returns the number of points."""
    n = math.prod(int(v) for v in lengths.values()) if lengths else 1
    lim = _limits(config)
    if "max_sweep_points" in lim and n > lim["max_sweep_points"]:
        keys = " × ".join(f"{k} ({v})" for k, v in lengths.items())
        raise CostLimitError(f"sweep grid points {keys}", n, "limits.max_sweep_points",
                             lim["max_sweep_points"])
    return n
