"""Tuning studies (paper Sec. III, Figs. 8-9, Table II): sweeps of δ, λ, N_p, N_u, τ and n.

Each sweep redesigns the GPC for every value of one tuning parameter (everything else from the
configuration) and tabulates

* pure analysis (fast, no simulation): nominal stability, the largest closed-loop pole
  magnitude, damping ratio ζ and frequency of the resonant closed-loop pole pair, the peak of
  the sensitivity S, and the stable J_load-ratio interval within ``[analysis.ratio_min,
  analysis.ratio_max]``;
* with ``simulate=True``: the step metrics of a closed-loop time simulation of the configured
  scenario (overshoot, settling time, peak shaft torque, peak current of the first step), from
  :meth:`gpcdrive.config.Config.simulate` and :func:`gpcdrive.analysis.metrics.run_metrics`.

Also: N_p,min of eq. (16) and the per-step computation time of both runtime forms vs N_p
(Table II), measured with ``time.perf_counter`` over many ``.step()`` calls.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpcdrive.analysis.metrics import run_metrics
from gpcdrive.analysis.robustness import resonant_pole_damping, stability_boundary
from gpcdrive.analysis.sensitivity import sensitivities
from gpcdrive.config import SCHEMA, Config
from gpcdrive.control.rst import RSTController, TimeDomainGPC
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.errors import ParameterError
from gpcdrive.fileio import csv_cell, unit_header
from gpcdrive.sim.result import SimulationResult

SWEEP_KEYS: dict[str, str] = {
    "delta": "gpc.delta",
    "lam": "gpc.lam",
    "Np": "gpc.Np",
    "Nu": "gpc.Nu",
    "tau": "gpc.tau",
    "n": "gpc.T_order",
}
"""Sweepable tuning parameters and the configuration key each one sets."""

ANALYSIS_COLUMNS = ("stable", "max_pole_magnitude", "resonant_zeta", "resonant_f_hz",
                    "reference_gain", "S_peak_db", "min_stable_ratio", "max_stable_ratio")
SIM_COLUMNS = ("overshoot_pct", "settling_time_s", "peak_shaft_torque_Nm", "peak_current_A",
               "sim_stable")

CSV_UNITS: dict[str, str] = {
    "stable": "-", "max_pole_magnitude": "-", "resonant_zeta": "-", "reference_gain": "-",
    "min_stable_ratio": "-", "max_stable_ratio": "-", "sim_stable": "-"}
"""Units of the tuning CSV columns whose names do not state one (J_load ratios, pole
magnitudes, ζ, gains: dimensionless); the swept parameter's unit is its configuration key's
(``delta [(scaled y)^-2]``, ``Np [samples]``, ``[-]`` where none); header ``name [unit]`` as
in ``sim.csv``."""


@dataclass(frozen=True)
class TuningTable:
    """One sweep: ``rows[i]`` holds the columns for ``values[i]`` (None where undefined)."""

    param: str
    values: list[float]
    columns: tuple[str, ...]
    rows: list[dict[str, Any]] = field(repr=False)

    def column(self, name: str) -> np.ndarray:
        """One column as a float array (None -> nan, bool -> 0/1)."""
        if name not in self.columns:
            raise ParameterError("column", name, "one of " + ", ".join(self.columns))
        return np.array([math.nan if r[name] is None else float(r[name]) for r in self.rows])

    def as_dict(self) -> dict[str, Any]:
        """``{"param", "values", <column>: [...]}`` for JSON."""
        out: dict[str, Any] = {"param": self.param, "values": list(self.values)}
        for c in self.columns:
            out[c] = [r[c] for r in self.rows]
        return out

    def to_csv(self) -> str:
        """CSV text with a header row (parameter value first)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        sec, _, key = SWEEP_KEYS.get(self.param, "").partition(".")
        f = SCHEMA.get(sec, {}).get(key)
        units = {**CSV_UNITS, self.param: (f.unit if f is not None else "") or "-"}
        w.writerow([unit_header(c, units) for c in (self.param, *self.columns)])
        for v, r in zip(self.values, self.rows, strict=True):
            w.writerow([csv_cell(v), *(csv_cell(r[c]) for c in self.columns)])
        return buf.getvalue()

    def to_markdown(self) -> str:
        """A Markdown table."""
        def fmt(x: Any) -> str:
            if x is None:
                return "–"
            if isinstance(x, bool):
                return "yes" if x else "NO"
            if isinstance(x, float):
                return f"{x:.6g}"
            return str(x)

        head = [self.param, *self.columns]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for v, r in zip(self.values, self.rows, strict=True):
            lines.append("| " + " | ".join([fmt(v)] + [fmt(r[c]) for c in self.columns]) + " |")
        return "\n".join(lines)


