"""Robustness and sensitivity studies of one GPC design: what ``gpcdrive analyze`` computes,
shared by the CLI, the reproduction report and the app.

* :func:`analysis_study`: the design, its sensitivity functions (eqs. 20-22 and the standard
  forms), the closed-loop poles over the J_load ratio grid of ``[analysis]`` (Fig. 6), the
  tuning sweeps asked for, and the JSON summary (:func:`analyze_summary`);
* :func:`j_load_boundary`, :func:`parameter_summary`: the stability-boundary searches
  (bisection of the stable ratio interval of J_load, c_T, d_T, k_T, J_drive; the largest
  stable dead time);
* :func:`t_order_sensitivities`: the T-order redesigns of Fig. 4 (n = 0, 1, 2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpcdrive.analysis.robustness import (
    RATIO_PARAMS,
    RobustnessResult,
    is_stable_at,
    load_ratio_sweep,
    max_stable_dead_time,
    resonant_pole_damping,
    stability_boundary,
)
from gpcdrive.analysis.sensitivity import SensitivityResult, sensitivities
from gpcdrive.config import Config
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.studies.tuning import TuningTable, n_p_min, swept_config, tuning_sweep

T_ORDERS = (0, 1, 2)
"""T-filter orders of Fig. 4."""


@dataclass(frozen=True)
class AnalysisStudy:
    """Everything ``gpcdrive analyze`` computes for one configuration.

    Attributes
    ----------
    design : GPCDesign
    sensitivity : SensitivityResult
        Over ``analysis.freq_points`` frequencies up to Nyquist.
    robustness : RobustnessResult
        Over the J_load ratio grid of ``[analysis]`` (design kept nominal).
    tables : list of TuningTable
        The tuning sweeps asked for.
    summary : dict
        The ``analyze --json`` object (:func:`analyze_summary`).
    """

    design: GPCDesign
    sensitivity: SensitivityResult
    robustness: RobustnessResult
    tables: list[TuningTable] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


def ratio_grid(c: Config) -> np.ndarray:
    """The J_load ratio grid ``linspace(ratio_min, ratio_max, ratio_points)`` of
    ``[analysis]``."""
    a = c["analysis"]
    return np.linspace(a["ratio_min"], a["ratio_max"], a["ratio_points"])


def analysis_study(c: Config, sweeps: Sequence[tuple[str, Sequence[float]]] = (),
                   simulate: bool = False, executor: Any = None) -> AnalysisStudy:
    """Design, sensitivities, J_load robustness, tuning sweeps and summary of ``c``.

    Parameters
    ----------
    c : Config
        The configuration (``[analysis]`` gives the grids).
    sweeps : sequence of (param, values)
        Tuning sweeps (:func:`gpcdrive.studies.tuning.tuning_sweep`), e.g.
        ``[("delta", [0.4, 1, 5])]``.
    simulate : bool
        Add the step metrics of a closed-loop simulation to each sweep.
    executor : Executor, optional
        Where the tuning sweeps' redesigns and simulations run (one task per value; local
        pool or Dask, :func:`gpcdrive.exec.make_executor`); default: in this process.

    Returns
    -------
    AnalysisStudy

    Examples
    --------
    >>> from gpcdrive import config
    >>> s = analysis_study(config.load(overrides=["analysis.freq_points=64",
    ...                                           "analysis.ratio_points=3"]))
    >>> s.summary["nominal"]["stable"], len(s.summary["robustness"]["ratios"])
    (True, 3)
    """
    d = c.design()
    a = c["analysis"]
    sens = sensitivities(d.rst, n_freq=a["freq_points"])
    rob = load_ratio_sweep(d, c.plant(), ratio_grid(c), n_freq=a["freq_points"])
    tables = [tuning_sweep(c, p, v, simulate=simulate, executor=executor) for p, v in sweeps]
    return AnalysisStudy(d, sens, rob, tables, analyze_summary(c, d, sens, rob, tables))


def j_load_boundary(c: Config, d: GPCDesign) -> tuple[float, float]:
    """The stable J_load ratio interval of ``d`` (bisection within ``[min(ratio_min, 1),
    max(ratio_max, 1)]`` of ``[analysis]``); NaNs if the nominal loop is unstable."""
    a = c["analysis"]
    return stability_boundary(d, c.plant(), min(a["ratio_min"], 1.0), max(a["ratio_max"], 1.0))


def t_order_sensitivities(c: Config, orders: Sequence[int] = T_ORDERS
                          ) -> dict[int, SensitivityResult]:
    """Fig. 4: the design of ``c`` redone for T = (1 - τ z^-1)^n, n in ``orders`` (an explicit
    ``gpc.T`` is dropped), and its sensitivity functions over ``analysis.freq_points``."""
    out = {}
    for n in orders:
        cn = swept_config(c, "n", n)
        out[int(n)] = sensitivities(cn.design(warn_unstable=False).rst,
                                    n_freq=c["analysis"]["freq_points"])
    return out


def robustness_summary(c: Config, d: GPCDesign, rob: RobustnessResult) -> dict[str, Any]:
    """The ``robustness`` JSON object: the ratio grid plus the bisected boundary."""
    a = c["analysis"]
    lo, hi = min(a["ratio_min"], 1.0), max(a["ratio_max"], 1.0)
    plant = c.plant()
    rmin, rmax = j_load_boundary(c, d)
    s = rob.summary()
    nominal_ok = bool(np.isfinite(rmin))
    return {
        "ratios": s["values"],
        "max_pole_magnitude": s["max_pole_magnitude"],
        "stable": s["stable"],
        "min_stable_ratio": rmin,
        "max_stable_ratio": rmax,
        "min_boundary_found": nominal_ok and not is_stable_at(d, plant, "J_load", lo),
        "max_boundary_found": nominal_ok and not is_stable_at(d, plant, "J_load", hi),
        "search_range": [lo, hi],
        "critical_pole_magnitudes": s["critical_pole_magnitudes"],
        "resonant_damping": s["resonant_damping"],
        "small_gain_margin": s["small_gain_margin"],
    }


def parameter_summary(c: Config, d: GPCDesign) -> dict[str, Any]:
    """Stable ratio intervals of the other plant parameters and the largest stable dead time."""
    a = c["analysis"]
    plant = c.plant()
    out: dict[str, Any] = {"search_range": [a["param_ratio_min"], a["param_ratio_max"]]}
    for p in RATIO_PARAMS:
        if p == "J_load":
            continue
        lo, hi = stability_boundary(d, plant, a["param_ratio_min"], a["param_ratio_max"], p)
        out[p] = {"min_stable_ratio": lo, "max_stable_ratio": hi}
    out["dead_time"] = {"nominal": d.model.d,
                        "max_stable": max_stable_dead_time(d, plant, a["dead_time_max"]),
                        "searched_up_to": a["dead_time_max"]}
    return out


def analyze_summary(c: Config, d: GPCDesign, sens: SensitivityResult, rob: RobustnessResult,
                    tables: list[TuningTable]) -> dict[str, Any]:
    """The JSON object of ``gpcdrive analyze --json``."""
    poles = d.rst.poles()
    pd = resonant_pole_damping(poles, d.Ts, f_hint_hz=c.plant().resonance_hz)
    mag = float(np.max(np.abs(poles)))
    out: dict[str, Any] = {
        "nominal": {"max_pole_magnitude": mag, "stable": mag < 1.0,
                    "resonant_damping": pd.zeta, "resonant_f_hz": pd.f_d_hz,
                    "plant_resonance_hz": c.plant().resonance_hz,
                    "plant_resonance_damping": c.plant().resonance_damping},
        "sensitivity": sens.summary(),
        "robustness": robustness_summary(c, d, rob),
        "parameters": parameter_summary(c, d),
        "Np_min": n_p_min(c),
    }
    if tables:
        out["tuning"] = {t.param: t.as_dict() for t in tables}
    return out
