"""What the app's API computes: the CLI's JSON objects and the page's combined views.

Library calls only (the app is a client of the library like the CLI): the design summary of
``gpcdrive design --json`` (:func:`gpcdrive.studies.summary.design_summary`), the metrics of
``gpcdrive simulate --json`` (``Config.simulate().metrics()``), the J_load pole sweep
(:func:`gpcdrive.analysis.robustness.load_ratio_sweep`), the sensitivity functions
(:func:`gpcdrive.analysis.sensitivity.sensitivities`) and the C generator.
"""

from __future__ import annotations

import base64
import functools
import time
from typing import Any

import numpy as np

from gpcdrive import config as cfg
from gpcdrive.analysis.robustness import resonant_pole_damping, varied_plant
from gpcdrive.analysis.sensitivity import PAPER_NAMES, sensitivities
from gpcdrive.codegen.c import generate_c
from gpcdrive.codegen.from_config import codegen_args
from gpcdrive.config import Config
from gpcdrive.plant.discrete import DiscreteModel, discretize
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.studies.summary import design_summary

BODE_POINTS = 400
"""Frequency points of the page's Bode plot (log grid up to Nyquist)."""



def design_json(c: Config) -> dict[str, Any]:
    """The object ``gpcdrive design --json`` prints for configuration ``c``.

    Examples
    --------
    >>> from gpcdrive import config
    >>> design_json(config.load())["stable"]
    True
    """
    return design_summary(c, c.design())


def simulate_json(c: Config) -> dict[str, Any]:
    """The object ``gpcdrive simulate --json`` prints for ``c`` (no ``--out``: no files).

    Examples
    --------
    >>> from gpcdrive import config
    >>> simulate_json(config.load())["files"]
    []
    """
    return {**c.simulate().metrics(), "files": []}


def _series(a: np.ndarray) -> str:
    """A signal for the page: float32 little-endian, base64 (non-finite values stay NaN/inf;
    the page breaks its lines there). Cheaper than JSON lists by two orders of magnitude."""
    return base64.b64encode(np.asarray(a, dtype="<f4").tobytes()).decode("ascii")


def _step_view(r: Any) -> dict[str, Any]:
    out: dict[str, Any] = {name: _series(getattr(r, name))
                           for name in ("w_ref", "w_drive", "w_load", "M_shaft", "i_sq_ref")}
    out.update(t0=float(r.t[0]), Ts=float(r.Ts), n=int(r.n))  # t_k = t0 + k Ts
    return out


def _pairs(z: np.ndarray) -> list[list[float]]:
    z = np.asarray(z, dtype=complex).ravel()
    z = z[np.isfinite(z)]
    return np.column_stack([z.real, z.imag]).tolist()


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


@functools.lru_cache(maxsize=256)
def _real_model(plant: TwoMassParams, Ts: float, d: int, ratio: float) -> DiscreteModel:
    """The real plant's model with ``J_load`` times ``ratio`` (= ``varied_model`` of the
    robustness module; cached: while only the controller changes, the plants stay)."""
    return discretize(varied_plant(plant, "J_load", ratio), Ts, d)


def pole_band(c: Config, d: Any) -> dict[str, Any]:
    """Closed-loop poles of the fixed design ``d`` for the real J_load over the analysis set
    (``analysis.ratio_min .. ratio_max``, ``ratio_points``) and for ``sim.J_load_ratio``,
    with the worst pole magnitude and resonant damping ratio over the set.

    Examples
    --------
    >>> c = cfg.load()
    >>> band = pole_band(c, c.design())
    >>> len(band["band"]) == c["analysis"]["ratio_points"]
    True
    """
    a = c["analysis"]
    plant = c.plant()
    ratios = np.linspace(a["ratio_min"], a["ratio_max"], a["ratio_points"])
    m = d.rst.model
    sets = [d.rst.poles(_real_model(plant, m.Ts, m.d, float(r))) for r in ratios]
    mags = np.array([np.max(np.abs(p)) for p in sets])
    zeta = np.array([resonant_pole_damping(p, d.Ts, varied_plant(plant, "J_load", r)
                                           .resonance_hz).zeta
                     for p, r in zip(sets, ratios, strict=True)])
    r_sim = c["sim"]["J_load_ratio"]
    return {
        "ratios": ratios.tolist(), "band": [_pairs(p) for p in sets],
        "max_pole_magnitude_over_set": _finite_or_none(np.max(mags)),
        "stable_over_set": bool(np.all(mags < 1.0)),
        "min_damping_over_set": _finite_or_none(np.min(zeta)),
        "sim_ratio": r_sim,
        "sim": _pairs(d.rst.poles(_real_model(plant, m.Ts, m.d, float(r_sim)))),
    }


