"""Tuning the PI speed controller the same way as the GPC: same spec, plants, search, figures.

The PI of :mod:`gpcdrive.control.pi` with the filters industrial speed loops on resonant
drives use — a first-order low-pass and a notch on the speed feedback, a first-order
reference prefilter — is an RST controller too (:func:`~gpcdrive.control.pi.pi_feedback_rst`),
so :func:`evaluate_pi` judges it with exactly the GPC's functions: closed-loop poles, resonant
damping and S_un / S_yn peaks over the uncertainty set
(:func:`~gpcdrive.tuner.evaluate.analyse_design`), then the same time simulations
(:func:`~gpcdrive.tuner.evaluate.simulate_design`, the PI kernel with the candidate's
``pi.*`` settings), and the same :class:`~gpcdrive.tuner.spec.TuneSpec`.

A PI candidate is a dict of plain numbers: the rigid-body bandwidth ``bandwidth_hz`` and
integral ratio ``ki_ratio`` (``k_p = 2 J ω_b / k_T``, ``k_i = ki_ratio · k_p ω_b / 2``; ratio 1
is the ``bandwidth`` rule of ``[pi]``: both rigid-body poles at -ω_b), the resulting ``kp``,
``ki``, and the filters ``lowpass_hz``, ``notch_hz``, ``notch_width``, ``notch_depth``,
``prefilter_hz`` (0 Hz: filter off).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from gpcdrive.control.pi import PIFilters, loop_delay_s, pi_feedback_rst, tune_pi
from gpcdrive.design.rst import RST
from gpcdrive.errors import GpcdriveError, ParameterError
from gpcdrive.tuner.evaluate import TuneProblem, analyse_design, judge, simulate_design
from gpcdrive.validate import check_positive

PI_PARAMETERS: tuple[str, ...] = ("bandwidth_hz", "ki_ratio", "lowpass_hz", "notch_hz",
                                  "notch_width", "notch_depth", "prefilter_hz")
"""Unit-cube coordinates of a PI candidate, in order."""

FILTER_KEYS: tuple[str, ...] = ("lowpass_hz", "notch_hz", "notch_width", "notch_depth",
                                "prefilter_hz")

OFF_SHARE = 0.25
"""Share of a filter's corner coordinate that means "filter off"."""


def _log_map(x: float, lo: float, hi: float) -> float:
    return float(math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo))))


def _log_unmap(v: float, lo: float, hi: float) -> float:
    return (math.log(v) - math.log(lo)) / max(math.log(hi) - math.log(lo), 1e-12)


