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

Tuning (:func:`tune_pi`) on the rigid-body model ``k_T / (J_total s)`` with the small time
constant ``T_sigma`` (loop delay):

* ``symmetric_optimum``: ``k_p = J / (a k_T T_sigma)``, ``T_i = a² T_sigma``, crossover
  ``1/(a T_sigma)``, phase margin ``atan(a) - atan(1/a)`` (a = 2: 36.9°).
* ``bandwidth``: both closed-loop poles of the rigid-body loop at ``-ω_b``:
  ``k_p = 2 J ω_b / k_T``, ``k_i = J ω_b² / k_T``.
* ``explicit``: ``pi.kp``, ``pi.ki`` as given.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gpcdrive.control import kernels as k
from gpcdrive.control.rst import _check_limits
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import DiscreteModel
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.validate import check_positive

# coefficient array: [k_p, k_i*Ts]
PI_KP, PI_KITS = 0, 1
# state array: header, integrator I, pending error
PI_I = k.HEADER
PI_E_PEND = k.HEADER + 1
PI_STATE_SIZE = k.HEADER + 2


def pi_pack(kp: float, ki: float, Ts: float) -> np.ndarray:
    """Coefficient array of the PI kernel: gains k_p (A per rad/s), k_i (A per rad)."""
    return np.array([kp, ki * Ts], dtype=np.float64)


@njit(cache=True)
def pi_init(coef, state, y0, u0, u_lo, u_hi):
    """Bumpless start in steady state at speed y0 (reference y0) with output u0."""
    state[:] = 0.0
    state[k.U_PREV] = u0
    state[k.U_LO] = u_lo
    state[k.U_HI] = u_hi
    state[PI_I] = u0


@njit(cache=True)
def pi_compute(coef, state, y, w):
    """Requested output (not limited) for measurement y and reference w (rad/s)."""
    if not (math.isfinite(y) and math.isfinite(w)):
        state[k.PENDING] = 2.0
        return state[k.U_PREV]
    e = w - y
    u = coef[PI_KP] * e + state[PI_I] + coef[PI_KITS] * e
    if not math.isfinite(u):
        state[k.PENDING] = 2.0
        return state[k.U_PREV]
    state[PI_E_PEND] = e
    state[k.PENDING] = 1.0
    return u


@njit(cache=True)
def pi_update(coef, state, u_real):
    """Record the realised output: the integrator tracks it (anti-windup)."""
    if not k._hold_or_check(state, u_real):
        return
    state[PI_I] = u_real - coef[PI_KP] * state[PI_E_PEND]
    state[k.U_PREV] = u_real


@njit(cache=True)
def pi_step(coef, state, y, w):
    """compute → limit → update; returns the limited output (A)."""
    u = k.clip(pi_compute(coef, state, y, w), state[k.U_LO], state[k.U_HI])
    pi_update(coef, state, u)
    return u


# ---- tuning ---------------------------------------------------------------------------------


def loop_delay_s(Ts: float, dead_time: int, current_bandwidth_hz: float | None = None) -> float:
    """Small time constant T_sigma (s): ZOH half sample + d samples dead time (+ current lag)."""
    t = (dead_time + 0.5) * Ts
    if current_bandwidth_hz is not None:
        t += 1.0 / (2.0 * math.pi * current_bandwidth_hz)
    return t


def tune_pi(plant: TwoMassParams, method: str, T_sigma_s: float, a: float = 2.0,
            bandwidth_hz: float = 5.0, kp: float | None = None,
            ki: float | None = None) -> tuple[float, float]:
    """PI gains ``(k_p [A s/rad], k_i [A/rad])`` on the rigid-body model k_T/(J_total s)."""
    J, kT = plant.J_total, plant.k_T
    if method == "symmetric_optimum":
        if not (math.isfinite(a) and a > 1.0):
            raise ParameterError("pi.a", a, "a number > 1")
        Ts_ = check_positive("T_sigma", T_sigma_s)
        kp_ = J / (a * kT * Ts_)
        return kp_, kp_ / (a * a * Ts_)
    if method == "bandwidth":
        wb = 2.0 * math.pi * check_positive("pi.bandwidth_hz", bandwidth_hz)
        return 2.0 * J * wb / kT, J * wb * wb / kT
    if method == "explicit":
        if kp is None or ki is None:
            raise ParameterError("pi.kp, pi.ki", (kp, ki),
                                 "both set (numbers >= 0, kp > 0) for pi.tuning = 'explicit'")
        return check_positive("pi.kp", kp), float(ki)
    raise ParameterError("pi.tuning", method, "'symmetric_optimum', 'bandwidth' or 'explicit'")


def pi_rst(kp: float, ki: float, model: DiscreteModel) -> RST:
    """The (unsaturated) discrete PI as an RST object, for closed-loop poles and sensitivities.

    ``R = 1``, ``S = [k_p + k_i Ts, -k_p]``, reference path equal to S (unity feedback):
    ``g = S(1) = k_i Ts``, ``T = S / g`` (not monic).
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
    """

    def __init__(self, kp: float, ki: float, Ts: float, u_max: float = 8.0,
                 u_min: float | None = None, y0: float = 0.0, u0: float = 0.0) -> None:
        self.kp = check_positive("pi.kp", kp)
        if not (math.isfinite(ki) and ki >= 0.0):
            raise ParameterError("pi.ki", ki, "a finite number >= 0 (A/rad)")
        self.ki = float(ki)
        self.Ts = check_positive("Ts", Ts)
        self.coef = pi_pack(self.kp, self.ki, self.Ts)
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
        """The unsaturated law as RST for ``model`` (sampling times must agree)."""
        model.check_timebase(self.Ts)
        return pi_rst(self.kp, self.ki, model)