def swept_config(config: Config, param: str, value: float) -> Config:
    """``config`` with the tuning parameter ``param`` (a key of :data:`SWEEP_KEYS`) = value."""
    if param not in SWEEP_KEYS:
        raise ParameterError("param", param, "one of " + ", ".join(SWEEP_KEYS))
    key = SWEEP_KEYS[param]
    if param in ("Np", "Nu", "n") and not float(value).is_integer():  # never truncate
        raise ParameterError(key, value, f"an integer (the {param} sweep takes whole numbers)")
    v: Any = int(value) if param in ("Np", "Nu", "n") else float(value)
    changes: dict[str, Any] = {key: v}
    if param in ("tau", "n"):
        changes["gpc.T"] = None  # an explicit T would override tau and T_order
    return config.with_overrides(changes)


def design_analysis(config: Config, design: GPCDesign, robustness: bool = True
                    ) -> dict[str, Any]:
    """The pure-analysis columns (:data:`ANALYSIS_COLUMNS`) of one design."""
    rst = design.rst
    poles = rst.poles()
    mag = float(np.max(np.abs(poles)))
    plant = config.plant()
    pd = resonant_pole_damping(poles, design.Ts, f_hint_hz=plant.resonance_hz)
    sens = sensitivities(rst, n_freq=config["analysis"]["freq_points"])
    row: dict[str, Any] = {
        "stable": mag < 1.0,
        "max_pole_magnitude": mag,
        "resonant_zeta": pd.zeta,
        "resonant_f_hz": pd.f_d_hz,
        "reference_gain": design.reference_gain,
        "S_peak_db": sens.peak("S")[0] if mag < 1.0 else None,
        "min_stable_ratio": None,
        "max_stable_ratio": None,
    }
    if robustness and mag < 1.0:
        a = config["analysis"]
        lo, hi = min(a["ratio_min"], 1.0), max(a["ratio_max"], 1.0)
        row["min_stable_ratio"], row["max_stable_ratio"] = stability_boundary(
            design, plant, lo, hi)
    return row


def simulation_metrics(config: Config, design: GPCDesign) -> dict[str, Any]:
    """The simulation columns (:data:`SIM_COLUMNS`): first step of the configured scenario."""
    m = run_metrics(config.simulate(design))
    return {
        "overshoot_pct": m["overshoot_pct"],
        "settling_time_s": m["settling_time_s"],
        "peak_shaft_torque_Nm": m["run_peak_shaft_torque_Nm"],
        "peak_current_A": m["run_peak_current_A"],
        "sim_stable": m["stable"],
    }


def tuning_row(config_data: dict[str, Any], param: str, value: float, simulate: bool,
               robustness: bool) -> dict[str, Any]:
    """One row of :func:`tuning_sweep` (a pure task: a validated config dict in, a row out)."""
    c = swept_config(Config(config_data), param, value)
    d = c.design(warn_unstable=False)
    row = design_analysis(c, d, robustness=robustness)
    if simulate:
        row.update(simulation_metrics(c, d))
    return row


