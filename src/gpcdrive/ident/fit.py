"""Identification of the two-mass model from experiment data: checks, FRF, fit, intervals.

:func:`identify` runs the whole chain on :class:`~gpcdrive.ident.dataio.ExperimentData`:

1. **checks** (:class:`DataError`, exit 2): no excitation in r; i_sq* at the current limit (or
   clipped at a constant level) in more than :data:`SATURATION_MAX` of the samples; a record
   too short for the lowest frequency; r not correlated with w_M (mean coherence below
   :data:`COHERENCE_UNCORRELATED` + 1/n); too few usable frequency points. Warnings
   (:class:`IdentificationWarning`, also listed in the result) for a little saturation, a
   sampling rate other than ``control.fs`` and a low coherence around the fitted resonance;
2. **split**: the last ``ident.validation_fraction`` of the record (whole periods) is kept for
   validation; the first period is a transient;
3. **frequency response** with r as instrument (:mod:`gpcdrive.ident.frf`);
4. **fit** of J_drive, J_load, c_T, d_T, the loop delay (or delay fixed at
   ``control.dead_time``) and the current loop's first-order lag (``ident.current_lag``:
   estimated, or none) to ln G at the bins with coherence >= ``ident.coherence_min``,
   each residual (ln-magnitude and phase) weighted by its inverse variance (1 - γ²)/(2 n γ²);
   ``scipy.optimize.least_squares`` from starts read off the response (rigid-body asymptote,
   peak and notch of |G| ω), k_T from ``plant.k_T``;
5. **95 % intervals** from the Jacobian: cov = s² (JᵀJ)⁻¹ with s² the reduced χ² (so model
   error widens them), in log parameters (asymmetric intervals), resonance and antiresonance
   by the delta method;
   Optionally (``ident.time_refinement``) the estimate is refined by output error on the
   time data of the estimation segment (:func:`refine_time`); the intervals keep their
   frequency-domain widths, moved with the estimate;
6. **validation**: the fitted model driven by the measured i_sq* (whole record), NRMSE of
   w_M on the validation segment after removing a linear trend from both (the integrator's
   drift from the unmodelled friction current).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from gpcdrive.config import Config
from gpcdrive.ident.dataio import DataError, ExperimentData, IdentificationWarning
from gpcdrive.ident.excitation import current_limit
from gpcdrive.ident.frf import FRFEstimate, detect_period, estimate_frf, welch_nperseg
from gpcdrive.ident.model import (
    D_T_FLOOR,
    PARAM_NAMES,
    frf_of,
    plant_of,
    simulate_output,
    theta_of,
    zoh_frf,
)
from gpcdrive.plant.two_mass import TwoMassParams

SATURATION_MAX = 0.01
"""Largest share of samples with i_sq* at its limit before the data are rejected."""
COHERENCE_UNCORRELATED = 0.1
"""r is 'not correlated' with w_M if the mean coherence over the excited bins is below this
plus 1/n (the mean coherence estimate of two independent signals from n averages)."""
MIN_POINTS = 8
"""Fewest frequency points a fit accepts."""
RESONANCE_BAND = 0.15
"""Relative half-width of the band around the fitted resonance whose coherence is checked."""
Z95 = 1.959963984540054


@dataclass
class IdentResult:
    """Result of :func:`identify` (SI units).

    Parameters
    ----------
    plant : TwoMassParams
        Identified plant (k_T from the configuration).
    delay_s : float
        Loop delay beyond the ZOH (s).
    ci95 : dict
        ``name -> (lo, hi)`` for J_drive, J_load, c_T, d_T, delay_s, resonance_hz,
        antiresonance_hz.
    fit : dict
        Fit figures (NRMSE on the validation segment, points, coherence, χ², time, ...).
    frf : FRFEstimate
        The measured response (all excited bins).
    used : ndarray
        Boolean mask of the bins used by the fit.
    warnings : list of str
        What the checks found questionable.
    validation : dict
        ``t_s``, ``w_meas``, ``w_model`` of the validation segment (trend removed).
    Ts : float
        Sampling time of the data (s).
    lag_s : float
        Fitted current-loop lag (s; 0 with ``ident.current_lag = "none"``).
    """

    plant: TwoMassParams
    delay_s: float
    ci95: dict
    fit: dict
    frf: FRFEstimate
    used: np.ndarray
    warnings: list = field(default_factory=list)
    validation: dict = field(default_factory=dict)
    Ts: float = 1 / 3000
    lag_s: float = 0.0

    def G_fit(self, f_hz: np.ndarray | None = None) -> np.ndarray:
        """Fitted response at ``f_hz`` (default: the measured bins)."""
        f = self.frf.f_hz if f_hz is None else f_hz
        return zoh_frf(self.plant, f, self.Ts, self.delay_s, self.lag_s)

    def summary(self) -> dict:
        """The JSON object of ``gpcdrive identify --json`` (without the tune set)."""
        p = self.plant
        return {
            "plant": {"J_drive": p.J_drive, "J_load": p.J_load, "c_T": p.c_T, "d_T": p.d_T},
            "k_T": p.k_T, "delay_s": self.delay_s, "delay_samples": self.delay_s / self.Ts,
            "current_lag_s": self.lag_s,
            "resonance_hz": p.resonance_hz, "antiresonance_hz": p.antiresonance_hz,
            "ci95": {k: [float(v[0]), float(v[1])] for k, v in self.ci95.items()},
            "fit": self.fit, "warnings": list(self.warnings),
        }


def _warn(msgs: list[str], text: str) -> None:
    msgs.append(text)
    warnings.warn(text, IdentificationWarning, stacklevel=3)


def check_excitation_and_current(data: ExperimentData, i_limit: float, msgs: list[str]
                                 ) -> dict:
    """Reject (DataError) or flag the no-excitation and saturation cases; returns figures."""
    r, i = data.r_A, data.i_sq_ref_A
    r_peak = float(np.max(np.abs(r)))
    if r_peak == 0.0 or float(np.std(r)) <= 1e-12 * max(1.0, r_peak):
        raise DataError(f"r_A carries no excitation (max |r| = {r_peak:g} A, std "
                        f"{float(np.std(r)):g} A): allowed a varying excitation signal")
    at_limit = float(np.mean(np.abs(i) >= i_limit * (1 - 1e-6)))
    i_hi, i_lo = float(np.max(i)), float(np.min(i))
    clipped = max(_plateau_share(i, i_hi), _plateau_share(i, i_lo))
    share = max(at_limit, clipped)
    if share > SATURATION_MAX:
        level = i_limit if at_limit >= clipped else (i_hi if abs(i_hi) >= abs(i_lo) else i_lo)
        raise DataError(f"i_sq_ref_A is saturated (at +-{abs(level):.4g} A) in "
                        f"{100 * share:.2f} % of the samples: allowed at most "
                        f"{100 * SATURATION_MAX:g} % (lower excite.amplitude_A)")
    if share > 0:
        _warn(msgs, f"i_sq_ref_A reaches its limit in {100 * share:.3f} % of the samples "
              f"(the fit assumes a linear loop)")
    return {"r_peak_A": r_peak, "i_sq_peak_A": max(abs(i_hi), abs(i_lo)),
            "saturated_share": share}


def _plateau_share(i: np.ndarray, level: float) -> float:
    """Share of samples that sit at ``level`` together with their predecessor (a clipped
    signal stays on its limit; a smooth one touches its extreme once per peak)."""
    at = np.abs(i - level) <= 1e-9 * max(1.0, abs(level))
    return float(np.sum(at[1:] & at[:-1])) / i.size


def split_record(data: ExperimentData, validation_fraction: float, f_low_hz: float | None
                 ) -> tuple[dict, slice]:
    """Estimation arguments of :func:`estimate_frf` and the validation slice."""
    n, fs = data.n, data.fs
    P = detect_period(data.r_A)
    if P is not None and n // P >= 4:
        n_per = n // P
        n_val = max(1, int(round(validation_fraction * n_per)))
        est = list(range(1, n_per - n_val))
        if f_low_hz is not None and f_low_hz < fs / P * (1 - 1e-9):
            raise DataError(f"ident.f_min_hz = {f_low_hz} is below the resolution fs/P = "
                            f"{fs / P:.4g} Hz of the periodic excitation: allowed >= it")
        return {"period": P, "periods": est}, slice((n_per - n_val) * P, n_per * P)
    f_low = f_low_hz if f_low_hz is not None else _lowest_excited(data)
    nper = welch_nperseg(fs, f_low)
    n_est = int(round((1 - validation_fraction) * n))
    need = 3 * nper
    if n_est < need:
        raise DataError(f"the record ({data.duration_s:.4g} s) is too short for the lowest "
                        f"frequency {f_low:.4g} Hz: allowed at least "
                        f"{need / fs / (1 - validation_fraction):.4g} s (3 Welch segments of "
                        f"2 cycles plus the validation part; ident.f_min_hz raises it)")
    return {"nperseg": nper, "n_est": n_est}, slice(n_est, n)


def _lowest_excited(data: ExperimentData) -> float:
    """Lowest frequency (Hz) at which r carries 1 % of its peak power density, at least
    the resolution of a quarter of the record."""
    x = data.r_A - data.r_A.mean()
    P = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(x.size, data.Ts)
    # smooth over 1/64 of the bins so a broadband signal's scatter does not decide
    k = max(1, f.size // 64)
    Ps = np.convolve(P, np.ones(k) / k, "same")
    idx = np.flatnonzero(Ps[1:] >= 0.01 * Ps[1:].max())
    f_lo = f[1 + idx[0]] if idx.size else f[1]
    return float(max(f_lo, 4.0 / data.duration_s))


def _guess_from(f_a: float, f_r: float, J_tot: float, k_T: float, delay0: float
                ) -> list[np.ndarray]:
    f_a = min(f_a, 0.98 * f_r)
    Jd = J_tot * (f_a / f_r) ** 2
    Jl = max(J_tot - Jd, 1e-3 * J_tot)
    c = Jl * (2 * np.pi * f_a) ** 2
    w_r = 2 * np.pi * f_r
    return [theta_of(TwoMassParams(Jd, Jl, c, max(2 * z * c / w_r, D_T_FLOOR), k_T), delay0,
                     LAG0) for z in (0.005, 0.02, 0.08)]


def initial_guesses(frf: FRFEstimate, mask: np.ndarray, k_T: float, delay0: float,
                    Ts: float, prior: TwoMassParams | None = None) -> list[np.ndarray]:
    """Starting vectors read off the response, each with ζ = 0.005, 0.02, 0.08.

    |G| ω (= k_T/J_total below the antiresonance) gives J_total. Resonance and antiresonance
    from (a) the peak of |G| ω and the notch below it, (b) the band where the phase, with the
    delay ``delay0`` + 1/2 sample taken out, lies above 0 (+90° between antiresonance and
    resonance, -90° elsewhere: robust when the bins miss a sharp peak), (c) ``prior``.
    """
    f, G = frf.f_hz[mask], frf.G[mask]
    m = np.abs(G) * 2 * np.pi * f
    k_r = int(np.argmax(m))
    f_r = f[k_r]
    below = np.flatnonzero(f < f_r)
    f_a = f[below[np.argmin(m[below])]] if below.size else f_r / 1.5
    low = f < 0.5 * min(f_a, f_r)
    J_tot = k_T / float(np.median(m[low] if low.sum() >= 3 else m[:3]))
    out = _guess_from(f_a, f_r, J_tot, k_T, delay0)
    ph = np.angle(G * np.exp(2j * np.pi * f * (delay0 + 0.5) * Ts))
    up = ph > 0
    if up.any():  # the longest run of bins with a positive phase
        edges = np.flatnonzero(np.diff(np.concatenate([[0], up.astype(int), [0]])))
        runs = edges.reshape(-1, 2)
        i0, i1 = runs[int(np.argmax(runs[:, 1] - runs[:, 0]))]
        fa2 = 0.5 * (f[i0] + f[max(i0 - 1, 0)])
        fr2 = 0.5 * (f[i1 - 1] + f[min(i1, f.size - 1)])
        if fr2 > fa2:
            low2 = f < 0.5 * fa2
            J2 = k_T / float(np.median(m[low2])) if low2.sum() >= 3 else J_tot
            out += _guess_from(fa2, fr2, J2, k_T, delay0)
    if prior is not None:
        out.append(theta_of(prior.replace(k_T=k_T), delay0, LAG0))
    return out


SCREEN_NFEV = 15
"""Model evaluations each starting point gets before the starts are ranked."""
SCREEN_KEEP = 2
"""Best screened starts refined to convergence."""
LAG0 = 0.3
"""Starting current-loop lag (samples) when it is estimated."""
_LO = np.array([-30.0, -30.0, -30.0, math.log(D_T_FLOOR), 0.0, 0.0])
_HI = np.array([30.0, 30.0, 30.0, 30.0, 50.0, 50.0])


def _residuals(x: np.ndarray, free: np.ndarray, theta0: np.ndarray, f: np.ndarray,
               G: np.ndarray, sw: np.ndarray, k_T: float, Ts: float) -> np.ndarray:
    th = theta0.copy()
    th[free] = x
    Jd, Jl, c, d = np.exp(th[:4])
    e = np.log(frf_of(Jd, Jl, c, d, k_T, f, Ts, th[4] * Ts, th[5] * Ts) / G)
    return np.concatenate([sw * e.real, sw * e.imag])


def fit_frf(frf: FRFEstimate, mask: np.ndarray, k_T: float, Ts: float,
            delay_samples: float | None, delay0: float = 1.0,
            lag_samples: float | None = 0.0, prior: TwoMassParams | None = None
            ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Weighted least-squares fit of the model to ``frf`` at ``mask``.

    Parameters
    ----------
    frf : FRFEstimate
        Measured response.
    mask : ndarray
        Bins to fit.
    k_T : float
        Torque constant (Nm/A).
    Ts : float
        Sampling time (s).
    delay_samples : float or None
        Fixed delay (samples) or None to estimate it.
    delay0 : float
        Starting delay (samples) when estimated.
    lag_samples : float or None
        Fixed current-loop lag (samples; 0: none) or None to estimate it.
    prior : TwoMassParams, optional
        One more starting point (e.g. the configured plant).

    Returns
    -------
    theta : ndarray
        ``[ln J_drive, ln J_load, ln c_T, ln d_T, delay/Ts, lag/Ts]``.
    cov : ndarray
        Covariance of theta (6 × 6; rows/columns of fixed parameters zero).
    info : dict
        ``cost``, ``reduced_chi2``, ``n_points``, ``nfev``, ``starts``.

    Examples
    --------
    >>> from gpcdrive.ident.frf import FRFEstimate
    >>> p = TwoMassParams(0.05, 0.1, 2000.0, 0.2, 1.7)
    >>> f = np.linspace(1, 200, 200)
    >>> G = zoh_frf(p, f, 1 / 3000, 1 / 3000)
    >>> est = FRFEstimate(f, G, np.full(200, 0.99), np.ones(200), G, 10, "periodic", 1.0)
    >>> th, cov, info = fit_frf(est, np.ones(200, bool), 1.7, 1 / 3000, None)
    >>> round(float(np.exp(th[2])), 3), round(float(th[4]), 6)
    (2000.0, 1.0)
    """
    f, G = frf.f_hz[mask], frf.G[mask]
    sw = 1.0 / np.sqrt(frf.log_variance()[mask])
    d0 = delay0 if delay_samples is None else delay_samples
    starts = initial_guesses(frf, mask, k_T, d0, Ts, prior)
    free = np.array([True, True, True, True, delay_samples is None, lag_samples is None])
    lo, hi = _LO[free], _HI[free]
    # every start a few iterations, then the best SCREEN_KEEP of them to convergence
    screened = []
    for th0 in starts:
        if delay_samples is not None:
            th0[4] = delay_samples
        th0[5] = LAG0 if lag_samples is None else lag_samples
        x0 = np.clip(th0[free], lo + 1e-9, hi - 1e-9)
        res = least_squares(_residuals, x0, bounds=(lo, hi), x_scale="jac",
                            args=(free, th0, f, G, sw, k_T, Ts), method="trf",
                            max_nfev=SCREEN_NFEV)
        screened.append((res.cost, res, th0))
    screened.sort(key=lambda t: t[0])
    best = None
    nfev = sum(r.nfev for _, r, _ in screened)
    for _, r0, th0 in screened[:SCREEN_KEEP]:
        res = least_squares(_residuals, r0.x, bounds=(lo, hi), x_scale="jac",
                            args=(free, th0, f, G, sw, k_T, Ts), method="trf", max_nfev=400)
        nfev += res.nfev
        if best is None or res.cost < best[0].cost:
            best = (res, th0)
    if best is None:  # pragma: no cover - initial_guesses always returns starts
        raise DataError("no starting point for the fit")
    res, th0 = best
    m_res, n_par = res.fun.size, res.x.size
    chi2 = 2 * res.cost / max(m_res - n_par, 1)
    cov_x = np.linalg.pinv(res.jac.T @ res.jac) * chi2
    theta = th0.copy()
    theta[free] = res.x
    cov = np.zeros((6, 6))
    cov[np.ix_(free, free)] = cov_x
    return theta, cov, {"cost": float(res.cost), "reduced_chi2": float(chi2),
                        "n_points": int(f.size), "nfev": int(nfev),
                        "starts": len(starts)}


