"""Rotor-flux-oriented control (R-FOC, paper Fig. 2b): numba kernel functions + a Python wrapper.

One control period (sampling instant t_k), in this order::

    foc_measure   i_αβ, ω_m → Park transform with the estimated flux angle θ̂ → i_sd, i_sq;
                  estimated flux-frame speed ω̂_s = p ω_m + R̂_r k̂_r i_sq / |ψ̂|
    foc_flux      I-P flux controller  Ψ*, |ψ̂| → i_sd* ∈ [0, i_S,max], and the q-limit
                  i_sq,lim = min(i_q,max, sqrt(i_S,max² - i_sd*²))   (total current limit)
    (speed loop)  the GPC computes i_sq* with ±i_sq,lim as its limitation network
    foc_current   PI d/q current controllers + decoupling → u_dq*, limited to the circle
                  |u| <= U_DC/√3 (linear SVPWM range), anti-windup by the realised voltage,
                  inverse Park at θ̂ + (n_delay + ½) ω̂_s T_s (PWM-delay compensation) → u_αβ*
    foc_estimate  current-model rotor-flux estimator, stationary frame, exact for a rotor-frame
                  current held over the period:  ψ̂ ← e^{j p ω_m T_s}(a ψ̂ + (1 - a) L̂_m i_s),
                  a = exp(-T_s/τ̂_r)

The controller carries its own copy of the machine parameters (the "hat" values), so a parameter
mismatch between estimator/decoupling and the simulated machine can be studied.

Current-loop tuning (discrete, delay-aware): per axis the decoupled plant sampled at T_s with a
PWM delay of n periods is ``i(k+1) = a i(k) + β u(k-n)``, ``a = exp(-T_s R̂_σ/L̂_σ)``,
``β = (1 - a)/R̂_σ``. The PI zero cancels the plant pole (``K_i T_s = K_p (1 - a)``) and the
closed current loop is ``H(z) = g / (z^n (z - 1) + g)`` with ``g = β K_p``; ``g`` is chosen so
that |H| = 1/√2 at the designed bandwidth (:func:`current_loop_gain`). For n = 1 (default),
``H = g/(z² - z + g)``: up to g = 1/4 (219 Hz at 3 kHz) both poles are real, no overshoot, so
the stator current stays within its reference's magnitude; the default 200 Hz gives
g = 0.237. (A continuous IMC tuning K_p = α L̂_σ with the
same delay overshoots by 14 % at α = 2π·200 Hz.)

Flux controller: I-P form (proportional part on the estimated flux only, so the reference
response has no zero), ``i_sd* = x_i - K_p |ψ̂|``, ``x_i ← x_i + T_s K_i (Ψ* - |ψ̂|)``, with
both closed-loop poles of ``ψ = L_m/(1 + s τ_r) i_sd`` at ``-α_ψ``:
``K_p = (2 α_ψ τ̂_r - 1)/L̂_m``, ``K_i = α_ψ² τ̂_r / L̂_m``; the reference response is
``α_ψ²/(s + α_ψ)²``. (A pole-cancelling PI would leave the slow rotor pole τ_r in every
response that starts from a saturated or mismatched state, e.g. magnetisation.)
PI integrators are forward-Euler, ``x_i ← x_i + T_s K_i e + (u_realised - u_requested)`` (the
realised-output anti-windup; the same "update with the limited value" rule as eq. 11).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gpcdrive.control.foc_settings import FOCSettings  # noqa: F401  (re-exported)
from gpcdrive.errors import ParameterError
from gpcdrive.plant.induction import InductionMachineParams
from gpcdrive.validate import check_positive

# ---- packed controller parameters -----------------------------------------------------------
(FP_TS, FP_P, FP_RR, FP_LM, FP_KR, FP_LSIG, FP_RSIG, FP_A_EST, FP_KP_I, FP_KI_I, FP_KP_PSI,
 FP_KI_PSI, FP_PSI_REF, FP_IS_MAX, FP_IQ_MAX, FP_U_MAX, FP_COMP, FP_DECOUPLE) = range(18)
N_FOC = 18
# ---- controller state ----------------------------------------------------------------------
(FS_PSI_A, FS_PSI_B, FS_THETA, FS_PSI, FS_W_S, FS_W_M, FS_I_A, FS_I_B, FS_I_D, FS_I_Q,
 FS_UI_D, FS_UI_Q, FS_UI_PSI, FS_ID_REF, FS_IQ_REF, FS_IQ_LIM, FS_U_D, FS_U_Q, FS_U_SAT) = range(19)
FOC_STATE_SIZE = 19


H_PEAK_MAX = 10.0 ** (0.75 / 20.0)
"""Largest resonance peak of the designed current loop accepted (0.75 dB; g = 0.4 for n = 1)."""


def _gain_at(theta: float, n_delay: int) -> float:
    z = complex(math.cos(theta), math.sin(theta))
    w = z**n_delay * (z - 1.0)
    return w.real + math.sqrt(w.real**2 + abs(w) ** 2)


def current_loop_peak(g: float, n_delay: int = 1) -> float:
    """max |H(e^{jθ})| over the unit circle (inf if H is unstable)."""
    den = np.zeros(n_delay + 2)
    den[0], den[1], den[-1] = 1.0, -1.0, den[-1] + g
    if np.max(np.abs(np.roots(den))) >= 1.0:
        return math.inf
    z = np.exp(1j * np.linspace(0.0, math.pi, 4097))
    return float(np.max(np.abs(current_loop_response(g, z, n_delay))))


def current_loop_gain(bandwidth_hz: float, Ts: float, n_delay: int = 1) -> float:
    """Gain g of ``H(z) = g/(z^n (z - 1) + g)`` with |H(e^{jωT_s})| = 1/√2 at
    ω = 2π bandwidth_hz (n = PWM delay in periods).

    Closed form: with ``w = z^n (z - 1)``, ``z = e^{jθ}``, ``θ = ω T_s``, ``2 g² = |w + g|²``
    gives ``g = Re w + sqrt(Re(w)² + |w|²)``. Raises :class:`ParameterError` if the loop would
    peak above :data:`H_PEAK_MAX`.
    """
    th = 2.0 * math.pi * check_positive("drive.current_bandwidth_hz", bandwidth_hz) * Ts
    g = _gain_at(th, n_delay) if th < math.pi else math.inf
    if not current_loop_peak(g, n_delay) <= H_PEAK_MAX:
        f_max = max_current_bandwidth_hz(Ts, n_delay)
        raise ParameterError("drive.current_bandwidth_hz", bandwidth_hz,
                             f"a number > 0 and <= {f_max:.4g} Hz at Ts = {Ts:.4g} s and "
                             f"pwm_delay = {n_delay} (current-loop peak <= 0.75 dB)")
    return g


def max_current_bandwidth_hz(Ts: float, n_delay: int = 1) -> float:
    """Largest designable bandwidth (Hz): bisection on θ for the peak limit."""
    lo, hi = 1e-6, math.pi * 0.999
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if current_loop_peak(_gain_at(mid, n_delay), n_delay) <= H_PEAK_MAX \
            else (lo, mid)
    return lo / (2.0 * math.pi * Ts)


def current_loop_response(g: float, z: np.ndarray, n_delay: int = 1) -> np.ndarray:
    """Designed closed current loop ``H(z) = g / (z^n (z - 1) + g)`` (i_dq / i_dq*) at z."""
    return g / (z**n_delay * (z - 1.0) + g)


def pack_foc(est: InductionMachineParams, s: FOCSettings, Ts: float) -> np.ndarray:
    """Packed parameter array of the FOC kernels from the controller's machine parameters."""
    Ts = check_positive("Ts", Ts)
    g = current_loop_gain(s.current_bandwidth_hz, Ts, s.pwm_delay)
    a_i = math.exp(-Ts * est.R_sigma / est.L_sigma)
    kp_i = g * est.R_sigma / (1.0 - a_i)  # g / β
    a_p = 2.0 * math.pi * s.flux_bandwidth_hz
    fp = np.zeros(N_FOC)
    fp[FP_TS] = Ts
    fp[FP_P] = est.pole_pairs
    fp[FP_RR] = est.R_r
    fp[FP_LM] = est.L_m
    fp[FP_KR] = est.k_r
    fp[FP_LSIG] = est.L_sigma
    fp[FP_RSIG] = est.R_sigma
    fp[FP_A_EST] = math.exp(-Ts / est.tau_r)
    fp[FP_KP_I] = kp_i
    fp[FP_KI_I] = kp_i * (1.0 - a_i) / Ts
    fp[FP_KP_PSI] = max(0.0, (2.0 * a_p * est.tau_r - 1.0) / est.L_m)
    fp[FP_KI_PSI] = a_p * a_p * est.tau_r / est.L_m
    fp[FP_PSI_REF] = s.psi_ref
    fp[FP_IS_MAX] = s.i_s_max
    fp[FP_IQ_MAX] = s.i_s_max if s.i_q_max is None else min(s.i_q_max, s.i_s_max)
    fp[FP_U_MAX] = s.U_max
    fp[FP_COMP] = (s.pwm_delay + 0.5) * Ts if s.delay_compensation else 0.0
    fp[FP_DECOUPLE] = 1.0 if s.decoupling else 0.0
    return fp