def tuning_sweep(config: Config, param: str, values: Sequence[float], *,
                 simulate: bool = False, robustness: bool = True,
                 executor: Any = None) -> TuningTable:
    """Redesign for every value of ``param`` (``delta``, ``lam``, ``Np``, ``Nu``, ``tau``,
    ``n``) and tabulate analysis (and, with ``simulate``, step-response) columns; with an
    ``executor`` (:func:`gpcdrive.exec.make_executor`: local pool or Dask) one task per
    value, the same rows in the same order."""
    vals = list(values)
    if not vals:
        raise ParameterError("values", vals, "at least one value")
    cols = ANALYSIS_COLUMNS + (SIM_COLUMNS if simulate else ())
    if executor is None:
        rows = [tuning_row(config.data, param, v, simulate, robustness) for v in vals]
    else:
        futs = [executor.submit(tuning_row, config.data, param, v, simulate, robustness)
                for v in vals]
        rows = [f.result() for f in futs]
    return TuningTable(param=param, values=[float(v) for v in vals], columns=cols, rows=rows)


def tuning_responses(config: Config, param: str, values: Sequence[float]
                     ) -> dict[float, SimulationResult]:
    """Closed-loop simulations of the configured scenario for every value (Figs. 8-9)."""
    out = {}
    for v in values:
        c = swept_config(config, param, v)
        out[float(v)] = c.simulate(c.design(warn_unstable=False))
    return out


def n_p_min(config: Config) -> dict[str, Any]:
    """N_p,min of eq. (16) with the time constants of eq. (15) (rated data of ``[plant]``)."""
    p = config.plant()
    n, m = config["plant"]["speed_rated_rad_s"], config["plant"]["torque_rated_Nm"]
    tc = p.time_constants(n, m)
    return {"Np_min": p.n_p_min(config.Ts, n, m), "time_constants_s": tc, "Ts": config.Ts}


def _time_steps(ctl: RSTController | TimeDomainGPC, y: np.ndarray, w: float,
                repeat: int) -> float:
    """Best-of-``repeat`` mean time (s) of one ``ctl.step`` over the sequence ``y``."""
    best = math.inf
    step = ctl.step
    for _ in range(repeat):
        ctl.reset(float(y[0]), 0.0)
        t0 = time.perf_counter()
        for yi in y:
            step(yi, w)
        best = min(best, (time.perf_counter() - t0) / y.size)
    return best


def computation_time_table(config: Config, Np_values: Sequence[int], n_steps: int = 3000,
                           repeat: int = 3) -> list[dict[str, Any]]:
    """Per-step computation time of both runtime forms vs N_p (paper Table II).

    For each N_p: design, then time ``n_steps`` calls of ``.step(y, w)`` of
    :class:`RSTController` (exact RST form, cost independent of N_p) and of
    :class:`TimeDomainGPC` (the literal law, free response over the horizon each period),
    side by side in one run; the measurement is a 40 rad/s speed with a small ripple and the
    reference is its mean, so the output stays inside the limit. (Under a long saturation the
    literal law's T-filtered Δu history decays geometrically into subnormal floats and each
    step becomes 10-20x slower on x86; the RST form's Δu history is a shift register and
    holds exact zeros.) Times include the Python call into the numba kernel. Returns rows with
    ``Np``, ``t_rst_us``, ``t_time_domain_us``, ``ratio`` and ``time_domain_fraction_of_Ts``.
    """
    if isinstance(n_steps, bool) or int(n_steps) < 1:
        raise ParameterError("n_steps", n_steps, "an integer >= 1")
    w0 = float(config["sim"]["w0"])
    i_max = float(config["control"]["i_max"])
    k = np.arange(int(n_steps))
    y = w0 + 0.01 * np.sin(2 * np.pi * k / 97.0)
    rows = []
    for Np in Np_values:
        c = swept_config(config, "Np", Np)
        d = c.design(warn_unstable=False)
        rst_ctl = RSTController(d, u_max=i_max, y0=w0)
        td_ctl = TimeDomainGPC(d, u_max=i_max, y0=w0)
        _time_steps(rst_ctl, y[:10], w0, 1)  # compile / warm up
        _time_steps(td_ctl, y[:10], w0, 1)
        t_rst = _time_steps(rst_ctl, y, w0, repeat)
        t_td = _time_steps(td_ctl, y, w0, repeat)
        rows.append({
            "Np": int(Np), "t_rst_us": t_rst * 1e6, "t_time_domain_us": t_td * 1e6,
            "ratio": t_td / t_rst, "time_domain_fraction_of_Ts": t_td / c.Ts,
        })
    return rows
