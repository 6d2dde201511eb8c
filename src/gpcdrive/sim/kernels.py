"""Closed-loop simulation kernels (numba): the only place with hand-written time loops.

One control period k (sampling time Ts) of :func:`run_two_mass`::

    w(k)      = reference profile at k                       (profile_value)
    y(k)      = measured motor speed at t_k                  (sensors.measure_speed)
    u(k)      = controller output, limited, state updated    (ctl_step: GPC/RST or PI)
    u_d(k)    = u(k - d)                                     (act_push: dead time d periods)
    plant     : RK4 over `substeps` sub-steps, u_d held (ZOH) (integrate_period)

With the "deadtime" actuator the motor torque is k_T·u_d for the whole period, so speed
sampled at period start sees ``y/u = z^-(d+1) B/A`` — exactly the design model. With
"first_order" the current i_sq follows u_d through ``1/(1 + s τ_c)``: the current is
advanced exactly (exponential) and RK4 evaluates the torque at its stage times, so the
mechanics stay 4th-order accurate.

Reusable pieces for other plant kernels (e.g. the induction-machine kernel): ``profile_value``,
``ctl_init`` / ``ctl_step`` (controller dispatch), ``act_*`` (dead time / current lag),
``rk4_period`` / ``integrate_period`` (two-mass mechanics with the motor angle).
Every array argument is mutated in place; callers pass copies.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gpcdrive.control import kernels as ck
from gpcdrive.control.pi import pi_init, pi_step
from gpcdrive.sim.mechanics import (
    MFC_D,
    MFC_L,
    MFV_D,
    MFV_L,
    MJ_DRIVE,
    MJ_LOAD,
    MW_EPS,
    friction,
    shaft_torque,
)
from gpcdrive.sim.sensors import measure_speed, sensor_init

# controller kinds
CTL_GPC = 0
CTL_PI = 1

# actuator: parameters [k_T, d, mode, tau_c], state [i_sq, head, buf_0 .. buf_{d-1}]
ACT_KT, ACT_D, ACT_MODE, ACT_TAU = range(4)
ACT_DEADTIME = 0
ACT_FIRST_ORDER = 1
AS_I = 0
AS_HEAD = 1
AS_BUF = 2

# recorded signals (rows of the output array), all at the sampling instants t_k = k Ts;
# i_sq is the q current held over period k ("deadtime") or the lagged current at t_k
(SIG_W_REF, SIG_W_DRIVE, SIG_W_LOAD, SIG_W_MEAS, SIG_M_SHAFT, SIG_I_SQ_REF, SIG_TWIST,
 SIG_I_SQ, SIG_M_LOAD) = range(9)
N_SIG = 9
SIGNAL_NAMES = ("w_ref", "w_drive", "w_load", "w_meas", "M_shaft", "i_sq_ref", "twist",
                "i_sq", "M_load")


def act_pack(k_T: float, dead_time: int, first_order: bool,
             bandwidth_hz: float = 500.0) -> np.ndarray:
    """Actuator parameters: torque constant (Nm/A), dead time (periods), current-loop lag."""
    tau = 1.0 / (2.0 * math.pi * bandwidth_hz) if first_order else 0.0
    mode = ACT_FIRST_ORDER if first_order else ACT_DEADTIME
    return np.array([k_T, dead_time, mode, tau], dtype=np.float64)


def act_state_size(ap: np.ndarray) -> int:
    """Length of the actuator state array."""
    return AS_BUF + int(ap[ACT_D])


@njit(cache=True)
def act_init(ap, ast, u0):
    """Steady state: current and the whole dead-time line at u0 (A)."""
    ast[:] = u0
    ast[AS_HEAD] = 0.0


@njit(cache=True)
def act_push(ap, ast, u):
    """Enter u(k) into the dead-time line; returns u(k - d), the reference applied now (A)."""
    d = int(ap[ACT_D])
    if d == 0:
        return u
    h = int(ast[AS_HEAD])
    out = ast[AS_BUF + h]
    ast[AS_BUF + h] = u
    ast[AS_HEAD] = float((h + 1) % d)
    return out


@njit(cache=True)
def act_stage_torques(ap, ast, u_d, h):
    """Motor torque (Nm) at the RK4 stage times 0, h/2, h of a sub-step; advances i_sq."""
    kT = ap[ACT_KT]
    if ap[ACT_MODE] == ACT_DEADTIME:
        ast[AS_I] = u_d
        m = kT * u_d
        return m, m, m
    i0 = ast[AS_I]
    e_half = math.exp(-0.5 * h / ap[ACT_TAU])
    e_full = e_half * e_half
    dev = i0 - u_d
    ast[AS_I] = u_d + dev * e_full
    return kT * i0, kT * (u_d + dev * e_half), kT * (u_d + dev * e_full)


@njit(cache=True, inline="always")
def mech_deriv(w_d, w_l, theta, M_motor, M_load, mp, inv_J_drive, inv_J_load):
    """Scalar form of :func:`gpcdrive.sim.mechanics.two_mass_deriv` (same shaft_torque and
    friction functions; friction skipped where its coefficients are zero): returns
    (dw_drive/dt, dw_load/dt, dtheta/dt). ``inv_J_*`` = 1/J (1/(kg m²))."""
    dw = w_d - w_l
    ms = shaft_torque(theta, dw, mp)
    acc_d = M_motor - ms
    acc_l = ms - M_load
    if mp[MFC_D] != 0.0 or mp[MFV_D] != 0.0:
        acc_d -= friction(w_d, mp[MFC_D], mp[MFV_D], mp[MW_EPS])
    if mp[MFC_L] != 0.0 or mp[MFV_L] != 0.0:
        acc_l -= friction(w_l, mp[MFC_L], mp[MFV_L], mp[MW_EPS])
    return acc_d * inv_J_drive, acc_l * inv_J_load, dw


@njit(cache=True, inline="always")
def rk4_scalar(w_d, w_l, th, M_a, M_b, M_c, M_load, mp, h):
    """One RK4 step (h, s) on scalars; motor torque M_a, M_b, M_c at 0, h/2, h.

    Returns the new (w_drive, w_load, theta) and the motor-angle increment Δphi (rad) that RK4
    gives for the augmented state (phi' = w_drive): ``h·w + h²/6·(k1 + k2 + k3)``.
    """
    ijd = 1.0 / mp[MJ_DRIVE]
    ijl = 1.0 / mp[MJ_LOAD]
    a1, b1, c1 = mech_deriv(w_d, w_l, th, M_a, M_load, mp, ijd, ijl)
    hh = 0.5 * h
    a2, b2, c2 = mech_deriv(w_d + hh * a1, w_l + hh * b1, th + hh * c1, M_b, M_load, mp,
                            ijd, ijl)
    a3, b3, c3 = mech_deriv(w_d + hh * a2, w_l + hh * b2, th + hh * c2, M_b, M_load, mp,
                            ijd, ijl)
    a4, b4, c4 = mech_deriv(w_d + h * a3, w_l + h * b3, th + h * c3, M_c, M_load, mp, ijd, ijl)
    h6 = h / 6.0
    dphi = h * w_d + h * h6 * (a1 + a2 + a3)
    return (w_d + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            w_l + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            th + h6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4), dphi)


@njit(cache=True)
def rk4_period(x, M_a, M_b, M_c, M_load, mp, h):
    """Array form of :func:`rk4_scalar`: advances ``x`` in place, returns Δphi (rad)."""
    w_d, w_l, th, dphi = rk4_scalar(x[0], x[1], x[2], M_a, M_b, M_c, M_load, mp, h)
    x[0] = w_d
    x[1] = w_l
    x[2] = th
    return dphi


@njit(cache=True)
def integrate_period(x, ap, ast, u_d, M_load, mp, Ts, substeps):
    """Advance the mechanics one control period with current reference u_d held; returns Δphi."""
    h = Ts / substeps
    dphi = 0.0
    w_d, w_l, th = x[0], x[1], x[2]
    if ap[ACT_MODE] == ACT_DEADTIME:
        ast[AS_I] = u_d
        m = ap[ACT_KT] * u_d
        for _ in range(substeps):
            w_d, w_l, th, dp = rk4_scalar(w_d, w_l, th, m, m, m, M_load, mp, h)
            dphi += dp
    else:
        for _ in range(substeps):
            m_a, m_b, m_c = act_stage_torques(ap, ast, u_d, h)
            w_d, w_l, th, dp = rk4_scalar(w_d, w_l, th, m_a, m_b, m_c, M_load, mp, h)
            dphi += dp
    x[0] = w_d
    x[1] = w_l
    x[2] = th
    return dphi


@njit(cache=True)
def profile_value(k_idx, values, v0, k):
    """Piecewise-constant profile: v0 before the first entry, then values[j] from k_idx[j]."""
    v = v0
    for j in range(k_idx.size):
        if k >= k_idx[j]:
            v = values[j]
        else:
            break
    return v


@njit(cache=True)
def ctl_init(kind, coef, cstate, y0, u0, u_lo, u_hi):
    """Bumpless start of the controller of ``kind`` (CTL_GPC: RST kernel, CTL_PI: PI kernel)."""
    if kind == CTL_GPC:
        ck.rst_init(coef, cstate, y0, u0, u_lo, u_hi)
    else:
        pi_init(coef, cstate, y0, u0, u_lo, u_hi)


@njit(cache=True)
def ctl_step(kind, coef, cstate, y, w):
    """One period of the controller of ``kind``: compute, limit, update; returns u (A)."""
    if kind == CTL_GPC:
        return ck.rst_step(coef, cstate, y, w)
    return pi_step(coef, cstate, y, w)


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]  # _nrt: private, not in stubs
def run_two_mass(n_steps, substeps, Ts, mp, ap, sp, kind, coef, cstate, ref_k, ref_v, w0,
                 load_k, load_v, M_load0, x, phi, rng, exc, out, ss, ast):
    """Closed loop over n_steps periods; fills ``out[N_SIG, n_steps]`` (see SIGNAL_NAMES).

    ``x`` = [w_drive, w_load, twist] initial state (mutated: final state on return), ``phi``
    initial motor angle (rad), ``cstate`` an initialised controller state (mutated), ``rng`` the
    sensor generator state, ``ss`` / ``ast`` scratch arrays for the sensor state
    (SENSOR_STATE_SIZE) and the actuator state (:func:`act_state_size`). The actuator starts in
    steady state at the controller's u(t-1). Returns the final motor angle.

    ``exc`` (A): excitation added to the speed controller's output in periods
    ``k < exc.size``, the sum limited to the controller's limits (identification experiments;
    an empty array leaves the loop unchanged). The controller itself is updated with its own
    output, so it sees the excitation only through the plant.

    Compiled without numba's reference counting (``_nrt=False``, hence no allocation inside):
    the atomic incref/decref of every array passed to the building blocks cost ~90 % of the
    run time (measured 1450 → 120 ns per period at 10 sub-steps).
    """
    sensor_init(sp, ss, phi, x[0])
    act_init(ap, ast, cstate[ck.U_PREV])
    j_ref = 0
    j_load = 0
    w_ref = w0
    m_load = M_load0
    for k in range(n_steps):
        while j_ref < ref_k.size and k >= ref_k[j_ref]:  # == profile_value, O(1) per step
            w_ref = ref_v[j_ref]
            j_ref += 1
        while j_load < load_k.size and k >= load_k[j_load]:
            m_load = load_v[j_load]
            j_load += 1
        y = measure_speed(sp, ss, rng, x[0], phi)
        u = ctl_step(kind, coef, cstate, y, w_ref)
        if k < exc.size:
            u = ck.clip(u + exc[k], cstate[ck.U_LO], cstate[ck.U_HI])
        out[SIG_W_REF, k] = w_ref
        out[SIG_W_DRIVE, k] = x[0]
        out[SIG_W_LOAD, k] = x[1]
        out[SIG_W_MEAS, k] = y
        out[SIG_M_SHAFT, k] = shaft_torque(x[2], x[0] - x[1], mp)
        out[SIG_I_SQ_REF, k] = u
        out[SIG_TWIST, k] = x[2]
        u_d = act_push(ap, ast, u)
        out[SIG_I_SQ, k] = u_d if ap[ACT_MODE] == ACT_DEADTIME else ast[AS_I]
        out[SIG_M_LOAD, k] = m_load
        phi += integrate_period(x, ap, ast, u_d, m_load, mp, Ts, substeps)
    return phi