@dataclass(frozen=True)
class PISpace:
    """Ranges of the searched PI parameters (corners log-uniform; a quarter of each filter's
    coordinate switches it off).

    Parameters
    ----------
    bandwidth_hz_min, bandwidth_hz_max : float
        Rigid-body bandwidth f_b (Hz) that sets ``k_p = 2 J 2π f_b / k_T``.
    ki_ratio_min, ki_ratio_max : float
        ``k_i / (k_p ω_b / 2)`` (1: the double rigid-body pole of the ``bandwidth`` rule).
    lowpass_hz_min, lowpass_hz_max : float
        Feedback low-pass corner range (Hz); 0 for ``lowpass_hz_max`` disables the filter.
    notch_ratio_min, notch_ratio_max : float
        Notch centre range as multiples of the nominal resonance frequency; 0 max disables.
    notch_width_min, notch_width_max : float
        Range of the notch's pole damping ζ_p.
    notch_depth_max : float
        Largest centre gain ζ_z/ζ_p (the range is [0, max]).
    prefilter_hz_min, prefilter_hz_max : float
        Reference prefilter corner range (Hz); 0 max disables.
    """

    bandwidth_hz_min: float = 1.0
    bandwidth_hz_max: float = 40.0
    ki_ratio_min: float = 0.05
    ki_ratio_max: float = 4.0
    lowpass_hz_min: float = 20.0
    lowpass_hz_max: float = 1000.0
    notch_ratio_min: float = 0.6
    notch_ratio_max: float = 1.6
    notch_width_min: float = 0.05
    notch_width_max: float = 1.0
    notch_depth_max: float = 0.5
    prefilter_hz_min: float = 1.0
    prefilter_hz_max: float = 100.0

    def __post_init__(self) -> None:
        for lo, hi in (("bandwidth_hz_min", "bandwidth_hz_max"), ("ki_ratio_min", "ki_ratio_max"),
                       ("lowpass_hz_min", "lowpass_hz_max"), ("notch_ratio_min", "notch_ratio_max"),
                       ("notch_width_min", "notch_width_max"),
                       ("prefilter_hz_min", "prefilter_hz_max")):
            a, b = getattr(self, lo), getattr(self, hi)
            check_positive(f"tune.pi_{lo}", a)
            may_be_off = hi in ("lowpass_hz_max", "notch_ratio_max", "prefilter_hz_max")
            if not (b >= a or (may_be_off and b == 0.0)):
                raise ParameterError(f"tune.pi_{hi}", b, f"a number >= tune.pi_{lo} = {a}"
                                     + (" (or 0: off)" if may_be_off else ""))
        if not 0.0 <= self.notch_depth_max < 1.0:
            raise ParameterError("tune.pi_notch_depth_max", self.notch_depth_max,
                                 "a number in [0, 1)")

    @property
    def dim(self) -> int:
        """Number of unit-cube coordinates."""
        return len(PI_PARAMETERS)

    def _corner(self, x: float, lo: float, hi: float) -> float:
        if hi <= 0.0 or x < OFF_SHARE:
            return 0.0
        return _log_map((x - OFF_SHARE) / (1.0 - OFF_SHARE), lo, hi)

    def _corner_unit(self, v: float, lo: float, hi: float) -> float:
        if v <= 0.0 or hi <= 0.0:
            return 0.5 * OFF_SHARE
        return OFF_SHARE + _log_unmap(v, lo, hi) * (1.0 - OFF_SHARE)

    def from_unit(self, u: np.ndarray, problem: TuneProblem) -> dict[str, float]:
        """The candidate of a point of [0, 1)^7 (``problem`` gives the nominal plant)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0 - 1e-12)
        f_res = problem.nominal.resonance_hz
        nr = self._corner(u[3], self.notch_ratio_min, self.notch_ratio_max)
        cand = {
            "bandwidth_hz": _log_map(u[0], self.bandwidth_hz_min, self.bandwidth_hz_max),
            "ki_ratio": _log_map(u[1], self.ki_ratio_min, self.ki_ratio_max),
            "lowpass_hz": self._corner(u[2], self.lowpass_hz_min, self.lowpass_hz_max),
            "notch_hz": nr * f_res,
            "notch_width": _log_map(u[4], self.notch_width_min, self.notch_width_max),
            "notch_depth": float(u[5] * self.notch_depth_max),
            "prefilter_hz": self._corner(u[6], self.prefilter_hz_min, self.prefilter_hz_max),
        }
        return with_gains(cand, problem)

    def to_unit(self, cand: dict[str, float], problem: TuneProblem) -> np.ndarray:
        """Inverse of :meth:`from_unit` (an off filter maps to the middle of its off share)."""
        f_res = problem.nominal.resonance_hz
        return np.array([
            _log_unmap(cand["bandwidth_hz"], self.bandwidth_hz_min, self.bandwidth_hz_max),
            _log_unmap(cand["ki_ratio"], self.ki_ratio_min, self.ki_ratio_max),
            self._corner_unit(cand["lowpass_hz"], self.lowpass_hz_min, self.lowpass_hz_max),
            self._corner_unit(cand["notch_hz"] / f_res, self.notch_ratio_min,
                              self.notch_ratio_max),
            _log_unmap(cand["notch_width"], self.notch_width_min, self.notch_width_max),
            cand["notch_depth"] / self.notch_depth_max if self.notch_depth_max > 0 else 0.0,
            self._corner_unit(cand["prefilter_hz"], self.prefilter_hz_min,
                              self.prefilter_hz_max),
        ])

    def replace(self, **changes: object) -> PISpace:
        """A copy with some fields changed (validated again)."""
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        vals.update(changes)
        return PISpace(**vals)


def with_gains(cand: dict[str, float], problem: TuneProblem) -> dict[str, float]:
    """``cand`` with ``kp`` (A s/rad) and ``ki`` (A/rad) from its bandwidth and ratio on the
    nominal rigid-body model ``k_T / (J_total s)``."""
    p = problem.nominal
    wb = 2.0 * math.pi * float(cand["bandwidth_hz"])
    kp = 2.0 * p.J_total * wb / p.k_T
    return {**cand, "kp": kp, "ki": float(cand["ki_ratio"]) * kp * wb / 2.0}


def filters_of(cand: dict[str, float]) -> PIFilters:
    """The :class:`PIFilters` of a candidate."""
    return PIFilters(**{k: float(cand.get(k, getattr(PIFilters(), k))) for k in FILTER_KEYS})


def pi_overrides(cand: dict[str, float]) -> dict[str, Any]:
    """The ``pi.*`` configuration overrides that make ``[pi]`` this candidate."""
    f = filters_of(cand)
    return {"pi.tuning": "explicit", "pi.kp": float(cand["kp"]), "pi.ki": float(cand["ki"]),
            **{f"pi.{k}": getattr(f, k) for k in FILTER_KEYS}}


def baseline_candidate(problem: TuneProblem) -> dict[str, float]:
    """The untuned PI of ``[pi]`` (its rule on the nominal rigid-body model, its filters) as a
    candidate, so it is evaluated by the same code as the tuned ones."""
    c = problem.config
    pc, s = c["pi"], c["sim"]
    bw = s["current_bandwidth_hz"] if s["current_loop"] == "first_order" else None
    kp, ki = tune_pi(c.plant(), pc["tuning"],
                     loop_delay_s(c.Ts, c["control"]["dead_time"], bw), a=pc["a"],
                     bandwidth_hz=pc["bandwidth_hz"], kp=pc["kp"], ki=pc["ki"])
    p = problem.nominal
    wb = kp * p.k_T / (2.0 * p.J_total)
    return {"bandwidth_hz": wb / (2.0 * math.pi), "ki_ratio": ki / (kp * wb / 2.0),
            "kp": kp, "ki": ki, **{k: float(pc[k]) for k in FILTER_KEYS}}


def pi_rst_of(cand: dict[str, float], problem: TuneProblem) -> RST:
    """The candidate's feedback law in RST form on the nominal model (for the analysis)."""
    return pi_feedback_rst(float(cand["kp"]), float(cand["ki"]), problem.nominal_model,
                           filters_of(cand))


