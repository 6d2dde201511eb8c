"""Figures of the analysis (paper Figs. 4 b-d, 6 a-c, 8-9): compute in ``gpcdrive.analysis``,
plot here. Every function returns a :class:`matplotlib.figure.Figure` (no pyplot state).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gpcdrive.analysis.robustness import RobustnessResult
from gpcdrive.analysis.sensitivity import SensitivityResult
from gpcdrive.report.png import figure_png  # noqa: F401 (re-exported)
from gpcdrive.report.timeplots import plot_comparison
from gpcdrive.studies.tuning import TuningTable

TITLES = {
    "S_un": "actuating-value noise $S_{un}$ (eq. 21)",
    "S_G": "multiplicative plant uncertainty $S_G$ (eq. 20)",
    "S_yn": "output noise $S_{yn}$ (eq. 22)",
    "S": "sensitivity $S$",
    "T_comp": "complementary sensitivity $T$",
    "CS": "control sensitivity $C/(1+GC)$",
}
UNITS = {"S_un": "dB (A per rad/s)", "CS": "dB (A per rad/s)"}


def plot_sensitivities(results: Mapping[str, SensitivityResult],
                       names: Sequence[str] = ("S_un", "S_G", "S_yn")) -> Figure:
    """Bode magnitude overlays, one panel per function (Fig. 4 b-d: ``{"n = 0": res, ...}``)."""
    fig = Figure(figsize=(8.0, 2.4 * len(names)))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names, strict=True):
        for label, r in results.items():
            ax.semilogx(r.f_hz, r.magnitude_db(name), label=label, lw=1.2)
        ax.set_title(TITLES.get(name, name), fontsize=9)
        ax.set_ylabel(UNITS.get(name, "dB"))
        ax.grid(True, which="both", lw=0.3)
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1].set_xlabel("frequency (Hz)")
    fig.tight_layout()
    return fig


def _arrows(ax: Any, branch: np.ndarray, color: Any, every: int = 1) -> None:
    ok = np.isfinite(branch)
    b = branch[ok]
    for k in range(0, b.size - 1, every):
        if abs(b[k + 1] - b[k]) > 0:
            ax.annotate("", xy=(b[k + 1].real, b[k + 1].imag), xytext=(b[k].real, b[k].imag),
                        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0.9,
                                    "mutation_scale": 9})


def _pair_columns(rob: RobustnessResult) -> dict[int, int]:
    """Column → index of the critical pair it belongs to (the member and its conjugate)."""
    out: dict[int, int] = {}
    mean = np.nanmean(rob.poles, axis=0)
    for k, c in enumerate(rob.critical):
        out[c] = k
        conj = int(np.argmin(np.abs(mean - np.conj(mean[c]))))
        out.setdefault(conj, k)
    return out


PAIR_COLORS = ("C3", "C0", "C2", "C4")
"""Colours of critical pairs 1, 2, ... in Figs. 6 a-c (other poles are grey)."""


def plot_pole_map(rob: RobustnessResult, zoom: tuple[float, float, float, float] | None = None
                  ) -> Figure:
    """Closed-loop poles (dots) and zeros of the reference-to-speed transfer (black circles)
    over the sweep (Fig. 6a). The critical pairs have their own colours (as in Fig. 6 b-c),
    the other poles are grey; arrows point to increasing parameter, a square marks the first
    value of the sweep and a triangle the last.

    Left: the unit circle; right: a zoom ``(re_min, re_max, im_min, im_max)`` (default: around
    the critical pole pairs) with the stability bound |z| = 1. The legend sits below the axes.
    """
    from matplotlib.lines import Line2D  # noqa: PLC0415  (matplotlib only in report/)

    fig = Figure(figsize=(10, 5.6))
    ax_full, ax_zoom = fig.subplots(1, 2)
    th = np.linspace(0, 2 * np.pi, 721)
    pair_of = _pair_columns(rob)
    for ax in (ax_full, ax_zoom):
        ax.plot(np.cos(th), np.sin(th), "k-", lw=0.6)
        for j in range(rob.poles.shape[1]):
            k = pair_of.get(j)
            col = PAIR_COLORS[k % len(PAIR_COLORS)] if k is not None else "0.6"
            br = rob.poles[:, j]
            ax.plot(br.real, br.imag, ".", color=col, ms=5 if k is not None else 3)
            _arrows(ax, br, col)
            ok = np.flatnonzero(np.isfinite(br))
            if ok.size:
                ax.plot(br[ok[0]].real, br[ok[0]].imag, "s", mfc="none", mec=col, ms=6)
                ax.plot(br[ok[-1]].real, br[ok[-1]].imag, "^", mfc="none", mec=col, ms=6)
        if rob.zeros is not None and rob.zeros.size:
            zz = rob.zeros.ravel()
            ax.plot(zz.real, zz.imag, "o", mfc="none", mec="k", ms=5, mew=0.7)
        ax.set_xlabel("real part")
        ax.set_ylabel("imaginary part")
        ax.grid(True, lw=0.3)
    ax_full.set_aspect("equal")
    ax_full.set_title("z-plane with the unit circle", fontsize=9)
    if zoom is None:
        cp = rob.poles[:, list(rob.critical)] if rob.critical else rob.poles
        cp = np.concatenate([cp.ravel(), np.conj(cp.ravel())])
        cp = cp[np.isfinite(cp)]
        re0, re1 = float(np.min(cp.real)), max(float(np.max(cp.real)), 1.0)
        im = float(np.max(np.abs(cp.imag)))
        pad_re, pad_im = 0.1 * (re1 - re0) + 1e-3, 0.15 * im + 1e-3
        zoom = (re0 - pad_re, re1 + pad_re, -im - pad_im, im + pad_im)
    ax_zoom.set_xlim(zoom[0], zoom[1])
    ax_zoom.set_ylim(zoom[2], zoom[3])
    ax_zoom.set_title("zoom on the critical pairs (black line: |z| = 1)", fontsize=9)
    v0, v1 = rob.values[0], rob.values[-1]
    handles = [Line2D([], [], ls="", marker=".", ms=8, color=PAIR_COLORS[k % len(PAIR_COLORS)],
                      label=f"critical pair {k + 1}") for k in range(len(rob.critical))]
    handles += [Line2D([], [], ls="", marker=".", ms=6, color="0.6", label="other poles"),
                Line2D([], [], ls="", marker="o", mfc="none", mec="k", label="zeros (T·B)"),
                Line2D([], [], ls="", marker="s", mfc="none", mec="k",
                       label=f"{rob.param} ratio {v0:g} (start)"),
                Line2D([], [], ls="", marker="^", mfc="none", mec="k",
                       label=f"{rob.param} ratio {v1:g} (end)"),
                Line2D([], [], color="k", marker=r"$\rightarrow$", ls="", ms=10,
                       label="arrow: increasing ratio")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def plot_critical_magnitudes(rob: RobustnessResult) -> Figure:
    """``|z|`` of the critical pole pairs vs the swept ratio, one panel each (Fig. 6 b-c).

    The branches are tracked by continuity (:func:`gpcdrive.analysis.robustness.parameter_sweep`),
    so the curves do not depend on the grid; colours as in :func:`plot_pole_map`; the dotted
    vertical line is the nominal plant, the dashed red line the stability bound |z| = 1.
    """
    mags = rob.critical_magnitudes
    n = max(mags.shape[1], 1)
    fig = Figure(figsize=(4.2 * n, 3.4))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for k in range(mags.shape[1]):
        ax = axes[k]
        ax.plot(rob.values, mags[:, k], "o-", ms=3, color=PAIR_COLORS[k % len(PAIR_COLORS)],
                label=f"critical pair {k + 1}")
        ax.axvline(1.0, color="0.4", lw=0.7, ls=":", label="nominal plant")
        if np.nanmax(mags[:, k]) > 0.995:
            ax.axhline(1.0, color="r", lw=0.8, ls="--", label="stability bound |z| = 1")
        ax.set_xlabel(f"{rob.param} real / nominal")
        ax.set_ylabel("|z|")
        ax.set_title(f"critical pair {k + 1}", fontsize=9)
        ax.grid(True, lw=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2,
                  frameon=False)
    fig.tight_layout()
    return fig


def plot_tuning_table(table: TuningTable, columns: Sequence[str] | None = None) -> Figure:
    """Columns of a tuning sweep vs the swept parameter (one panel per column)."""
    cols = list(columns) if columns is not None else [
        c for c in ("max_pole_magnitude", "resonant_zeta", "overshoot_pct", "settling_time_s",
                    "peak_shaft_torque_Nm", "peak_current_A") if c in table.columns]
    fig = Figure(figsize=(4.0 * min(len(cols), 3), 3.0 * ((len(cols) + 2) // 3)))
    axes = fig.subplots((len(cols) + 2) // 3, min(len(cols), 3), squeeze=False).ravel()
    x = np.asarray(table.values)
    log = bool(np.all(x > 0) and x.max() / x.min() > 20)
    for ax, c in zip(axes, cols, strict=False):
        ax.plot(x, table.column(c), "o-", ms=4)
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(table.param)
        ax.set_title(c, fontsize=9)
        ax.grid(True, which="both", lw=0.3)
        if not log:
            ax.ticklabel_format(axis="y", useOffset=False)
    for ax in axes[len(cols):]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def plot_step_responses(runs: Mapping[str, Any], t_window: tuple[float, float] | None = None
                        ) -> Figure:
    """Motor speed, q-current reference and shaft torque of several runs overlaid (Figs. 8-9:
    ``{"δ = 0.4": result, ...}`` of :class:`~gpcdrive.sim.result.SimulationResult`); the
    figure is :func:`gpcdrive.report.timeplots.plot_comparison`."""
    return plot_comparison(runs, t_window)
