"""What an identification hands on: the identified configuration and a tune uncertainty set.

:func:`identified_config` is the configuration the experiment's data imply: ``[plant]``
(J_drive, J_load, c_T, d_T; k_T unchanged), ``control.dead_time`` (the estimated loop delay
rounded to whole samples), ``control.fs`` (the data's rate), the fitted current-loop lag
as ``sim.current_loop = "first_order"`` / ``sim.current_bandwidth_hz`` (if significant) and
the suggested uncertainty set
of :func:`tune_uncertainty` in ``[analysis]`` / ``[tune]`` — usable with ``--config`` by every
command (``design``, ``simulate``, ``analyze``, ``tune``).

The uncertainty set covers each parameter's 95 % interval, widened to at least
±``ident.tune_margin_pct`` around the estimate: the interval only measures the noise of this
record; the structural error of the model (a current-loop lag fitted as a delay, friction)
and the drift of the plant are not in it.
"""

from __future__ import annotations

import math
from typing import Any

from gpcdrive.config import Config
from gpcdrive.ident.fit import IdentResult

D_T_SCALE_RANGE = (0.25, 4.0)
"""d_T scales are clipped to this range (d_T is often poorly determined)."""
FS_RTOL = 1e-6
"""A data rate within this relative distance of ``control.fs`` keeps ``control.fs`` exactly."""
LAG_SIGNIFICANT = 0.1
"""A fitted current-loop lag above this many samples goes into ``identified.toml`` as
``sim.current_loop = "first_order"`` with ``sim.current_bandwidth_hz = 1/(2π lag)``."""


def _range(est: float, ci: tuple[float, float], margin: float) -> tuple[float, float]:
    lo = min(ci[0] / est, 1.0 - margin)
    hi = max(ci[1] / est, 1.0 + margin)
    return max(lo, 1e-3), hi


def dead_time_samples(result: IdentResult) -> int:
    """The estimated loop delay rounded to whole samples (the design model's d)."""
    return max(0, int(round(result.delay_s / result.Ts)))


def tune_uncertainty(result: IdentResult, margin_pct: float = 10.0) -> dict[str, Any]:
    """Suggested ``gpcdrive tune`` uncertainty set as ``{"section.key": value}`` overrides.

    Parameters
    ----------
    result : IdentResult
        The identification.
    margin_pct : float
        Smallest half-width (%) of every range around the estimate.

    Returns
    -------
    dict
        ``analysis.ratio_min`` / ``ratio_max`` (J_load), ``tune.c_T_scales``,
        ``tune.d_T_scales`` (low, 1, high) and ``tune.extra_dead_times`` (the 95 % upper
        delay plus the 95 % upper current-loop lag, in whole samples beyond the rounded
        delay: the tuner's plants have dead times only).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from gpcdrive.plant.two_mass import TwoMassParams
    >>> r = SimpleNamespace(plant=TwoMassParams(0.03, 0.1, 1700.0, 0.15, 1.71),
    ...                     ci95={"J_load": (0.099, 0.101), "c_T": (1600.0, 1800.0),
    ...                           "d_T": (0.1, 0.2), "delay_s": (0.0003, 0.00036)},
    ...                     delay_s=0.00033, Ts=1 / 3000)
    >>> s = tune_uncertainty(r, 10.0)
    >>> s["analysis.ratio_min"], s["analysis.ratio_max"], s["tune.extra_dead_times"]
    (0.9, 1.1, 1)
    """
    m = margin_pct / 100.0
    p, ci = result.plant, result.ci95
    jl = _range(p.J_load, ci["J_load"], m)
    ct = _range(p.c_T, ci["c_T"], m)
    dt = _range(p.d_T, ci["d_T"], m)
    dt = (max(dt[0], D_T_SCALE_RANGE[0]), min(dt[1], D_T_SCALE_RANGE[1]))
    d = dead_time_samples(result)
    lag_hi = ci.get("lag_s", (0.0, 0.0))[1]  # a lag of tau acts like tau of delay below 1/tau
    extra = max(0, math.ceil((ci["delay_s"][1] + lag_hi) / result.Ts - 1e-9) - d)
    return {"analysis.ratio_min": round(jl[0], 4), "analysis.ratio_max": round(jl[1], 4),
            "tune.c_T_scales": [round(ct[0], 4), 1.0, round(ct[1], 4)],
            "tune.d_T_scales": [round(dt[0], 4), 1.0, round(dt[1], 4)],
            "tune.extra_dead_times": int(extra)}


def identified_config(config: Config, result: IdentResult, fs_hz: float | None = None
                      ) -> Config:
    """``config`` with the identified plant, dead time, sampling rate and tune set.

    Parameters
    ----------
    config : Config
        The configuration the identification ran with.
    result : IdentResult
        The identification.
    fs_hz : float, optional
        Sampling rate of the data (default 1/result.Ts).

    Returns
    -------
    Config
        Validated; ``config.to_toml()`` is the ``identified.toml`` file.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from gpcdrive import config
    >>> from gpcdrive.plant.two_mass import TwoMassParams
    >>> r = SimpleNamespace(plant=TwoMassParams(0.04, 0.1, 2000.0, 0.2, 1.71),
    ...                     ci95={"J_load": (0.099, 0.101), "c_T": (1900.0, 2100.0),
    ...                           "d_T": (0.1, 0.3), "delay_s": (0.0003, 0.0004)},
    ...                     delay_s=0.00033, Ts=1 / 3000)
    >>> identified_config(config.load(), r)["plant"]["c_T"]
    2000.0
    """
    p = result.plant
    fs = fs_hz if fs_hz is not None else 1.0 / result.Ts
    if abs(fs / config["control"]["fs"] - 1) <= FS_RTOL:  # the CSV's rounding of t_s
        fs = config["control"]["fs"]
    ov: dict[str, Any] = {"plant.J_drive": p.J_drive, "plant.J_load": p.J_load,
                          "plant.c_T": p.c_T, "plant.d_T": p.d_T,
                          "control.dead_time": dead_time_samples(result), "control.fs": fs}
    lag = getattr(result, "lag_s", 0.0)
    if lag > LAG_SIGNIFICANT * result.Ts:  # simulate the identified current loop
        ov.update({"sim.current_loop": "first_order",
                   "sim.current_bandwidth_hz": 1.0 / (2 * math.pi * lag)})
    ov.update(tune_uncertainty(result, config["ident"]["tune_margin_pct"]))
    return config.with_overrides(ov)


def report(result: IdentResult, config: Config) -> dict[str, Any]:
    """The JSON object of ``gpcdrive identify --json``: :meth:`IdentResult.summary` plus
    ``dead_time_samples`` and ``tune_uncertainty``."""
    out = result.summary()
    out["dead_time_samples"] = dead_time_samples(result)
    out["tune_uncertainty"] = tune_uncertainty(result, config["ident"]["tune_margin_pct"])
    return out
