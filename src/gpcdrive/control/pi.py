"""PI speed controller: the baseline the GPC is compared against.

Discrete law (backward-Euler integrator, sampling time Ts)::

    e(k) = w(k) - y(k)
    u(k) = k_p e(k) + I(k-1) + k_i Ts e(k)          (compute: requested output)
    I(k) = u_real(k) - k_p e(k)                      (update: with the realised output)

Without saturation ``I(k) = I(k-1) + k_i Ts e(k)``; with saturation the integrator is set so
that the controller's output equals what was realised — anti-windup by the realised output,
the same principle as the limitation network of the GPC (eq. 11). In RST form (unsaturated)
``Δu(k) = (k_p + k_i Ts) e(k) - k_p e(k-1)``: R = 1, S = [k_p + k_i Ts, -k_p] (see
:func:`pi_rst`).

The kernel functions share the state header of :mod:`gpcdrive.control.kernels` (U_PREV,
U_LO, U_HI, fault flags) and its compute / update / step split, so simulation kernels
dispatch between GPC and PI with one integer (:func:`gpcdrive.sim.kernels.ctl_step`).

Optional filters (:class:`PIFilters`, off by default) — the ones industrial PI speed loops on
resonant drives use: a first-order low-pass and/or a notch on the speed feedback, and a
first-order reference prefilter. Each is a biquad (DC gain 1) run inside :func:`pi_compute`,
so the law becomes ``e(k) = w_f(k) - y_f(k)`` with the filtered signals; with every filter off
the coefficient array keeps its two entries and the kernel runs exactly the unfiltered code
(bit-identical results). :func:`pi_rst` gives the filtered law in RST form.

The settings — the tuning rule (:class:`~gpcdrive.control.pi_settings.PITuning`,
:func:`tune_pi` on the rigid-body model ``k_T / (J_total s)``) and :class:`PIFilters` — are
declared in :mod:`gpcdrive.control.pi_settings` (no numba: the configuration derives its
``[pi]`` keys from them) and re-exported here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gpcdrive import poly
from gpcdrive.control import kernels as k
from gpcdrive.control.limits import I_MAX
from gpcdrive.control.pi_settings import (  # noqa: F401  (re-exported)
    IDENTITY_BIQUAD,
    TUNINGS,
    PIFilters,
    PITuning,
    first_order_lowpass,
    loop_delay_s,
    notch_biquad,
    tune_pi,
)
from gpcdrive.control.rst import _check_limits
from gpcdrive.design.rst import RST
from gpcdrive.plant.discrete import DiscreteModel
from gpcdrive.schema import check_param
from gpcdrive.validate import check_positive

# coefficient array: [k_p, k_i*Ts] (no filters), or with filters
# [k_p, k_i*Ts, 3 biquads × (b0, b1, b2, a1, a2)]: feedback low-pass, feedback notch, prefilter
PI_KP, PI_KITS = 0, 1
PI_NBASE = 2
PI_BQ_LP, PI_BQ_NOTCH, PI_BQ_REF = 0, 1, 2
PI_NBQ = 3
# state array: header, integrator I, pending error, 3 biquads × (x1, x2, y1, y2)
PI_I = k.HEADER
PI_E_PEND = k.HEADER + 1
PI_BQ_STATE = k.HEADER + 2
PI_STATE_SIZE = k.HEADER + 2 + 4 * PI_NBQ

def pi_pack(kp: float, ki: float, Ts: float, filters: PIFilters | None = None) -> np.ndarray:
    """Coefficient array of the PI kernel: gains k_p (A per rad/s), k_i (A per rad), and the
    biquads of ``filters`` if any is active (else just ``[k_p, k_i Ts]``: the unfiltered law).
    """
    base = [kp, ki * Ts]
    if filters is None or not filters.active:
        return np.array(base, dtype=np.float64)
    bq = [c for q in filters.biquads(Ts) for c in q]
    return np.array(base + bq, dtype=np.float64)


@njit(cache=True, inline="always")
def _biquad(coef: np.ndarray, state: np.ndarray, j: int, x: float) -> float:
    """One sample of biquad j (coefficients at PI_NBASE + 5 j, state at PI_BQ_STATE + 4 j)."""
    c = PI_NBASE + 5 * j
    s = PI_BQ_STATE + 4 * j
    y = (coef[c] * x + coef[c + 1] * state[s] + coef[c + 2] * state[s + 1]
         - coef[c + 3] * state[s + 2] - coef[c + 4] * state[s + 3])
    state[s + 1] = state[s]
    state[s] = x
    state[s + 3] = state[s + 2]
    state[s + 2] = y
    return y


@njit(cache=True)
def pi_init(coef: np.ndarray, state: np.ndarray, y0: float, u0: float, u_lo: float,
            u_hi: float) -> None:
    """Bumpless start in steady state at speed y0 (reference y0) with output u0."""
    state[:] = 0.0
    state[k.U_PREV] = u0
    state[k.U_LO] = u_lo
    state[k.U_HI] = u_hi
    state[PI_I] = u0
    if coef.size > PI_NBASE:  # filters in steady state at y0 (each has DC gain 1)
        for j in range(4 * PI_NBQ):
            state[PI_BQ_STATE + j] = y0


@njit(cache=True)
def pi_compute(coef: np.ndarray, state: np.ndarray, y: float, w: float) -> float:
    """Requested output (not limited) for measurement y and reference w (rad/s)."""
    if not (math.isfinite(y) and math.isfinite(w)):
        state[k.PENDING] = 2.0
        return state[k.U_PREV]
    if coef.size > PI_NBASE:
        yf = _biquad(coef, state, PI_BQ_NOTCH, _biquad(coef, state, PI_BQ_LP, y))
        e = _biquad(coef, state, PI_BQ_REF, w) - yf
    else:
        e = w - y
    u = coef[PI_KP] * e + state[PI_I] + coef[PI_KITS] * e
    if not math.isfinite(u):
        state[k.PENDING] = 2.0
        return state[k.U_PREV]
    state[PI_E_PEND] = e
    state[k.PENDING] = 1.0
    return u


@njit(cache=True)
def pi_update(coef: np.ndarray, state: np.ndarray, u_real: float) -> None:
    """Record the realised output: the integrator tracks it (anti-windup)."""
    if not k._hold_or_check(state, u_real):
        return
    state[PI_I] = u_real - coef[PI_KP] * state[PI_E_PEND]
    state[k.U_PREV] = u_real


@njit(cache=True)
def pi_step(coef: np.ndarray, state: np.ndarray, y: float, w: float) -> float:
    """compute → limit → update; returns the limited output (A)."""
    u = k.clip(pi_compute(coef, state, y, w), state[k.U_LO], state[k.U_HI])
    pi_update(coef, state, u)
    return u


def _bq_polys(q: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) polynomials in z^-1 of a biquad, trailing zeros trimmed."""
    return poly.as_poly(np.trim_zeros(np.array(q[:3]), "b") if any(q[:3]) else [0.0]), \
        poly.as_poly(np.trim_zeros(np.array([1.0, q[3], q[4]]), "b"))


