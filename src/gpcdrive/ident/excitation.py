"""Excitation signals for identification experiments, and the choice of their amplitude.

Two periodic signals, both with an integer number of samples per period so that a record of
whole periods has no leakage at the excited DFT bins:

* **Schroeder-phased multisine** (:func:`multisine`): equal amplitudes on every DFT line from
  ``f_min`` to ``f_max`` of one period of N samples, phases ``φ_k = -π k (k - 1) / K``
  (Schroeder 1970), which keeps the crest factor near sqrt(2) instead of sqrt(2K).
* **PRBS** (:func:`prbs`): a maximum-length sequence of a Fibonacci LFSR of order n
  (period 2^n - 1 clocks), each clock held for ``m`` samples; its power spectrum is
  ``sinc²(f m Ts)``, -3 dB near ``0.443 / (m Ts)``.

:func:`design_excitation` scales the unit signal so that, predicted on the configured (prior)
plant in closed loop with the slow PI speed loop of the experiment, the q-current stays within
``excite.current_margin`` × the current limit (working-point current included) and the speed
within ``excite.speed_band_rad_s`` of the working point. The prediction is the periodic steady
state, exact for the linear model: ``i = S r``, ``w - w0 = G S r`` with ``S = 1/(1 + C G)``,
evaluated line by line with the FFT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gpcdrive.config import Config
from gpcdrive.errors import ConfigError
from gpcdrive.ident.model import zoh_frf
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.validate import check_int, check_positive

# feedback taps (1-based, x^n + ... ) of maximum-length Fibonacci LFSRs, orders 2..20
_MLS_TAPS: dict[int, tuple[int, ...]] = {
    2: (2, 1), 3: (3, 2), 4: (4, 3), 5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4),
    9: (9, 5), 10: (10, 7), 11: (11, 9), 12: (12, 11, 10, 4), 13: (13, 12, 11, 8),
    14: (14, 13, 12, 2), 15: (15, 14), 16: (16, 15, 13, 4), 17: (17, 14), 18: (18, 11),
    19: (19, 18, 17, 14), 20: (20, 17),
}
PRBS_3DB = 0.443
"""-3 dB point of sinc²(f T_c) in units of the clock frequency 1/T_c."""


def multisine(n: int, fs: float, f_min_hz: float, f_max_hz: float) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """One period of a Schroeder-phased multisine with peak 1.

    Parameters
    ----------
    n : int
        Samples per period (the frequency resolution is fs / n).
    fs : float
        Sampling frequency (Hz).
    f_min_hz, f_max_hz : float
        Band of excited DFT lines (Hz): lines ``k_min = ceil(f_min n / fs)`` (at least 1) to
        ``k_max = floor(f_max n / fs)`` (below Nyquist).

    Returns
    -------
    r : ndarray
        The period (n samples), max |r| = 1.
    lines : ndarray
        Excited DFT bin indices of one period.

    Examples
    --------
    >>> r, lines = multisine(3000, 3000.0, 1.0, 100.0)
    >>> int(lines[0]), int(lines[-1]), round(float(abs(r).max()), 6)
    (1, 100, 1.0)
    """
    n = check_int("samples per period", n, 4, 10**9)
    fs = check_positive("fs", fs)
    k_min = max(1, math.ceil(f_min_hz * n / fs - 1e-9))
    k_max = min(math.floor(f_max_hz * n / fs + 1e-9), (n - 1) // 2)
    if k_max < k_min:
        raise ConfigError(f"excite.f_max_hz = {f_max_hz} is invalid: allowed a band "
                          f"f_min_hz .. f_max_hz holding at least one line of spacing "
                          f"{fs / n:.4g} Hz below Nyquist")
    lines = np.arange(k_min, k_max + 1)
    K = lines.size
    j = np.arange(1, K + 1)
    phase = -np.pi * j * (j - 1) / K
    spec = np.zeros(n // 2 + 1, dtype=complex)
    spec[lines] = np.exp(1j * phase)
    r = np.fft.irfft(spec, n)
    return r / np.max(np.abs(r)), lines


def prbs(order: int, clock_divider: int = 1) -> np.ndarray:
    """One period of a ±1 maximum-length sequence, each bit held ``clock_divider`` samples.

    Parameters
    ----------
    order : int
        LFSR order n in 2..20: the period is 2^n - 1 bits.
    clock_divider : int
        Samples per bit m (>= 1).

    Returns
    -------
    ndarray
        ``(2^n - 1) m`` samples of ±1.

    Examples
    --------
    >>> s = prbs(5)
    >>> s.size, int(s.sum())      # an m-sequence has one more +1 than -1
    (31, 1)
    """
    order = check_int("PRBS order", order, 2, 20)
    m = check_int("PRBS clock divider", clock_divider, 1, 10**6)
    taps = _MLS_TAPS[order]
    reg = [1] * order
    nbits = 2**order - 1
    bits = np.empty(nbits)
    for i in range(nbits):
        bits[i] = reg[-1]
        fb = 0
        for t in taps:
            fb ^= reg[t - 1]
        reg = [fb, *reg[:-1]]
    return np.repeat(2.0 * bits - 1.0, m)


@dataclass(frozen=True)
class Excitation:
    """A periodic excitation of the q-current reference, scaled and with its prediction.

    Parameters
    ----------
    r_period : ndarray
        One period (A), ``period_samples`` long.
    fs : float
        Sampling frequency (Hz).
    periods : int
        Periods of the experiment.
    kind : str
        ``"multisine"`` or ``"prbs"``.
    lines : ndarray
        Excited DFT bins of one period.
    amplitude_A : float
        Peak |r| (A).
    predicted : dict
        Predicted peaks on the prior plant: ``i_sq_peak_A``, ``speed_deviation_rad_s``, the
        limits used (``i_limit_A``, ``i_work_A``, ``speed_band_rad_s``) and which one set the
        amplitude (``limited_by``).
    """

    r_period: np.ndarray
    fs: float
    periods: int
    kind: str
    lines: np.ndarray
    amplitude_A: float
    predicted: dict

    @property
    def period_samples(self) -> int:
        """Samples per period."""
        return int(self.r_period.size)

    @property
    def r(self) -> np.ndarray:
        """The whole experiment's excitation (A), ``periods`` × the period."""
        return np.tile(self.r_period, self.periods)

    @property
    def t(self) -> np.ndarray:
        """Sampling instants (s) of :attr:`r`."""
        return np.arange(self.r_period.size * self.periods) / self.fs

    @property
    def band_hz(self) -> tuple[float, float]:
        """Lowest and highest excited line (Hz)."""
        df = self.fs / self.period_samples
        return float(self.lines[0] * df), float(self.lines[-1] * df)

    def summary(self) -> dict:
        """JSON-ready description (no sample arrays)."""
        f_lo, f_hi = self.band_hz
        rms = float(np.sqrt(np.mean(self.r_period**2)))
        return {"signal": self.kind, "fs_hz": self.fs, "period_samples": self.period_samples,
                "period_s": self.period_samples / self.fs, "periods": self.periods,
                "duration_s": self.period_samples * self.periods / self.fs,
                "f_min_hz": f_lo, "f_max_hz": f_hi, "lines": int(self.lines.size),
                "amplitude_A": self.amplitude_A, "rms_A": rms,
                "crest_factor": self.amplitude_A / rms if rms > 0 else None,
                "predicted": self.predicted}


