"""Figures of the identification: excitation spectrum, Bode plot measured vs fitted with the
coherence, validation in the time domain, the experiment's signals.

Compute in :mod:`gpcdrive.ident`, plot here; every function takes plain arrays and returns a
:class:`matplotlib.figure.Figure` (``figure_png`` gives PNG bytes).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from gpcdrive.report.png import figure_png

__all__ = ["figure_png", "plot_bode_fit", "plot_excitation_spectrum", "plot_experiment",
           "plot_validation"]


def plot_excitation_spectrum(r_period: np.ndarray, fs: float, lines: np.ndarray,
                             title: str = "") -> Figure:
    """Amplitude spectrum (A) of one period of r: each DFT line, excited lines marked;
    (b) one period in time."""
    n = r_period.size
    A = 2 * np.abs(np.fft.rfft(r_period)) / n
    f = np.fft.rfftfreq(n, 1 / fs)
    fig = Figure(figsize=(7.0, 5.2))
    ax1, ax2 = fig.subplots(2, 1)
    floor = max(A.max() * 1e-6, 1e-12)
    ax1.semilogx(f[1:], 20 * np.log10(np.maximum(A[1:], floor)), lw=0.6, color="0.6",
                 label="all lines")
    ax1.semilogx(f[lines], 20 * np.log10(np.maximum(A[lines], floor)), ".", ms=2.5,
                 label="excited band")
    ax1.set_xlabel("f (Hz)")
    ax1.set_ylabel("|R| (dB re 1 A)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(loc="lower left", fontsize=8)
    ax1.set_title(title or "excitation spectrum (one period)")
    t = np.arange(n) / fs
    ax2.plot(t, r_period, lw=0.6)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("r (A)")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def plot_bode_fit(f_hz: np.ndarray, G_meas: np.ndarray, coherence: np.ndarray,
                  used: np.ndarray, f_dense: np.ndarray, G_fit: np.ndarray,
                  resonance_hz: float, antiresonance_hz: float,
                  G_naive: np.ndarray | None = None, title: str = "") -> Figure:
    """Magnitude, phase and coherence of the measured response (points used by the fit in
    colour) and the fitted model (line); resonance and antiresonance marked."""
    fig = Figure(figsize=(7.0, 7.5))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ph_m = np.degrees(np.unwrap(np.angle(G_meas)))
    ph_f = np.degrees(np.unwrap(np.angle(G_fit)))
    ax1.loglog(f_hz[~used], np.abs(G_meas[~used]), ".", ms=2, color="0.7",
               label="measured (not fitted)")
    ax1.loglog(f_hz[used], np.abs(G_meas[used]), ".", ms=2.5, label="measured S_rw/S_ri")
    if G_naive is not None:
        ax1.loglog(f_hz, np.abs(G_naive), lw=0.5, color="tab:red", alpha=0.6,
                   label="naive S_iw/S_ii")
    ax1.loglog(f_dense, np.abs(G_fit), "k", lw=1, label="fitted model")
    ax1.set_ylabel("|G| ((rad/s)/A)")
    ax2.semilogx(f_hz, ph_m, ".", ms=2.5)
    ax2.semilogx(f_dense, ph_f, "k", lw=1)
    ax2.set_ylabel("phase (deg)")
    ax3.semilogx(f_hz, coherence, ".", ms=2.5)
    ax3.set_ylabel("coherence r→w_M")
    ax3.set_ylim(0, 1.05)
    ax3.set_xlabel("f (Hz)")
    for ax in (ax1, ax2, ax3):
        for f0, style in ((resonance_hz, "--"), (antiresonance_hz, ":")):
            ax.axvline(f0, color="tab:green", ls=style, lw=0.8)
        ax.grid(True, which="both", alpha=0.3)
    ax1.legend(loc="lower left", fontsize=8)
    ax1.set_title(title or f"resonance {resonance_hz:.4g} Hz (--), antiresonance "
                  f"{antiresonance_hz:.4g} Hz (:)")
    fig.tight_layout()
    return fig


def plot_validation(t_s: np.ndarray, w_meas: np.ndarray, w_model: np.ndarray,
                    nrmse: float) -> Figure:
    """Measured vs simulated motor speed on the validation segment (linear trends removed)."""
    fig = Figure(figsize=(7.0, 3.2))
    ax = fig.subplots()
    ax.plot(t_s, w_meas, lw=0.6, label="measured w_M")
    ax.plot(t_s, w_model, lw=0.6, label="fitted model")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("w_M - trend (rad/s)")
    ax.set_title(f"validation segment: NRMSE {nrmse:.3f}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_experiment(t_s: np.ndarray, r_A: np.ndarray, i_sq_ref_A: np.ndarray,
                    w_M_rad_s: np.ndarray, w_L_rad_s: np.ndarray | None = None,
                    i_limit_A: float | None = None) -> Figure:
    """The experiment's signals: r and i_sq* (with the limit), motor (and load) speed."""
    fig = Figure(figsize=(7.0, 5.0))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t_s, i_sq_ref_A, lw=0.4, label="i_sq*")
    ax1.plot(t_s, r_A, lw=0.4, alpha=0.7, label="r")
    if i_limit_A is not None:
        for s in (1, -1):
            ax1.axhline(s * i_limit_A, color="tab:red", lw=0.8, ls="--")
    ax1.set_ylabel("current (A)")
    ax1.legend(fontsize=8, loc="upper right")
    ax2.plot(t_s, w_M_rad_s, lw=0.4, label="w_M (measured)")
    if w_L_rad_s is not None:
        ax2.plot(t_s, w_L_rad_s, lw=0.4, alpha=0.7, label="w_L")
    ax2.set_ylabel("speed (rad/s)")
    ax2.set_xlabel("t (s)")
    ax2.legend(fontsize=8, loc="upper right")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig
