"""The duel's multi-objective view: five figures, Pareto fronts, dominance, knee.

The five figures of the GPC-vs-PI duel (:data:`DUEL_KEYS`), each a worst case over the
uncertainty set: settling time (minimised), damping of the resonant pole pair (maximised),
peak shaft torque, S_un peak and S_yn peak (minimised). :func:`duel_vector` turns a result
into a vector that is minimised in every entry (the damping negated), so one dominance rule
serves all.

Examples
--------
>>> a = {"settling_time_s": 0.1, "min_damping_over_set": 0.5, "peak_shaft_torque_Nm": 30.0,
...      "S_un_peak_db": 20.0, "S_yn_peak_db": 3.0}
>>> b = {**a, "S_yn_peak_db": 4.0}
>>> dominates_all(a, b), dominates_all(a, {**b, "settling_time_s": 0.2,
...     "min_damping_over_set": 0.4, "peak_shaft_torque_Nm": 31.0, "S_un_peak_db": 21.0})
(False, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

DUEL_KEYS: tuple[str, ...] = ("settling_time_s", "min_damping_over_set",
                              "peak_shaft_torque_Nm", "S_un_peak_db", "S_yn_peak_db")
"""The five figures of the duel, worst case over the set."""

STANDARD_KEYS: tuple[str, ...] = DUEL_KEYS[:3] + ("CS_peak_db", "S_peak_db")
"""The duel's figures with the standard forms in place of the paper's T-weighted ones: the
control sensitivity peak max|C/(1 + GC)| for S_un = -T·CS and the sensitivity peak
max|1/(1 + GC)| (the inverse modulus margin) for S_yn = T·S. For the PI (T = 1) both pairs
are equal; for a GPC whose T is not 1 they are not."""

DUEL_SENSE: dict[str, int] = {"settling_time_s": 1, "min_damping_over_set": -1,
                              "peak_shaft_torque_Nm": 1, "S_un_peak_db": 1, "S_yn_peak_db": 1,
                              "S_peak_db": 1, "CS_peak_db": 1}
"""+1: smaller is better, -1: larger is better."""

DUEL_UNITS: dict[str, str] = {"settling_time_s": "s", "min_damping_over_set": "",
                              "peak_shaft_torque_Nm": "Nm", "S_un_peak_db": "dB",
                              "S_yn_peak_db": "dB", "S_peak_db": "dB",
                              "CS_peak_db": "dB"}


def duel_vector(fig: dict[str, Any], keys: Sequence[str] = DUEL_KEYS) -> tuple[float, ...]:
    """The figures ``keys`` of ``fig`` as a vector minimised in every entry (missing or
    non-finite figures count as +inf: worst)."""
    out = []
    for k in keys:
        v = float(fig.get(k, math.nan)) * DUEL_SENSE.get(k, 1)
        out.append(v if math.isfinite(v) else math.inf)
    return tuple(out)


def pareto_dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """Pareto dominance of minimised vectors: ``a`` no worse everywhere, better somewhere."""
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(
        x < y for x, y in zip(a, b, strict=True))


def dominates_all(a: dict[str, Any], b: dict[str, Any],
                  keys: Sequence[str] = DUEL_KEYS) -> bool:
    """``a`` is strictly better than ``b`` on every figure of ``keys`` (the duel's verdict:
    "dominates on all five")."""
    va, vb = duel_vector(a, keys), duel_vector(b, keys)
    return all(x < y for x, y in zip(va, vb, strict=True))


def margins(a: dict[str, Any], b: dict[str, Any],
            keys: Sequence[str] = DUEL_KEYS) -> dict[str, float]:
    """Per figure, how much ``a`` is better than ``b`` (> 0: ``a`` ahead, in the figure's
    unit; for the damping a larger ζ is better)."""
    return {k: DUEL_SENSE[k] * (float(b[k]) - float(a[k])) for k in keys}


def front(results: Sequence[dict[str, Any]], keys: Sequence[str] = DUEL_KEYS
          ) -> list[dict[str, Any]]:
    """The feasible results not Pareto-dominated by another feasible result over ``keys``
    (sense of :data:`DUEL_SENSE`); duplicates in objective space keep their first occurrence;
    sorted by the first key. O(n·m) with m the front size (sort + sweep)."""
    feas = [r for r in results if r.get("feasible", True)]
    vecs = [duel_vector(r, keys) for r in feas]
    order = sorted(range(len(feas)), key=lambda i: vecs[i])
    kept: list[int] = []
    seen: set[tuple[float, ...]] = set()
    for i in order:  # lexicographic order: nothing later can dominate an earlier vector
        v = vecs[i]
        if v in seen or not all(math.isfinite(x) for x in v):
            continue
        if any(pareto_dominates(vecs[j], v) for j in kept):
            continue
        kept.append(i)
        seen.add(v)
    return [feas[i] for i in kept]


def knee(members: Sequence[dict[str, Any]], keys: Sequence[str] = DUEL_KEYS
         ) -> dict[str, Any] | None:
    """The knee of a front: the member nearest (Euclidean) to the ideal point after scaling
    each figure to [0, 1] over the front (0 = best member's value, 1 = worst's); ties by
    order. ``None`` for an empty front."""
    if not members:
        return None
    v = np.array([duel_vector(m, keys) for m in members], dtype=float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    d = np.sqrt((((v - lo) / span) ** 2).sum(axis=1))
    return members[int(np.argmin(d))]


def spread(members: Sequence[dict[str, Any]], n: int, key: str = DUEL_KEYS[0]
           ) -> list[dict[str, Any]]:
    """Up to ``n`` members evenly spread along ``key`` (all if there are fewer)."""
    ms = sorted(members, key=lambda m: float(m[key]))
    if len(ms) <= n:
        return list(ms)
    idx = np.unique(np.round(np.linspace(0, len(ms) - 1, n)).astype(int))
    return [ms[i] for i in idx]


def verdict(gpc: dict[str, Any], rivals: dict[str, dict[str, Any]],
            keys: Sequence[str] = DUEL_KEYS) -> dict[str, Any]:
    """The duel in numbers: per rival ``{"dominated": bool, "margins": {...}, "ahead":
    [figures where the rival is better or equal]}`` and ``dominates`` (all rivals dominated).
    Every flag is computed from the same figures that are printed."""
    per = {}
    for name, r in rivals.items():
        m = margins(gpc, r, keys)
        per[name] = {"dominated": dominates_all(gpc, r, keys), "margins": m,
                     "ahead": [k for k in keys if not m[k] > 0.0]}
    return {"dominates": all(p["dominated"] for p in per.values()), "rivals": per}