def unit_signal(config: Config) -> tuple[np.ndarray, np.ndarray, str]:
    """The unit-peak period of ``[excite]`` and its excited bins: ``(r, lines, kind)``."""
    e, fs = config["excite"], config["control"]["fs"]
    if e["f_max_hz"] >= fs / 2:
        raise ConfigError(f"excite.f_max_hz = {e['f_max_hz']} is invalid: allowed < fs/2 = "
                          f"{fs / 2:g} Hz")
    if e["f_min_hz"] >= e["f_max_hz"]:
        raise ConfigError(f"excite.f_min_hz = {e['f_min_hz']} is invalid: allowed < "
                          f"excite.f_max_hz = {e['f_max_hz']}")
    if e["signal"] == "multisine":
        n = int(round(e["period_s"] * fs))
        if e["f_min_hz"] < fs / n * (1 - 1e-9):
            raise ConfigError(f"excite.f_min_hz = {e['f_min_hz']} is invalid: allowed >= "
                              f"1/excite.period_s = {fs / n:.4g} Hz")
        r, lines = multisine(n, fs, e["f_min_hz"], e["f_max_hz"])
        return r, lines, "multisine"
    m = max(1, int(math.floor(PRBS_3DB * fs / e["f_max_hz"])))
    bits = e["period_s"] * fs / m
    order = int(min(20, max(2, round(math.log2(bits + 1)))))
    r = prbs(order, m)
    spec = np.abs(np.fft.rfft(r))
    lines = np.flatnonzero(spec**2 >= 0.5 * (spec[1:]**2).max())  # the -3 dB band
    lines = lines[lines > 0]
    return r, lines, "prbs"