def pi_polynomials(kp: float, ki: float, Ts: float, filters: PIFilters | None = None
                   ) -> dict[str, np.ndarray]:
    """The filtered PI law as one linear difference equation (unsaturated)::

        R_f D_r Δu(k) = S_pi R_f N_r w(k) - S_pi N_f D_r y(k)

    with ``S_pi = [k_p + k_i Ts, -k_p]``, the feedback filter ``N_f / R_f`` (low-pass ·
    notch) and the prefilter ``N_r / D_r``. Returns ``{"S_pi", "N_f", "R_f", "N_r", "D_r"}``
    (ascending powers of z^-1; ``R_f``, ``D_r`` monic). Without filters all but S_pi are [1].
    """
    S_pi = np.array([kp + ki * Ts, -kp])
    one = np.array([1.0])
    if filters is None or not filters.active:
        return {"S_pi": S_pi, "N_f": one, "R_f": one, "N_r": one, "D_r": one}
    lp, notch, ref = (_bq_polys(q) for q in filters.biquads(Ts))
    return {"S_pi": S_pi, "N_f": poly.mul(lp[0], notch[0]), "R_f": poly.mul(lp[1], notch[1]),
            "N_r": ref[0], "D_r": ref[1]}


def pi_feedback_rst(kp: float, ki: float, model: DiscreteModel,
                    filters: PIFilters | None = None) -> RST:
    """The feedback part of the (filtered) PI as an RST object for the loop analysis.

    ``R = R_f`` (feedback-filter denominator), ``S = S_pi N_f`` (see :func:`pi_polynomials`),
    ``T = 1`` and ``g = S(1)``: with T = 1 the paper's T-weighted forms S_un = -T·CS,
    S_yn = T·S of :mod:`gpcdrive.analysis.sensitivity` are the standard -CS and S (the PI has
    no noise-model polynomial; its reference path is outside the loop and does not change the
    poles or the sensitivities). The closed-loop poles are those of the feedback loop.

    Examples
    --------
    >>> from gpcdrive.plant.two_mass import TwoMassParams
    >>> from gpcdrive.plant.discrete import discretize
    >>> m = discretize(TwoMassParams.kiel2010(), 1 / 3000, 1)
    >>> r = pi_feedback_rst(0.5, 10.0, m, PIFilters(lowpass_hz=300.0))
    >>> r.R.size, r.S.size  # the first-order low-pass adds a pole (R_f) but no zero
    (2, 2)
    """
    pp = pi_polynomials(kp, ki, model.Ts, filters)
    S = poly.mul(pp["S_pi"], pp["N_f"])
    return RST(R=pp["R_f"], S=S, T=np.array([1.0]), reference_gain=float(np.sum(S)),
               model=model)


