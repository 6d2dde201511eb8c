"""Figures of a Monte-Carlo study: histograms and the failure map (compute first, plot here)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gpcdrive.studies.montecarlo import HIST_BINS, MAP_BINS, PARAMS

LABELS = {"J_load_ratio": "J_load ratio", "c_T_ratio": "c_T ratio", "d_T_ratio": "d_T ratio",
          "backlash_deg": "backlash (deg)", "friction_coulomb_Nm": "Coulomb friction (Nm)",
          "friction_viscous_Nms": "viscous friction (Nm s/rad)",
          "noise_std_rad_s": "speed noise std (rad/s)",
          "extra_dead_time": "extra dead time (samples)",
          "max_pole_magnitude": "max |z| of the linear loop",
          "overshoot_pct": "worst overshoot (%)", "settling_time_s": "worst settling time (s)",
          "peak_shaft_torque_Nm": "peak shaft torque (Nm)", "peak_current_A": "peak i_sq* (A)"}


def _edges(key: str, rng: Any, n: int = MAP_BINS) -> np.ndarray:
    """Bin edges over a parameter's range; one bin per value for the integer dead time."""
    lo, hi = float(rng[0]), float(rng[1])
    if key == "extra_dead_time":
        return np.arange(lo - 0.5, hi + 1.0)
    return np.linspace(lo, hi if hi > lo else lo + 1.0, n + 1)


def plot_histograms(a: Mapping[str, np.ndarray], title: str = "") -> Figure:
    """Histograms of every drawn parameter and of the main figures, passing and failing
    scenarios stacked (``a``: :meth:`MonteCarloSummary.arrays`)."""
    keys = [*PARAMS, "max_pole_magnitude", "overshoot_pct", "settling_time_s",
            "peak_shaft_torque_Nm"]
    fig = Figure(figsize=(13, 8.5))
    axes = fig.subplots(3, 4).ravel()
    fail = a["fail"]
    for ax, k in zip(axes, keys, strict=True):
        v = a[k]
        ok = np.isfinite(v)
        if not np.any(ok):
            ax.text(0.5, 0.5, "no finite values", ha="center", transform=ax.transAxes)
        else:
            lo, hi = float(np.min(v[ok])), float(np.max(v[ok]))
            bins = _edges(k, (lo, hi), HIST_BINS)
            ax.hist([v[ok & ~fail], v[ok & fail]], bins=bins, stacked=True,
                    color=["tab:blue", "tab:red"], label=["meets spec", "fails"])
        ax.set_xlabel(LABELS.get(k, k))
        ax.set_ylabel("scenarios")
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title or "Monte-Carlo: parameters and figures (red: fails the spec or "
                 "unstable)")
    fig.tight_layout()
    return fig


def plot_failure_map(a: Mapping[str, np.ndarray], px: str, py: str,
                     ranges: Mapping[str, Any], target: str = "any_failure") -> Figure:
    """Probability of the failure kind ``target`` (``any_failure`` or one of
    :data:`~gpcdrive.studies.montecarlo.VIOLATIONS`) over two parameters (``MAP_BINS`` ×
    bins), failing scenarios as black dots."""
    fig = Figure(figsize=(7, 5.5))
    ax = fig.subplots()
    x, y = a[px], a[py]
    fail = a["fail"] if target == "any_failure" else a[f"fail_{target}"]
    ex, ey = _edges(px, ranges[px]), _edges(py, ranges[py])
    tot, _, _ = np.histogram2d(x, y, bins=[ex, ey])
    bad, _, _ = np.histogram2d(x[fail], y[fail], bins=[ex, ey])
    with np.errstate(invalid="ignore", divide="ignore"):
        prob = np.where(tot > 0, bad / tot, np.nan)
    im = ax.pcolormesh(ex, ey, prob.T, cmap="RdYlGn_r", vmin=0.0, vmax=1.0, shading="flat")
    what = "any failure" if target == "any_failure" else target.replace("_", " ")
    fig.colorbar(im, ax=ax, label=f"probability of {what} in the cell")
    if np.any(fail) and np.sum(fail) <= 5000:
        ax.plot(x[fail], y[fail], ".", ms=2, color="black", label="failing scenario")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(LABELS.get(px, px))
    ax.set_ylabel(LABELS.get(py, py))
    if px == "extra_dead_time":
        ax.set_xticks(np.arange(ex[0] + 0.5, ex[-1]))
    if py == "extra_dead_time":
        ax.set_yticks(np.arange(ey[0] + 0.5, ey[-1]))
    ax.set_title(f"Failure map ({what}) over the two most influential parameters")
    return fig