def views(c: Config, pi_overlay: bool = False) -> dict[str, Any]:
    """Everything the page shows for configuration ``c``, in one object.

    Parameters
    ----------
    c : Config
    pi_overlay : bool
        Also simulate the PI baseline (``sim.controller = "pi"``) on the same scenario.

    Returns
    -------
    dict
        ``design`` (= :func:`design_json`), ``figures`` (max |z| nominal and over the J_load
        set, worst resonant damping ζ over the set, overshoot, settling time, peak shaft
        torque, stable verdict), ``step`` (time series, ``i_max``; ``pi``: the PI run or
        None), ``poles`` (nominal, simulated ratio, the band over the J_load set),
        ``bode`` (``f_hz`` and ``|S_G|, |S_un|, |S_yn|`` in dB), ``server_ms``.

    Examples
    --------
    >>> from gpcdrive import config
    >>> v = views(config.load())
    >>> v["figures"]["max_pole_magnitude"] == v["design"]["max_pole_magnitude"]
    True
    """
    t0 = time.perf_counter()
    d = c.design()
    summary = design_summary(c, d)
    gpc_cfg = c.with_overrides({"sim.controller": "gpc"}) if c["sim"]["controller"] != "gpc" \
        else c
    run = gpc_cfg.simulate(d)
    m = run.metrics()
    step = _step_view(run)
    step["i_max"] = c["control"]["i_max"]
    step["pi"] = None
    pi_m = None
    if pi_overlay:
        pi_run = c.with_overrides({"sim.controller": "pi"}).simulate()
        pi_m = pi_run.metrics()
        step["pi"] = _step_view(pi_run)
    band = pole_band(c, d)
    sens = sensitivities(d.rst, n_freq=BODE_POINTS)
    bode: dict[str, Any] = {"f_hz": _series(sens.f_hz)}
    for name in PAPER_NAMES:
        db = sens.magnitude_db(name)
        bode[name] = _series(db)
        k = int(np.nanargmax(db))  # grid peak (the analyze command refines it)
        bode[f"{name}_peak"] = {"db": _finite_or_none(db[k]), "hz": float(sens.f_hz[k])}
    figures = {
        "max_pole_magnitude": summary["max_pole_magnitude"],
        "stable": summary["stable"],
        "max_pole_magnitude_over_set": band["max_pole_magnitude_over_set"],
        "stable_over_set": band["stable_over_set"],
        "min_damping_over_set": band["min_damping_over_set"],
        "ratio_min": band["ratios"][0], "ratio_max": band["ratios"][-1],
        "overshoot_pct": m["overshoot_pct"],
        "settling_time_s": m["settling_time_s"],
        "peak_shaft_torque_Nm": m["run_peak_shaft_torque_Nm"],
        "peak_current_A": m["run_peak_current_A"],
        "run_stable": m["stable"],
        "t_end_s": c["sim"]["t_end"],
        "pi": None if pi_m is None else {
            "overshoot_pct": pi_m["overshoot_pct"], "settling_time_s": pi_m["settling_time_s"],
            "peak_shaft_torque_Nm": pi_m["run_peak_shaft_torque_Nm"]},
    }
    return {
        "design": summary,
        "figures": figures,
        "step": step,
        "poles": {"nominal": summary["closed_loop_poles"], **band},
        "bode": bode,
        "server_ms": (time.perf_counter() - t0) * 1e3,
    }


def c_code(c: Config) -> dict[str, str]:
    """Generated C files ``{file name: text}`` of the design of ``c`` (double precision),
    as ``gpcdrive codegen --out DIR`` writes them.

    Examples
    --------
    >>> from gpcdrive import config
    >>> sorted(c_code(config.load()))
    ['gpc.c', 'gpc.h']
    """
    return dict(generate_c(**codegen_args(c)).files())


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels the views use: one GPC and one PI run
    of the default preset. Returns the time taken (s)."""
    t0 = time.perf_counter()
    c = cfg.load()
    views(c, pi_overlay=True)
    return time.perf_counter() - t0