def pi_rst(kp: float, ki: float, model: DiscreteModel) -> RST:
    """The (unsaturated, unfiltered) discrete PI as an RST object.

    ``R = 1``, ``S = [k_p + k_i Ts, -k_p]``, reference path equal to S (unity feedback):
    ``g = S(1) = k_i Ts``, ``T = S / g`` (not monic). For the loop analysis (and for the
    filtered PI) use :func:`pi_feedback_rst`.
    """
    kiTs = ki * model.Ts
    S = np.array([kp + kiTs, -kp])
    g = kiTs
    T = S / g if g != 0.0 else S
    return RST(R=np.array([1.0]), S=S, T=T, reference_gain=g, model=model)


class PIController:
    """PI speed controller with anti-windup by the realised output.

    Parameters
    ----------
    kp : float
        Proportional gain (A per rad/s).
    ki : float
        Integral gain (A per rad).
    Ts : float
        Sampling time (s).
    u_max, u_min : float
        Output limits (A); default symmetric ±u_max.
    y0, u0 : float
        Initial steady state: speed (rad/s) and output (A).
    filters : PIFilters, optional
        Feedback low-pass / notch and reference prefilter (default: none).

    Examples
    --------
    >>> c = PIController(kp=0.5, ki=10.0, Ts=1 / 3000, u_max=8.0, y0=40.0)
    >>> c.step(40.0, 40.0)  # in the steady state: no action
    0.0
    >>> c.step(40.0, 1e3)   # a huge error: limited to u_max
    8.0
    """

    def __init__(self, kp: float, ki: float, Ts: float, u_max: float = I_MAX.default,
                 u_min: float | None = None, y0: float = 0.0, u0: float = 0.0,
                 filters: PIFilters | None = None) -> None:
        self.kp = check_param(PITuning, "kp", kp, required=True)
        self.ki = check_param(PITuning, "ki", ki, required=True)
        self.Ts = check_positive("Ts", Ts)
        self.filters = PIFilters() if filters is None else filters
        self.coef = pi_pack(self.kp, self.ki, self.Ts, self.filters)
        self._state = np.zeros(PI_STATE_SIZE)
        self._limits = _check_limits(u_max, u_min)
        self.reset(y0, u0)

    def reset(self, y0: float = 0.0, u0: float = 0.0) -> None:
        """Bumpless (re)start at speed y0 (rad/s) with output u0 (A); clears the fault."""
        lo, hi = self._limits
        pi_init(self.coef, self._state, float(y0), min(max(float(u0), lo), hi), lo, hi)

    @property
    def state(self) -> np.ndarray:
        """The running state array (a view; for the simulation kernels)."""
        return self._state

    @property
    def u(self) -> float:
        """Last realised output (A)."""
        return float(self._state[k.U_PREV])

    @property
    def integrator(self) -> float:
        """Integrator state I (A)."""
        return float(self._state[PI_I])

    def compute(self, y: float, w: float) -> float:
        """Requested output (A), not limited."""
        return pi_compute(self.coef, self._state, y, w)

    def update(self, u_realised: float) -> None:
        """Record the output actually applied."""
        pi_update(self.coef, self._state, u_realised)

    def step(self, y: float, w: float) -> float:
        """compute → limit → update; returns the limited output (A)."""
        return pi_step(self.coef, self._state, y, w)

    def rst(self, model: DiscreteModel) -> RST:
        """The unsaturated law as RST for ``model`` (sampling times must agree); without
        filters the unity-feedback form of :func:`pi_rst`, with filters the feedback form of
        :func:`pi_feedback_rst`."""
        model.check_timebase(self.Ts)
        if self.filters.active:
            return pi_feedback_rst(self.kp, self.ki, model, self.filters)
        return pi_rst(self.kp, self.ki, model)