def working_point_current(config: Config) -> float:
    """q-current (A) that holds ``sim.w0`` against friction and the initial load torque."""
    p, s = config["plant"], config["sim"]
    w0 = s["w0"]
    sgn = math.copysign(1.0, w0) if w0 != 0 else 0.0
    M_load0 = sum(v for t, v in s["load_steps"] if t == 0.0)
    M = (M_load0 + sgn * (p["friction_coulomb_drive_Nm"] + p["friction_coulomb_load_Nm"])
         + w0 * (p["friction_viscous_drive_Nms"] + p["friction_viscous_load_Nms"]))
    return M / p["k_T"]


def current_limit(config: Config) -> float:
    """Limit of i_sq* (A): ``control.i_max``; for the FOC drive also sqrt(i_S,max² - i_sd²)."""
    i_max = config["control"]["i_max"]
    if config["sim"]["drive"] != "foc":
        return i_max
    d = config["drive"]
    i_s = d["i_s_max"] if d["i_s_max"] is not None else i_max
    i_d = d["psi_ref"] / config["machine"]["L_m"]  # steady rotor flux: Psi_R = L_m i_sd
    return min(i_max, math.sqrt(max(i_s**2 - i_d**2, 0.0)))


def slow_pi_gains(config: Config, plant: TwoMassParams) -> tuple[float, float]:
    """Gains (k_p A s/rad, k_i A/rad) of the experiment's speed loop: both rigid-body poles at
    -2π ``excite.speed_loop_bandwidth_hz`` (``pi.tuning = 'bandwidth'``)."""
    wb = 2 * math.pi * config["excite"]["speed_loop_bandwidth_hz"]
    return 2 * plant.J_total * wb / plant.k_T, plant.J_total * wb**2 / plant.k_T


def closed_loop_lines(config: Config, plant: TwoMassParams, n: int
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``S(k)`` and ``G(k) S(k)`` on the rfft bins of an n-sample period (bin 0 set to 0):
    the prior plant with the ZOH and ``control.dead_time`` under the slow PI loop."""
    fs = config["control"]["fs"]
    Ts = 1.0 / fs
    f = np.fft.rfftfreq(n, Ts)
    G = np.zeros(f.size, dtype=complex)
    G[1:] = zoh_frf(plant, f[1:], Ts, config["control"]["dead_time"] * Ts)
    kp, ki = slow_pi_gains(config, plant)
    z1 = np.exp(-2j * np.pi * f * Ts)
    C = np.zeros(f.size, dtype=complex)
    C[1:] = kp + ki * Ts / (1 - z1[1:])
    S = np.zeros(f.size, dtype=complex)
    S[1:] = 1.0 / (1.0 + C[1:] * G[1:])
    return S, G * S


def design_excitation(config: Config) -> Excitation:
    """The excitation of ``[excite]`` with its amplitude chosen (see module docstring).

    Parameters
    ----------
    config : Config
        ``[excite]`` (signal, band, period, limits), ``[control]`` (fs, i_max, dead_time),
        ``[plant]`` as the prior model, ``sim.w0`` the working point.

    Returns
    -------
    Excitation

    Examples
    --------
    >>> from gpcdrive import config
    >>> ex = design_excitation(config.load())
    >>> ex.predicted["i_sq_peak_A"] <= 0.8 * 8.0 + 1e-9
    True
    """
    e = config["excite"]
    unit, lines, kind = unit_signal(config)
    n = unit.size
    plant = config.plant()
    S, GS = closed_loop_lines(config, plant, n)
    U = np.fft.rfft(unit)
    i_unit = float(np.max(np.abs(np.fft.irfft(S * U, n))))
    w_unit = float(np.max(np.abs(np.fft.irfft(GS * U, n))))
    i_lim = current_limit(config)
    i_work = working_point_current(config)
    head = e["current_margin"] * i_lim - abs(i_work)
    if head <= 0:
        raise ConfigError(f"excite.current_margin = {e['current_margin']} is invalid: the "
                          f"working-point current {abs(i_work):.4g} A leaves no room below "
                          f"{e['current_margin']} x {i_lim:.4g} A")
    a_i = head / i_unit
    a_w = e["speed_band_rad_s"] / w_unit
    if e["amplitude_A"] is not None:
        a, by = e["amplitude_A"], "excite.amplitude_A"
    else:
        a, by = (a_i, "current") if a_i <= a_w else (a_w, "speed")
    predicted = {"i_sq_peak_A": abs(i_work) + a * i_unit, "speed_deviation_rad_s": a * w_unit,
                 "i_limit_A": i_lim, "i_work_A": i_work, "current_margin": e["current_margin"],
                 "speed_band_rad_s": e["speed_band_rad_s"], "limited_by": by}
    return Excitation(a * unit, config["control"]["fs"], e["periods"], kind, lines, float(a),
                      predicted)