# ---- kernel functions -----------------------------------------------------------------------


@njit(cache=True)
def foc_measure(fp: np.ndarray, st: np.ndarray, i_a: float, i_b: float, w_m: float) -> None:
    """Sample currents (A) and speed (rad/s): Park transform, flux angle and frame speed."""
    st[FS_I_A] = i_a
    st[FS_I_B] = i_b
    st[FS_W_M] = w_m
    pa = st[FS_PSI_A]
    pb = st[FS_PSI_B]
    psi = math.sqrt(pa * pa + pb * pb)
    th = math.atan2(pb, pa)
    c = math.cos(th)
    s = math.sin(th)
    i_d = c * i_a + s * i_b
    i_q = -s * i_a + c * i_b
    st[FS_THETA] = th
    st[FS_PSI] = psi
    st[FS_I_D] = i_d
    st[FS_I_Q] = i_q
    psi_min = 1e-3 * fp[FP_PSI_REF]
    w_slip = fp[FP_RR] * fp[FP_KR] * i_q / psi if psi > psi_min else 0.0
    st[FS_W_S] = fp[FP_P] * w_m + w_slip


@njit(cache=True)
def foc_flux(fp: np.ndarray, st: np.ndarray) -> float:
    """I-P flux controller → i_sd* (A); returns the q-current limit i_sq,lim (A)."""
    i_max = fp[FP_IS_MAX]
    e = fp[FP_PSI_REF] - st[FS_PSI]
    req = st[FS_UI_PSI] - fp[FP_KP_PSI] * st[FS_PSI]
    lim = req
    if lim > i_max:
        lim = i_max
    elif lim < 0.0:
        lim = 0.0
    st[FS_UI_PSI] += fp[FP_TS] * fp[FP_KI_PSI] * e + (lim - req)
    st[FS_ID_REF] = lim
    r = i_max * i_max - lim * lim
    iq = math.sqrt(r) if r > 0.0 else 0.0
    if iq > fp[FP_IQ_MAX]:
        iq = fp[FP_IQ_MAX]
    st[FS_IQ_LIM] = iq
    return iq