def evaluate_pi(cand: dict[str, float], problem: TuneProblem) -> dict[str, Any]:
    """Evaluate a PI candidate exactly as :func:`~gpcdrive.tuner.evaluate.evaluate` does a
    GPC one (same stages, figures, reasons, violation and objective).

    Parameters
    ----------
    cand : dict
        A PI candidate (see the module docstring; ``kp`` and ``ki`` included).
    problem : TuneProblem

    Returns
    -------
    dict
        The same keys as :func:`~gpcdrive.tuner.evaluate.evaluate`.

    Examples
    --------
    >>> from gpcdrive import config
    >>> pr = TuneProblem(config.load().data, simulate=False)
    >>> evaluate_pi(baseline_candidate(pr), pr)["stage"]
    'analysis'
    """
    out: dict[str, Any] = {"candidate": dict(cand), "feasible": False, "reasons": [],
                           "stage": "design", "objective": math.inf, "controller": "pi"}
    try:
        rst = pi_rst_of(cand, problem)
    except GpcdriveError as e:  # settings the design rejects; anything else is a bug
        out.update(reasons=["invalid_settings"], error=str(e), violation=1e6)
        return out
    return judge(out, analyse_design(rst, problem), problem,
                 lambda: simulate_design(None, problem, pi=pi_overrides(cand)))


def evaluate_pi_batch(cands: Sequence[dict[str, float]], problem: TuneProblem
                      ) -> list[dict[str, Any]]:
    """:func:`evaluate_pi` for several candidates (one task for an executor)."""
    return [evaluate_pi(c, problem) for c in cands]


def verify_pi(cand: dict[str, float], problem: TuneProblem, ratio_points: int = 11,
              keep_results: bool = False) -> dict[str, Any]:
    """Re-verify a PI candidate like :func:`~gpcdrive.tuner.evaluate.verify` does a GPC one:
    analysis (refined peaks) and simulation of every plant of a ``ratio_points`` grid."""
    dense = problem.with_ratio_points(ratio_points)
    out: dict[str, Any] = {"candidate": dict(cand), "controller": "pi"}
    out.update(analyse_design(pi_rst_of(cand, dense), dense, refine_peaks=True))
    out.update(simulate_design(None, dense, keep_results=keep_results, pi=pi_overrides(cand)))
    reasons = dense.spec.analysis_violations(out) + dense.spec.simulation_violations(out)
    out["reasons"] = reasons
    out["meets_spec"] = not reasons
    if keep_results:
        out["design"] = None
    return out


# ---- the search ------------------------------------------------------------------------------


def refine_unit(ev: Any, to_cand: Any, to_unit: Any, starts: Sequence[dict[str, Any]],
                budget: int, score: Any, step0: float = 0.08, step_min: float = 0.005
                ) -> list[dict[str, Any]]:
    """Parallel compass search in the unit cube (the GPC refinement's rule on any space).

    ``ev(cands) -> results`` evaluates (cached), ``to_cand(u)`` / ``to_unit(cand)`` map
    between the cube and candidates, ``score(result)`` is minimised. Each iteration
    evaluates the ± moves of every coordinate at once, takes the best improvement, halves the
    step when none improves; about ``budget`` evaluations over all starts. Returns the final
    result of every start.
    """
    finals = []
    per_start = max(1, budget // max(len(starts), 1))
    for start in starts:
        cur = ev([start])[0]
        used, step = 0, step0
        while step >= step_min and used < per_start:
            u = to_unit(cur["candidate"])
            moves = []
            for i in range(u.size):
                for sgn in (-1.0, 1.0):
                    v = u.copy()
                    v[i] = min(max(v[i] + sgn * step, 0.0), 1.0 - 1e-12)
                    if v[i] != u[i]:
                        moves.append(to_cand(v))
            res = ev(moves, desc="refine PI")
            used += len(moves)
            best = min(res, key=score) if res else None
            if best is not None and score(best) < score(cur):
                cur = best
            else:
                step *= 0.5
        finals.append(cur)
    return finals
