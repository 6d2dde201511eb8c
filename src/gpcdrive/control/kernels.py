"""Numba kernels of the runtime controllers: one implementation for Python and for simulation.

Each controller keeps its whole running state in one float64 array, so that the simulation
kernels of :mod:`gpcdrive.sim` call exactly these functions inside their time loops and the
Python classes of :mod:`gpcdrive.control.rst` call them once per control period.

Every controller splits a period into ``compute`` (the requested output from the measurement)
and ``update`` (the realised, possibly limited, output). ``step`` does both with the
a-posteriori limitation network of eq. (11): the output is clipped to [u_lo, u_hi] and the
*clipped* increment enters the controller's Δu history.

A non-finite measurement or reference, or one beyond the plausibility bound ``y_max``
(|y| > y_max or |w| > y_max, rad/s), freezes the state and holds the last output; the fault
flag is set (sticky until reset) and the fault counter incremented. The realised output passed
to ``update`` is clamped to [u_lo, u_hi] before it enters the state. With bounded inputs and a
bounded realised output every state entry is bounded (see :func:`gpcdrive.control.rst.
state_bound`), so the state update cannot overflow and no glitch can lock the controller up:
after any glitch it is back on its normal recursion, and the effect of a plausible (in-bound)
glitch decays with the roots of T (docs/codegen.md, "Glitches and recovery").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---- common header of a controller state array -------------------------------------------
U_PREV = 0  # realised output u(t-1)
V_PEND = 1  # computed increment of the pending period
PENDING = 2  # 0: none, 1: computed, 2: hold (fault)
U_LO = 3
U_HI = 4
FAULT = 5  # sticky fault flag (0/1)
FAULT_COUNT = 6
Y_PEND = 7
W_PEND = 8
HEADER = 9

# Default plausibility bound on |y| and |w| (rad/s) where no drive data is at hand
# (≈ 95,000 rpm: above any drive this controller is meant for, far below overflow).
Y_MAX_DEFAULT = 1.0e4

# ---- RST ---------------------------------------------------------------------------------
# coefficient array: [nt, nG, nS, nTt, gT1, y_max, T_1..T_nt, Gamma_0.., St_0.., gTt_0..]
# state array: header, y_prev, w_prev, v_hist[nt], a_hist[nG], dy_hist[nS], dw_hist[nTt]
RST_Y_PREV = HEADER
RST_W_PREV = HEADER + 1
RST_HIST = HEADER + 2


def rst_pack(gT1: float, T: np.ndarray, Gamma: np.ndarray, St: np.ndarray, gTt: np.ndarray,
             y_max: float = Y_MAX_DEFAULT) -> np.ndarray:
    """Coefficient array of the RST kernel (see module docstring); ``y_max`` is the
    plausibility bound on |y| and |w| (rad/s)."""
    nt = T.size - 1
    head = np.array([nt, Gamma.size, St.size, gTt.size, gT1, y_max], dtype=np.float64)
    return np.concatenate([head, T[1:], Gamma, St, gTt]).astype(np.float64)


def rst_state_size(coef: np.ndarray) -> int:
    """Length of the state array for ``coef``."""
    return RST_HIST + int(coef[0]) + int(coef[1]) + int(coef[2]) + int(coef[3])


@njit(cache=True)
def rst_init(coef, state, y0, u0, u_lo, u_hi):
    """Bumpless start: steady state at speed y0 (reference y0) with output u0."""
    state[:] = 0.0
    state[U_PREV] = u0
    state[U_LO] = u_lo
    state[U_HI] = u_hi
    state[RST_Y_PREV] = y0
    state[RST_W_PREV] = y0


@njit(cache=True)
def rst_compute(coef, state, y, w):
    """Requested output u(t) = u(t-1) + v(t) (not limited)."""
    y_max = coef[5]
    # written so that NaN fails the test too
    if not (abs(y) <= y_max and abs(w) <= y_max):
        state[PENDING] = 2.0
        return state[U_PREV]
    nt = int(coef[0])
    nG = int(coef[1])
    nS = int(coef[2])
    nTt = int(coef[3])
    gT1 = coef[4]
    ct = 6
    cg = ct + nt
    cs = cg + nG
    cw = cs + nS
    sv = RST_HIST
    sa = sv + nt
    sy = sa + nG
    sw = sy + nS
    dy = y - state[RST_Y_PREV]
    dw = w - state[RST_W_PREV]
    v = gT1 * (w - y)
    if nS > 0:
        v -= coef[cs] * dy
        for i in range(1, nS):
            v -= coef[cs + i] * state[sy + i - 1]
    if nTt > 0:
        v += coef[cw] * dw
        for i in range(1, nTt):
            v += coef[cw + i] * state[sw + i - 1]
    for i in range(nt):
        v -= coef[ct + i] * state[sv + i]
    for i in range(nG):
        v -= coef[cg + i] * state[sa + i]
    if not math.isfinite(v):
        state[PENDING] = 2.0
        return state[U_PREV]
    state[V_PEND] = v
    state[Y_PEND] = y
    state[W_PEND] = w
    state[PENDING] = 1.0
    return state[U_PREV] + v


@njit(cache=True)
def _push(state, start, n, value):
    for i in range(n - 1, 0, -1):
        state[start + i] = state[start + i - 1]
    if n > 0:
        state[start] = value


@njit(cache=True)
def _hold_or_check(state, u_real):
    """Shared part of ``update``: returns True when the period is to be recorded."""
    pend = state[PENDING]
    state[PENDING] = 0.0
    if pend == 2.0 or not math.isfinite(u_real):
        state[FAULT] = 1.0
        state[FAULT_COUNT] += 1.0
        return False
    return pend == 1.0


@njit(cache=True)
def rst_update(coef, state, u_real):
    """Record the realised output u_real of the pending period (limitation network)."""
    if not _hold_or_check(state, u_real):
        return
    u_real = clip(u_real, state[U_LO], state[U_HI])
    nt = int(coef[0])
    nG = int(coef[1])
    nS = int(coef[2])
    nTt = int(coef[3])
    sv = RST_HIST
    sa = sv + nt
    sy = sa + nG
    sw = sy + nS
    y = state[Y_PEND]
    w = state[W_PEND]
    _push(state, sv, nt, state[V_PEND])
    _push(state, sa, nG, u_real - state[U_PREV])
    _push(state, sy, nS, y - state[RST_Y_PREV])
    _push(state, sw, nTt, w - state[RST_W_PREV])
    state[RST_Y_PREV] = y
    state[RST_W_PREV] = w
    state[U_PREV] = u_real


@njit(cache=True)
def clip(u, lo, hi):
    """Limit u to [lo, hi]."""
    if u > hi:
        return hi
    if u < lo:
        return lo
    return u


@njit(cache=True)
def rst_step(coef, state, y, w):
    """One control period of the RST controller with the limitation network; returns u(t)."""
    u = clip(rst_compute(coef, state, y, w), state[U_LO], state[U_HI])
    rst_update(coef, state, u)
    return u


# ---- the paper's literal time-domain law (free response evaluated every period) ------------
# state: header, yf_pend, y_max, yf_hist[Ly], af_hist[La]
TD_YF_PEND = HEADER
TD_Y_MAX = HEADER + 1
TD_HIST = HEADER + 2


@njit(cache=True)
def td_init(T, F, Gm, state, y0, u0, u_lo, u_hi, y_max=Y_MAX_DEFAULT):
    """Steady state at speed y0 with output u0: y_f = y0 / T(1), Δu_f = 0; ``y_max`` the
    plausibility bound on |y| and |w| (rad/s)."""
    state[:] = 0.0
    state[U_PREV] = u0
    state[U_LO] = u_lo
    state[U_HI] = u_hi
    state[TD_Y_MAX] = y_max
    T1 = 0.0
    for i in range(T.size):
        T1 += T[i]
    Ly = max(F.shape[1], T.size - 1)
    for i in range(Ly):
        state[TD_HIST + i] = y0 / T1


@njit(cache=True)
def td_compute(K, F, Gm, T, state, y, w):
    """Requested output of the literal law u(t) = u(t-1) + Kᵀ(w - f), f = F y_f + Γ Δu_f."""
    y_max = state[TD_Y_MAX]
    if not (abs(y) <= y_max and abs(w) <= y_max):
        state[PENDING] = 2.0
        return state[U_PREV]
    nt = T.size - 1
    nF = F.shape[1]
    nG = Gm.shape[1]
    Ly = max(nF, nt)
    sy = TD_HIST
    sa = TD_HIST + Ly
    yf = y
    for i in range(1, nt + 1):
        yf -= T[i] * state[sy + i - 1]
    v = 0.0
    for j in range(K.size):
        f = F[j, 0] * yf
        for k in range(1, nF):
            f += F[j, k] * state[sy + k - 1]
        for k in range(nG):
            f += Gm[j, k] * state[sa + k]
        v += K[j] * (w - f)
    if not math.isfinite(v):
        state[PENDING] = 2.0
        return state[U_PREV]
    state[V_PEND] = v
    state[TD_YF_PEND] = yf
    state[PENDING] = 1.0
    return state[U_PREV] + v


@njit(cache=True)
def td_update(F, Gm, T, state, u_real):
    """Record the realised output: its increment, T-filtered, enters Δu_f (eq. 11)."""
    if not _hold_or_check(state, u_real):
        return
    u_real = clip(u_real, state[U_LO], state[U_HI])
    nt = T.size - 1
    nF = F.shape[1]
    nG = Gm.shape[1]
    Ly = max(nF, nt)
    La = max(nG, nt)
    sy = TD_HIST
    sa = TD_HIST + Ly
    af = u_real - state[U_PREV]
    for i in range(1, nt + 1):
        af -= T[i] * state[sa + i - 1]
    _push(state, sy, Ly, state[TD_YF_PEND])
    _push(state, sa, La, af)
    state[U_PREV] = u_real


@njit(cache=True)
def td_step(K, F, Gm, T, state, y, w):
    """One control period of the literal law with the limitation network; returns u(t)."""
    u = clip(td_compute(K, F, Gm, T, state, y, w), state[U_LO], state[U_HI])
    td_update(F, Gm, T, state, u)
    return u


def td_state_size(F: np.ndarray, Gm: np.ndarray, T: np.ndarray) -> int:
    """Length of the state array of the literal law."""
    nt = T.size - 1
    return TD_HIST + max(F.shape[1], nt) + max(Gm.shape[1], nt)