@njit(cache=True)
def foc_feedforward(fp: np.ndarray, st: np.ndarray) -> tuple[float, float]:
    """Decoupling voltages (ff_d, ff_q) (V) at the last measured state (for initialisation)."""
    if fp[FP_DECOUPLE] == 0.0:
        return 0.0, 0.0
    w_s = st[FS_W_S]
    lsig = fp[FP_LSIG]
    ff_d = -w_s * lsig * st[FS_I_Q] - fp[FP_KR] * fp[FP_RR] * fp[FP_KR] / fp[FP_LM] * st[FS_PSI]
    ff_q = w_s * lsig * st[FS_I_D] + fp[FP_KR] * fp[FP_P] * st[FS_W_M] * st[FS_PSI]
    return ff_d, ff_q


@njit(cache=True)
def foc_current(fp: np.ndarray, st: np.ndarray, i_sq_ref: float, u_out: np.ndarray) -> None:
    """PI current control with decoupling → stator-voltage reference u_out = (u_α*, u_β*) (V).

    ``i_sq_ref`` is limited to ±i_sq,lim of :func:`foc_flux` (normally already done by the speed
    controller's limitation network).
    """
    lim_q = st[FS_IQ_LIM]
    iq_ref = i_sq_ref
    if iq_ref > lim_q:
        iq_ref = lim_q
    elif iq_ref < -lim_q:
        iq_ref = -lim_q
    st[FS_IQ_REF] = iq_ref
    e_d = st[FS_ID_REF] - st[FS_I_D]
    e_q = iq_ref - st[FS_I_Q]
    ff_d, ff_q = foc_feedforward(fp, st)
    kp = fp[FP_KP_I]
    u_d = kp * e_d + st[FS_UI_D] + ff_d
    u_q = kp * e_q + st[FS_UI_Q] + ff_q
    mag = math.sqrt(u_d * u_d + u_q * u_q)
    ul_d = u_d
    ul_q = u_q
    sat = 0.0
    if mag > fp[FP_U_MAX]:
        k = fp[FP_U_MAX] / mag
        ul_d = u_d * k
        ul_q = u_q * k
        sat = 1.0
    ki_ts = fp[FP_TS] * fp[FP_KI_I]
    st[FS_UI_D] += ki_ts * e_d + (ul_d - u_d)
    st[FS_UI_Q] += ki_ts * e_q + (ul_q - u_q)
    st[FS_U_D] = ul_d
    st[FS_U_Q] = ul_q
    st[FS_U_SAT] = sat
    th = st[FS_THETA] + fp[FP_COMP] * st[FS_W_S]
    c = math.cos(th)
    s = math.sin(th)
    u_out[0] = c * ul_d - s * ul_q
    u_out[1] = s * ul_d + c * ul_q