def intervals(theta: np.ndarray, cov: np.ndarray, Ts: float) -> dict[str, tuple[float, float]]:
    """95 % intervals: exp(θ ± 1.96 σ) for the log parameters, delay and lag ± 1.96 σ (s,
    clipped at 0), resonance and antiresonance (Hz) by the delta method in logs."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    out: dict[str, tuple[float, float]] = {}
    for k, name in enumerate(PARAM_NAMES[:4]):
        out[name] = (math.exp(theta[k] - Z95 * sd[k]), math.exp(theta[k] + Z95 * sd[k]))
    for k, name in ((4, "delay_s"), (5, "lag_s")):
        out[name] = (max(0.0, (theta[k] - Z95 * sd[k]) * Ts), (theta[k] + Z95 * sd[k]) * Ts)
    Jd, Jl = math.exp(theta[0]), math.exp(theta[1])
    # ln w_r = 0.5 (ln c + ln(Jd + Jl) - ln Jd - ln Jl);  ln w_a = 0.5 (ln c - ln Jl)
    g_r = 0.5 * np.array([Jd / (Jd + Jl) - 1, Jl / (Jd + Jl) - 1, 1, 0, 0, 0])
    g_a = 0.5 * np.array([0, -1, 1, 0, 0, 0])
    p = plant_of(theta, 1.0)[0]
    for name, g, f0 in (("resonance_hz", g_r, p.resonance_hz),
                        ("antiresonance_hz", g_a, p.antiresonance_hz)):
        s = math.sqrt(max(float(g @ cov @ g), 0.0))
        out[name] = (f0 * math.exp(-Z95 * s), f0 * math.exp(Z95 * s))
    return out


def refine_time(data: ExperimentData, theta: np.ndarray, free: np.ndarray, k_T: float,
                seg: slice) -> tuple[np.ndarray, dict]:
    """Output-error refinement on the time data (``ident.time_refinement``).

    From the frequency-domain estimate ``theta``, least squares of the model's speed driven
    by the measured i_sq* against the measured w_M on the estimation segment ``seg``, a
    quadratic trend projected out of both (the drift of the unmodelled friction current and
    the speed loop). Returns the refined vector and ``{applied, nrmse_before, nrmse_after,
    nfev}`` (NRMSE on ``seg``).
    """
    t = data.t_s[seg] - data.t_s[seg][0]
    Q, _ = np.linalg.qr(np.column_stack([np.ones_like(t), t, t * t]))
    y = data.w_M_rad_s[seg] - Q @ (Q.T @ data.w_M_rad_s[seg])
    scale = max(float(np.linalg.norm(y)), 1e-300)

    def resid(x: np.ndarray) -> np.ndarray:
        th = theta.copy()
        th[free] = x
        p, q, lag = plant_of(th, k_T)
        ym = simulate_output(p, q * data.Ts, data.Ts, data.i_sq_ref_A, lag * data.Ts)[seg]
        return (ym - Q @ (Q.T @ ym) - y) / scale

    lo, hi = _LO[free], _HI[free]
    x0 = np.clip(theta[free], lo + 1e-9, hi - 1e-9)
    before = float(np.linalg.norm(resid(x0)))
    res = least_squares(resid, x0, bounds=(lo, hi), x_scale="jac", max_nfev=TIME_NFEV)
    out = theta.copy()
    out[free] = res.x
    return out, {"applied": True, "nrmse_before": before,
                 "nrmse_after": float(np.linalg.norm(res.fun)), "nfev": int(res.nfev)}


TIME_NFEV = 60
"""Model simulations the time-domain refinement may spend."""


def validate_time(plant: TwoMassParams, delay_s: float, lag_s: float, data: ExperimentData,
                  seg: slice) -> tuple[float, dict]:
    """NRMSE of w_M on ``seg`` (see module docstring) and the detrended signals."""
    y_model = simulate_output(plant, delay_s, data.Ts, data.i_sq_ref_A, lag_s)
    t = data.t_s[seg]
    y, ym = data.w_M_rad_s[seg], y_model[seg]
    X = np.column_stack([np.ones_like(t), t - t[0]])

    def detrend(v: np.ndarray) -> np.ndarray:
        return v - X @ np.linalg.lstsq(X, v, rcond=None)[0]

    yd = detrend(y)
    e = detrend(y - ym)
    nrmse = float(np.linalg.norm(e) / max(float(np.linalg.norm(yd)), 1e-300))
    return nrmse, {"t_s": t, "w_meas": yd, "w_model": yd - e}


def identify(data: ExperimentData, config: Config) -> IdentResult:
    """Identify the two-mass plant from ``data`` (see module docstring).

    Parameters
    ----------
    data : ExperimentData
        The experiment (closed or open loop).
    config : Config
        ``plant.k_T``, ``control`` (fs, dead_time, i_max), ``[ident]`` settings.

    Returns
    -------
    IdentResult

    Examples
    --------
    >>> from gpcdrive import config
    >>> from gpcdrive.ident.excitation import design_excitation
    >>> from gpcdrive.ident.experiment import run_experiment
    >>> c = config.load(overrides=["excite.periods=6"])
    >>> res = identify(run_experiment(c, design_excitation(c)), c)
    >>> abs(res.plant.resonance_hz / c.plant().resonance_hz - 1) < 0.01
    True
    """
    t0 = time.perf_counter()
    idc = config["ident"]
    msgs: list[str] = []
    Ts = data.Ts
    fs_cfg = config["control"]["fs"]
    if abs(data.fs / fs_cfg - 1) > 1e-6:
        _warn(msgs, f"data sampled at {data.fs:.6g} Hz, control.fs = {fs_cfg:g} Hz: the "
              f"data's rate is used")
    sat = check_excitation_and_current(data, current_limit(config), msgs)
    est_args, val = split_record(data, idc["validation_fraction"], idc["f_min_hz"])
    if "period" in est_args:
        frf = estimate_frf(data.r_A, data.i_sq_ref_A, data.w_M_rad_s, data.fs,
                           period=est_args["period"], periods=est_args["periods"])
    else:
        k = est_args["n_est"]
        frf = estimate_frf(data.r_A[:k], data.i_sq_ref_A[:k], data.w_M_rad_s[:k], data.fs,
                           nperseg=est_args["nperseg"])
    coh_mean = float(np.mean(frf.coherence)) if frf.f_hz.size else 0.0
    coh_null = COHERENCE_UNCORRELATED + 1.0 / frf.n_avg
    if coh_mean < coh_null:
        raise DataError(f"r_A is not correlated with w_M_rad_s: mean coherence {coh_mean:.3g}"
                        f" over {frf.f_hz.size} excited bins, allowed >= {coh_null:.3g} "
                        f"({COHERENCE_UNCORRELATED} + 1/{frf.n_avg} averages; is the excitation"
                        f" reaching the drive?)")
    f_lo = idc["f_min_hz"] if idc["f_min_hz"] is not None else 0.0
    f_hi = idc["f_max_hz"] if idc["f_max_hz"] is not None else 0.4 * data.fs
    band = (frf.f_hz >= f_lo * (1 - 1e-9)) & (frf.f_hz <= f_hi * (1 + 1e-9))
    used = band & (frf.coherence >= idc["coherence_min"])
    if used.sum() < MIN_POINTS:
        raise DataError(f"only {int(used.sum())} frequency points have a coherence >= "
                        f"ident.coherence_min = {idc['coherence_min']}: allowed at least "
                        f"{MIN_POINTS} (more excitation, a longer record or a lower "
                        f"ident.coherence_min)")
    d_cfg = config["control"]["dead_time"]
    fixed = float(d_cfg) if idc["dead_time"] == "config" else None
    lag_fixed = None if idc["current_lag"] == "estimate" else 0.0
    theta, cov, info = fit_frf(frf, used, config["plant"]["k_T"], Ts, fixed, d_cfg + 0.5,
                               lag_fixed, config.plant())
    plant, q, lag = plant_of(theta, config["plant"]["k_T"])
    ci = intervals(theta, cov, Ts)
    if fixed is not None:
        ci["delay_s"] = (q * Ts, q * Ts)
    if lag_fixed is not None:
        ci["lag_s"] = (0.0, 0.0)
    td: dict = {"applied": False}
    if idc["time_refinement"]:
        est_seg = (slice(est_args["period"], val.start) if "period" in est_args
                   else slice(est_args["n_est"] // 10, est_args["n_est"]))
        free = np.array([True, True, True, True, fixed is None, lag_fixed is None])
        theta, td = refine_time(data, theta, free, config["plant"]["k_T"], est_seg)
        plant, q, lag = plant_of(theta, config["plant"]["k_T"])
        # the frequency-domain covariance around the refined estimate (fixed parameters: sd 0)
        ci = intervals(theta, cov, Ts)
    # coherence around the fitted resonance
    near = band & (np.abs(frf.f_hz / plant.resonance_hz - 1) <= RESONANCE_BAND)
    coh_res = float(np.median(frf.coherence[near])) if near.any() else None
    if coh_res is None:
        _warn(msgs, f"no excited frequency within +-{100 * RESONANCE_BAND:g} % of the fitted "
              f"resonance {plant.resonance_hz:.4g} Hz: the resonance is extrapolated")
    elif coh_res < idc["coherence_min"]:
        _warn(msgs, f"coherence around the resonance ({plant.resonance_hz:.4g} Hz) is "
              f"{coh_res:.3g} < ident.coherence_min = {idc['coherence_min']}: the resonance "
              f"estimate is unreliable")
    nrmse, vsig = validate_time(plant, q * Ts, lag * Ts, data, val)
    G_fit = zoh_frf(plant, frf.f_hz[used], Ts, q * Ts, lag * Ts)
    rel = np.abs(G_fit - frf.G[used]) / np.abs(frf.G[used])
    fit = {**info, "method": frf.method, "n_avg": frf.n_avg,
           "resolution_hz": frf.resolution_hz,
           "f_min_hz": float(frf.f_hz[used].min()), "f_max_hz": float(frf.f_hz[used].max()),
           "coherence_median": float(np.median(frf.coherence[used])),
           "coherence_at_resonance": coh_res, "frf_rel_error_median": float(np.median(rel)),
           "nrmse_validation": nrmse, "fit_pct_validation": 100.0 * (1.0 - nrmse),
           "validation_s": [float(data.t_s[val][0]), float(data.t_s[val][-1])],
           "dead_time": idc["dead_time"], "current_lag": idc["current_lag"],
           "time_refinement": td, **sat,
           "time_s": time.perf_counter() - t0}
    return IdentResult(plant, q * Ts, ci, fit, frf, used, msgs, vsig, Ts, lag * Ts)
