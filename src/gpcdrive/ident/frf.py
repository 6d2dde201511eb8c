"""Closed-loop-safe frequency response i_sq* → w_M with the excitation r as instrument.

Under feedback the current reference i = S r - S C n carries the speed noise n back through
the controller C, so the textbook estimate ``S_iw / S_ii`` is biased towards -1/C where the
noise dominates. r is independent of n; the cross-spectra with r remove it::

    G(f) = S_rw(f) / S_ri(f)                       (indirect / instrumental-variable estimate)
    γ²_rw(f) = |S_rw|² / (S_rr S_ww)               (coherence r → w_M)

Two averaging schemes:

* **periodic** (r repeats exactly with period P samples, at least 3 periods): the first period is
  discarded (transient), DFTs of whole periods (rectangular window, no leakage at the excited
  bins), spectra averaged over the periods;
* **Welch** otherwise: Hann-windowed segments of ``nperseg`` samples, 50 % overlap
  (:func:`scipy.signal.csd`).

Only bins where r carries power are returned (``S_rr > 1e-6 max S_rr``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import csd, welch

from gpcdrive.ident.dataio import DataError

PERIOD_RTOL = 1e-6
"""r counts as periodic with P if max|r(k+P) - r(k)| <= PERIOD_RTOL max|r|."""
EXCITED_REL = 1e-6
"""A bin is excited if S_rr >= EXCITED_REL max S_rr."""


@dataclass(frozen=True)
class FRFEstimate:
    """Frequency response estimate at the excited bins.

    Parameters
    ----------
    f_hz : ndarray
        Frequencies (Hz).
    G : ndarray
        S_rw / S_ri ((rad/s)/A).
    coherence : ndarray
        γ²_rw, coherence between r and w_M.
    coherence_ri : ndarray
        γ²_ri, coherence between r and i_sq*.
    G_naive : ndarray
        S_iw / S_ii, the open-loop estimate (biased under feedback; for comparison).
    n_avg : int
        Averages (periods, or Welch segments).
    method : str
        ``"periodic"`` or ``"welch"``.
    resolution_hz : float
        Bin spacing (Hz).
    var_log : ndarray
        Variance of ln|G| and of the phase (rad²) per bin (see :func:`estimate_frf`).
    """

    f_hz: np.ndarray
    G: np.ndarray
    coherence: np.ndarray
    coherence_ri: np.ndarray
    G_naive: np.ndarray
    n_avg: int
    method: str
    resolution_hz: float
    var_log: np.ndarray | None = None

    def log_variance(self) -> np.ndarray:
        """Variance of ln|G| (and of the phase, rad²) per bin: :attr:`var_log`, or from the
        coherence (1 - γ²) / (2 n γ²) (Bendat & Piersol), γ² capped to [1e-6, 1 - 1e-9]."""
        if self.var_log is not None:
            return self.var_log
        g = np.clip(self.coherence, 1e-6, 1 - 1e-9)
        return (1 - g) / (2 * self.n_avg * g)


SMOOTH_BINS = 9
"""Running-mean width (bins) of the noise-spectrum estimate behind the fit weights."""


def smooth(x: np.ndarray, k: int = SMOOTH_BINS) -> np.ndarray:
    """Running mean over k neighbouring entries (shorter windows at the ends)."""
    if x.size == 0:
        return x
    k = max(1, min(k, x.size))
    c = np.convolve(x, np.ones(k), "same")
    return c / np.convolve(np.ones_like(x), np.ones(k), "same")


def detect_period(r: np.ndarray) -> int | None:
    """The period (samples) of an exactly repeating signal, or None.

    The candidate is the smallest lag whose unbiased autocorrelation reaches 0.999 of its
    largest value over lags 2 .. n/2 (FFT), then checked sample by sample.

    Examples
    --------
    >>> detect_period(np.tile(np.random.default_rng(0).normal(size=50), 4))
    50
    """
    x = np.asarray(r, dtype=float)
    n = x.size
    scale = float(np.max(np.abs(x))) if n else 0.0
    if n < 8 or scale == 0.0:
        return None
    xc = x - x.mean()
    spec = np.fft.rfft(xc, 2 * n)
    ac = np.fft.irfft(np.abs(spec) ** 2)[: n // 2 + 1]
    lags = np.arange(ac.size)
    unbiased = ac / np.maximum(n - lags, 1)
    if unbiased[0] <= 0:
        return None
    cand = unbiased[2:] / unbiased[0]
    if cand.size == 0:
        return None
    hits = np.flatnonzero(cand >= 0.999 * cand.max())
    for h in hits[:5]:
        P = int(h + 2)
        if np.max(np.abs(x[P:] - x[:-P])) <= PERIOD_RTOL * scale:
            return P
    return None


def _periodic(r: np.ndarray, i: np.ndarray, w: np.ndarray, fs: float, P: int,
              periods: range | list[int]) -> tuple[np.ndarray, dict[str, np.ndarray], int]:
    seg = np.stack([np.stack([s[k * P:(k + 1) * P] for k in periods]) for s in (r, i, w)])
    R, I, W = np.fft.rfft(seg, axis=-1)
    # noise of w_M per bin: scatter of W_p - G I_p over the periods (G = mean W / mean I)
    with np.errstate(divide="ignore", invalid="ignore"):
        G = np.mean(W, 0) / np.mean(I, 0)
    G = np.nan_to_num(G)
    V = np.sum(np.abs(W - G[None, :] * I) ** 2, 0) / max(len(periods) - 1, 1)
    S = {"noise_w": V, "W_mean": np.mean(W, 0), "rr": np.mean(np.abs(R) ** 2, 0),
         "ww": np.mean(np.abs(W) ** 2, 0),
         "ii": np.mean(np.abs(I) ** 2, 0), "rw": np.mean(np.conj(R) * W, 0),
         "ri": np.mean(np.conj(R) * I, 0), "iw": np.mean(np.conj(I) * W, 0)}
    return np.fft.rfftfreq(P, 1 / fs), S, len(periods)


def _welch(r: np.ndarray, i: np.ndarray, w: np.ndarray, fs: float, nperseg: int
           ) -> tuple[np.ndarray, dict[str, np.ndarray], int]:
    kw = {"fs": fs, "nperseg": nperseg, "noverlap": nperseg // 2, "window": "hann",
          "detrend": "linear"}
    f, rr = welch(r, **kw)
    S = {"rr": rr, "ww": welch(w, **kw)[1], "ii": welch(i, **kw)[1],
         "rw": csd(r, w, **kw)[1], "ri": csd(r, i, **kw)[1], "iw": csd(i, w, **kw)[1]}
    n_seg = 1 + (r.size - nperseg) // (nperseg - nperseg // 2)
    return f, S, n_seg


def welch_nperseg(fs: float, f_low_hz: float) -> int:
    """Welch segment length: the power of two >= 2 fs / f_low (two cycles of the lowest
    frequency per segment)."""
    return int(2 ** math.ceil(math.log2(max(16.0, 2.0 * fs / f_low_hz))))


def estimate_frf(r: np.ndarray, i: np.ndarray, w: np.ndarray, fs: float,
                 period: int | None = None, periods: list[int] | None = None,
                 nperseg: int | None = None) -> FRFEstimate:
    """Closed-loop frequency response from r, i_sq*, w_M (see module docstring).

    Parameters
    ----------
    r, i, w : ndarray
        Excitation (A), total current reference (A), measured motor speed (rad/s).
    fs : float
        Sampling frequency (Hz).
    period : int, optional
        Period of r (samples): periodic averaging over the period indices ``periods``
        (default: all whole periods but the first).
    nperseg : int, optional
        Welch segment length when ``period`` is None (required then).

    Returns
    -------
    FRFEstimate

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> r = np.tile(rng.normal(size=300), 6)
    >>> w = np.convolve(r, [0.0, 0.5], "full")[: r.size]       # w = 0.5 z^-1 r
    >>> est = estimate_frf(r, r, w, 1000.0, period=300)
    >>> bool(np.allclose(est.G, 0.5 * np.exp(-2j * np.pi * est.f_hz / 1000.0)))
    True
    """
    r, i, w = (np.asarray(x, dtype=float) for x in (r, i, w))
    if period is not None:
        if periods is None:
            periods = list(range(1, r.size // period))
        if len(periods) < 2:
            raise DataError(f"the record holds {r.size // period} period(s) of r "
                            f"({period} samples): allowed at least 3 (one transient + 2 "
                            f"averaged)")
        f, S, n_avg = _periodic(r, i, w, fs, period, periods)
        method, res = "periodic", fs / period
    else:
        if nperseg is None:
            raise ValueError("nperseg is required without a period")
        f, S, n_avg = _welch(r, i, w, fs, nperseg)
        method, res = "welch", fs / nperseg
    keep = (S["rr"] >= EXCITED_REL * np.max(S["rr"])) & (f > 0) & (f < fs / 2)
    keep &= np.abs(S["ri"]) > 0
    f = f[keep]
    S = {k: v[keep] for k, v in S.items()}
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.nan_to_num(np.clip(np.abs(S["rw"]) ** 2 / (S["rr"] * S["ww"]), 0, 1))
        coh_ri = np.abs(S["ri"]) ** 2 / (S["rr"] * S["ii"])
        G_naive = S["iw"] / S["ii"]
        if method == "periodic":
            # var(mean W) = V / n; relative to |mean W|², split evenly into ln|G| and phase
            var = smooth(S["noise_w"]) / (2 * n_avg * np.abs(S["W_mean"]) ** 2)
        else:
            g = np.clip(coh, 1e-6, 1 - 1e-9)
            var = smooth((1 - g) / g) / (2 * n_avg)
    var = np.where(np.isfinite(var) & (var > 0), var, np.inf)
    var = np.maximum(var, 1e-16)
    return FRFEstimate(f, S["rw"] / S["ri"], coh, np.nan_to_num(np.clip(coh_ri, 0, 1)),
                       G_naive, int(n_avg), method, float(res), var)