@njit(cache=True)
def foc_estimate(fp: np.ndarray, st: np.ndarray) -> None:
    """Current-model rotor-flux estimator: advance ψ̂ to the next sampling instant."""
    a = fp[FP_A_EST]
    b = (1.0 - a) * fp[FP_LM]
    pa = a * st[FS_PSI_A] + b * st[FS_I_A]
    pb = a * st[FS_PSI_B] + b * st[FS_I_B]
    ang = fp[FP_P] * st[FS_W_M] * fp[FP_TS]
    c = math.cos(ang)
    s = math.sin(ang)
    st[FS_PSI_A] = c * pa - s * pb
    st[FS_PSI_B] = s * pa + c * pb


@njit(cache=True)
def foc_step(fp: np.ndarray, st: np.ndarray, i_a: float, i_b: float, w_m: float,
             i_sq_ref: float, u_out: np.ndarray) -> float:
    """One whole FOC period for a given q-current reference (A); returns i_sq,lim (A)."""
    foc_measure(fp, st, i_a, i_b, w_m)
    lim = foc_flux(fp, st)
    foc_current(fp, st, i_sq_ref, u_out)
    foc_estimate(fp, st)
    return lim


def foc_init_steady(fp: np.ndarray, st: np.ndarray, xe: np.ndarray, w_m: float,
                    u_dq: tuple[float, float], psi_hat: tuple[float, float] | None = None) -> None:
    """Bumpless start: estimator at ``psi_hat`` (default the true flux of ``xe``), integrators
    such that the controller's outputs equal the steady-state voltage ``u_dq`` (V) and the
    current ``i_sd`` of ``xe`` (A), with zero control errors."""
    st[:] = 0.0
    if psi_hat is None:
        psi_hat = (float(xe[2]), float(xe[3]))
    st[FS_PSI_A], st[FS_PSI_B] = psi_hat
    foc_measure(fp, st, float(xe[0]), float(xe[1]), float(w_m))
    ff_d, ff_q = foc_feedforward(fp, st)
    # flux loop: output i_sd (of xe) at the estimated flux
    st[FS_UI_PSI] = st[FS_I_D] + fp[FP_KP_PSI] * st[FS_PSI]
    st[FS_ID_REF] = st[FS_I_D]
    st[FS_IQ_REF] = st[FS_I_Q]
    st[FS_UI_D] = u_dq[0] - ff_d
    st[FS_UI_Q] = u_dq[1] - ff_q
    st[FS_U_D], st[FS_U_Q] = u_dq


class RFOC:
    """Python wrapper of the R-FOC kernels (one object per drive; state in :attr:`state`).

    Parameters
    ----------
    est : InductionMachineParams
        The controller's copy of the machine parameters.
    settings : FOCSettings
        Loop settings.
    Ts : float
        Control period (s).
    """

    def __init__(self, est: InductionMachineParams, settings: FOCSettings, Ts: float) -> None:
        self.est = est
        self.settings = settings
        self.params = pack_foc(est, settings, Ts)
        self.state = np.zeros(FOC_STATE_SIZE)
        self._u = np.zeros(2)

    def reset_steady(self, xe: np.ndarray, w_m: float, u_dq: tuple[float, float]) -> None:
        """Bumpless start at the electrical state ``xe`` (see :func:`foc_init_steady`)."""
        foc_init_steady(self.params, self.state, np.asarray(xe, dtype=float), w_m, u_dq)

    def step(self, i_a: float, i_b: float, w_m: float, i_sq_ref: float) -> tuple[float, float]:
        """One period: measured currents (A), speed (rad/s), q-reference (A) → u_αβ* (V)."""
        foc_step(self.params, self.state, float(i_a), float(i_b), float(w_m), float(i_sq_ref),
                 self._u)
        return float(self._u[0]), float(self._u[1])

    @property
    def theta(self) -> float:
        """Flux angle θ̂ used in the last period (rad)."""
        return float(self.state[FS_THETA])

    @property
    def psi(self) -> float:
        """Estimated rotor-flux magnitude of the last period (Vs)."""
        return float(self.state[FS_PSI])

    @property
    def i_dq(self) -> tuple[float, float]:
        """Measured (i_sd, i_sq) of the last period in estimated flux coordinates (A)."""
        return float(self.state[FS_I_D]), float(self.state[FS_I_Q])

    @property
    def i_dq_ref(self) -> tuple[float, float]:
        """Current references (i_sd*, i_sq*) of the last period (A)."""
        return float(self.state[FS_ID_REF]), float(self.state[FS_IQ_REF])

    @property
    def i_sq_limit(self) -> float:
        """q-current limit sqrt(i_S,max² - i_sd*²) (capped by i_q_max) of the last period (A)."""
        return float(self.state[FS_IQ_LIM])
