"""Numba kernel of the full drive: induction machine + averaged VSI + two-mass mechanics + R-FOC
+ speed controller (GPC in RST form via ``rst_step``, the PI baseline of
:mod:`gpcdrive.control.pi`, both through ``gpcdrive.sim.kernels.ctl_step``; or an external
q-current reference).

Timing of one control period k (sampling instant t_k = k T_s)::

    sample i_αβ(t_k), the motor speed (sensor model of gpcdrive.sim.sensors)
    R-FOC: Park, flux PI → i_sd*, q-limit; speed controller → i_sq*; current PI → u_αβ*(k)
    inverter: u_αβ*(k) is applied during [t_{k+n}, t_{k+n+1}) (n = PWM delay, default 1),
              averaged VSI: the voltage vector is constant over a period and limited to U_DC/√3
              by the current controller (its anti-windup sees the limited value); or
              carrier-comparison PWM: 7 switching segments per period, same volt-seconds
    plant: ``n_sub`` RK4 sub-steps of the joint state [ω_drive, ω_load, twist, i_α, i_β, ψ_α,
           ψ_β, φ_drive] over [t_k, t_{k+1}) with the applied voltage and load torque held.

Everything recorded in row k of ``out`` refers to t_k (states) or to the period starting at t_k
(references computed at t_k, peak stator current over the period).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gpcdrive.control import foc as f
from gpcdrive.control.kernels import U_HI, U_LO, clip
from gpcdrive.plant.induction import (
    IP_INV_LSIG,
    IP_INV_TAU_R,
    IP_KR,
    IP_LM,
    IP_P,
    IP_RSIG,
    im_deriv,
    im_torque,
)
from gpcdrive.sim.kernels import CTL_GPC, CTL_PI, ctl_step, profile_value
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
    two_mass_deriv,
)
from gpcdrive.sim.sensors import measure_speed

# joint plant state: the two-mass state first (so gpcdrive.sim.mechanics.two_mass_deriv acts on
# it directly), then the machine's electrical state, then the motor angle
N_X = 8
X_WD, X_WL, X_TW, X_IA, X_IB, X_PA, X_PB, X_PHI = range(N_X)
X_ELEC = X_IA  # offset of [i_α, i_β, ψ_α, ψ_β]

# speed-controller kinds: CTL_GPC (RST kernel rst_step), CTL_PI (gpcdrive.control.pi), or
CTL_EXTERNAL = 2  # i_sq* given as an array (current-loop tests)
__all__ = ["CTL_EXTERNAL", "CTL_GPC", "CTL_PI", "N_OUT", "N_X", "OUT_NAMES", "carrier_period",
           "drive_period", "drive_rk4", "joint_deriv", "joint_deriv_array", "run_foc",
           "svpwm_segments"]

# columns of the output array
(O_W_DRIVE, O_W_LOAD, O_TWIST, O_M_SHAFT, O_M_MOTOR, O_M_LOAD, O_W_MEAS, O_W_REF, O_IQ_REF,
 O_ID_REF, O_IQ_LIM, O_I_D, O_I_Q, O_I_D_EST, O_I_Q_EST, O_I_S_PEAK, O_PSI, O_PSI_EST,
 O_THETA, O_THETA_EST, O_U_D, O_U_Q, O_U_SAT) = range(23)
N_OUT = 23
OUT_NAMES = ("w_drive", "w_load", "twist", "M_shaft", "M_motor", "M_load", "w_meas", "w_ref",
             "i_sq_ref", "i_sd_ref", "i_sq_limit", "i_sd", "i_sq", "i_sd_est", "i_sq_est",
             "i_s_peak", "psi_R", "psi_R_est", "theta", "theta_est", "u_sd", "u_sq",
             "u_saturated")
"""Names of the ``out`` columns (SI: rad/s, rad, Nm, A, Vs, rad, V; u_saturated 0/1)."""


@njit(cache=True)
def joint_deriv_array(x, u_a, u_b, M_load, ip, mp, dx):
    """Reference form of :func:`joint_deriv` on arrays (``im_deriv`` + ``two_mass_deriv``)."""
    im_deriv(x, X_ELEC, u_a, u_b, x[X_WD], ip, dx)
    two_mass_deriv(x, im_torque(x, X_ELEC, ip), M_load, mp, dx)
    dx[X_PHI] = x[X_WD]


@njit(cache=True, inline="always")
def joint_deriv(wd, wl, tw, ia, ib, pa, pb, u_a, u_b, M_load, ip, mp, inv_jd, inv_jl):
    """dx/dt of the joint state in scalars (the same equations as :func:`joint_deriv_array`,
    written out so that numba keeps everything in registers; 6x faster than the array
    calls). Shaft and friction torques are those of :mod:`gpcdrive.sim.mechanics`."""
    w_el = ip[IP_P] * wd
    a = ip[IP_INV_TAU_R]
    kr = ip[IP_KR]
    il = ip[IP_INV_LSIG]
    rs = ip[IP_RSIG]
    lm = ip[IP_LM]
    d_ia = (u_a - rs * ia + kr * (a * pa + w_el * pb)) * il
    d_ib = (u_b - rs * ib + kr * (a * pb - w_el * pa)) * il
    d_pa = a * (lm * ia - pa) - w_el * pb
    d_pb = a * (lm * ib - pb) + w_el * pa
    M = 1.5 * ip[IP_P] * kr * (pa * ib - pb * ia)
    dw = wd - wl
    ms = shaft_torque(tw, dw, mp)
    fd = friction(wd, mp[MFC_D], mp[MFV_D], mp[MW_EPS])
    fl = friction(wl, mp[MFC_L], mp[MFV_L], mp[MW_EPS])
    return (M - ms - fd) * inv_jd, (ms - M_load - fl) * inv_jl, dw, d_ia, d_ib, d_pa, d_pb


@njit(cache=True)
def drive_period(x, u_a, u_b, M_load, ip, mp, h, n_sub):
    """``n_sub`` RK4 steps of length h (s) of the joint state ``x`` (in place) with voltage and
    load torque held; returns the largest |i_s| (A) at the period start and the sub-steps."""
    inv_jd = 1.0 / mp[MJ_DRIVE]
    inv_jl = 1.0 / mp[MJ_LOAD]
    wd = x[X_WD]
    wl = x[X_WL]
    tw = x[X_TW]
    ia = x[X_IA]
    ib = x[X_IB]
    pa = x[X_PA]
    pb = x[X_PB]
    phi = x[X_PHI]
    hh = 0.5 * h
    h6 = h / 6.0
    i_pk = math.sqrt(ia * ia + ib * ib)
    for _ in range(n_sub):
        a1, b1, c1, d1, e1, f1, g1 = joint_deriv(wd, wl, tw, ia, ib, pa, pb, u_a, u_b, M_load,
                                                 ip, mp, inv_jd, inv_jl)
        a2, b2, c2, d2, e2, f2, g2 = joint_deriv(
            wd + hh * a1, wl + hh * b1, tw + hh * c1, ia + hh * d1, ib + hh * e1,
            pa + hh * f1, pb + hh * g1, u_a, u_b, M_load, ip, mp, inv_jd, inv_jl)
        a3, b3, c3, d3, e3, f3, g3 = joint_deriv(
            wd + hh * a2, wl + hh * b2, tw + hh * c2, ia + hh * d2, ib + hh * e2,
            pa + hh * f2, pb + hh * g2, u_a, u_b, M_load, ip, mp, inv_jd, inv_jl)
        a4, b4, c4, d4, e4, f4, g4 = joint_deriv(
            wd + h * a3, wl + h * b3, tw + h * c3, ia + h * d3, ib + h * e3,
            pa + h * f3, pb + h * g3, u_a, u_b, M_load, ip, mp, inv_jd, inv_jl)
        # dphi/dt = w_drive: RK4 weights of its stage values wd, wd + h/2 a1, wd + h/2 a2, wd + h a3
        phi += h6 * (6.0 * wd + h * (a1 + a2 + a3))
        wd += h6 * (a1 + 2.0 * (a2 + a3) + a4)
        wl += h6 * (b1 + 2.0 * (b2 + b3) + b4)
        tw += h6 * (c1 + 2.0 * (c2 + c3) + c4)
        ia += h6 * (d1 + 2.0 * (d2 + d3) + d4)
        ib += h6 * (e1 + 2.0 * (e2 + e3) + e4)
        pa += h6 * (f1 + 2.0 * (f2 + f3) + f4)
        pb += h6 * (g1 + 2.0 * (g2 + g3) + g4)
        i_abs = math.sqrt(ia * ia + ib * ib)
        if i_abs > i_pk:
            i_pk = i_abs
    x[X_WD] = wd
    x[X_WL] = wl
    x[X_TW] = tw
    x[X_IA] = ia
    x[X_IB] = ib
    x[X_PA] = pa
    x[X_PB] = pb
    x[X_PHI] = phi
    return i_pk


@njit(cache=True)
def drive_rk4(x, u_a, u_b, M_load, ip, mp, h):
    """One RK4 step of length h (s) of the joint state (in place)."""
    drive_period(x, u_a, u_b, M_load, ip, mp, h, 1)


SQRT3 = math.sqrt(3.0)
N_SEG = 7  # segments of one symmetric carrier period (000 | 3 edges | 111 | 3 edges | 000)


@njit(cache=True)
def svpwm_segments(u_a, u_b, U_dc, Ts, seg_t, seg_ua, seg_ub):
    """Carrier-comparison PWM of one period for the reference u_αβ (V): duty cycles by min-max
    zero-sequence injection (equivalent to SVPWM), one symmetric (centre-aligned) carrier period
    of length Ts (s) starting at its peak: phase x conducts during [(1 - d_x) Ts/2,
    (1 + d_x) Ts/2]. Writes the 7 segment durations (s) and their voltage vectors (V); returns
    their count (7). The volt-seconds equal u_αβ Ts inside the linear range |u| <= U_dc/√3
    (duty cycles are clipped to [0, 1] outside it)."""
    # phase references (inverse Clarke) and min-max injection
    va = u_a
    vb = -0.5 * u_a + 0.5 * SQRT3 * u_b
    vc = -0.5 * u_a - 0.5 * SQRT3 * u_b
    vmax = max(va, max(vb, vc))
    vmin = min(va, min(vb, vc))
    v0 = -0.5 * (vmax + vmin)
    t_on = np.empty(3)
    for j, v in enumerate((va, vb, vc)):
        d = 0.5 + (v + v0) / U_dc
        d = min(1.0, max(0.0, d))
        t_on[j] = 0.5 * (1.0 - d) * Ts
    order = np.argsort(t_on)
    edges = np.empty(N_SEG + 1)
    edges[0] = 0.0
    for j in range(3):
        edges[1 + j] = t_on[order[j]]
        edges[N_SEG - 1 - j] = Ts - t_on[order[j]]
    edges[N_SEG] = Ts
    for j in range(N_SEG):
        t0 = edges[j]
        t1 = edges[j + 1]
        seg_t[j] = t1 - t0
        tm = 0.5 * (t0 + t1)
        sa = 1.0 if t_on[0] <= tm < Ts - t_on[0] else 0.0
        sb = 1.0 if t_on[1] <= tm < Ts - t_on[1] else 0.0
        sc = 1.0 if t_on[2] <= tm < Ts - t_on[2] else 0.0
        seg_ua[j] = U_dc * (2.0 * sa - sb - sc) / 3.0
        seg_ub[j] = U_dc * (sb - sc) / SQRT3
    return N_SEG


@njit(cache=True)
def carrier_period(x, u_a, u_b, U_dc, M_load, ip, mp, Ts, n_sub, seg_t, seg_ua, seg_ub):
    """One control period with carrier-comparison PWM: each of the 7 switching segments is
    integrated with ceil(n_sub · duration / Ts) RK4 steps; returns the peak |i_s| (A)."""
    n = svpwm_segments(u_a, u_b, U_dc, Ts, seg_t, seg_ua, seg_ub)
    i_pk = 0.0
    for j in range(n):
        tau = seg_t[j]
        if tau <= 0.0:
            continue
        m = int(math.ceil(n_sub * tau / Ts - 1e-12))
        if m < 1:
            m = 1
        pk = drive_period(x, seg_ua[j], seg_ub[j], M_load, ip, mp, tau / m, m)
        if pk > i_pk:
            i_pk = pk
    return i_pk


@njit(cache=True)
def run_foc(n_steps, n_sub, x, mp, ip, fp, fs, kind, coef, cstate, sp, ss, rng, ref_k, ref_v,
            w0, load_k, load_v, M_load0, iq_ext, u_buf, U_dc, carrier, out):
    """Simulate ``n_steps`` control periods in place; fills ``out[N_OUT, n_steps]``.

    ``x`` (N_X) joint plant state, ``fs`` FOC state, ``cstate`` speed-controller state,
    ``ss``/``rng`` sensor and generator state: all initialised by the caller and mutated.
    ``kind``: ``CTL_GPC`` / ``CTL_PI`` of :mod:`gpcdrive.sim.kernels`, or ``CTL_EXTERNAL``
    (i_sq* = ``iq_ext[k]``, limited; for current-loop tests); with a speed controller a
    non-empty ``iq_ext`` is an excitation added to its output in periods ``k < iq_ext.size``
    (the sum limited; identification experiments). Reference and load torque are
    piecewise-constant profiles (``profile_value``). ``u_buf`` (n_delay, 2): voltages computed
    but not yet applied, oldest first; n_delay = 0 (a (0, 2) array): applied at once.
    ``carrier``: False — averaged inverter (voltage vector held over the period); True —
    carrier-comparison PWM with DC-link voltage ``U_dc`` (V), see :func:`carrier_period`.
    """
    Ts = fp[f.FP_TS]
    h = Ts / n_sub
    nd = u_buf.shape[0]
    head = 0
    u_new = np.zeros(2)
    seg_t = np.zeros(N_SEG)
    seg_ua = np.zeros(N_SEG)
    seg_ub = np.zeros(N_SEG)
    for k in range(n_steps):
        w_ref = profile_value(ref_k, ref_v, w0, k)
        ml = profile_value(load_k, load_v, M_load0, k)
        # ---- sampling instant t_k: sensors, R-FOC, speed controller
        w_meas = measure_speed(sp, ss, rng, x[X_WD], x[X_PHI])
        f.foc_measure(fp, fs, x[X_IA], x[X_IB], w_meas)
        iq_lim = f.foc_flux(fp, fs)
        if kind == CTL_EXTERNAL:
            iq_ref = clip(iq_ext[k], -iq_lim, iq_lim)
        else:
            cstate[U_LO] = -iq_lim
            cstate[U_HI] = iq_lim
            iq_ref = ctl_step(kind, coef, cstate, w_meas, w_ref)
            if k < iq_ext.size:  # excitation added to the speed controller's output
                iq_ref = clip(iq_ref + iq_ext[k], -iq_lim, iq_lim)
        f.foc_current(fp, fs, iq_ref, u_new)
        f.foc_estimate(fp, fs)
        # ---- record (plant states at t_k)
        pa = x[X_PA]
        pb = x[X_PB]
        th = math.atan2(pb, pa)
        c = math.cos(th)
        s = math.sin(th)
        out[O_W_DRIVE, k] = x[X_WD]
        out[O_W_LOAD, k] = x[X_WL]
        out[O_TWIST, k] = x[X_TW]
        out[O_M_SHAFT, k] = shaft_torque(x[X_TW], x[X_WD] - x[X_WL], mp)
        out[O_M_MOTOR, k] = im_torque(x, X_ELEC, ip)
        out[O_M_LOAD, k] = ml
        out[O_W_MEAS, k] = w_meas
        out[O_W_REF, k] = w_ref
        out[O_IQ_REF, k] = fs[f.FS_IQ_REF]
        out[O_ID_REF, k] = fs[f.FS_ID_REF]
        out[O_IQ_LIM, k] = iq_lim
        out[O_I_D, k] = c * x[X_IA] + s * x[X_IB]
        out[O_I_Q, k] = -s * x[X_IA] + c * x[X_IB]
        out[O_I_D_EST, k] = fs[f.FS_I_D]
        out[O_I_Q_EST, k] = fs[f.FS_I_Q]
        out[O_PSI, k] = math.sqrt(pa * pa + pb * pb)
        out[O_PSI_EST, k] = fs[f.FS_PSI]
        out[O_THETA, k] = th
        out[O_THETA_EST, k] = fs[f.FS_THETA]
        out[O_U_D, k] = fs[f.FS_U_D]
        out[O_U_Q, k] = fs[f.FS_U_Q]
        out[O_U_SAT, k] = fs[f.FS_U_SAT]
        # ---- inverter: PWM / sampling delay of nd periods
        if nd > 0:
            u_a = u_buf[head, 0]
            u_b = u_buf[head, 1]
            u_buf[head, 0] = u_new[0]
            u_buf[head, 1] = u_new[1]
            head += 1
            if head == nd:
                head = 0
        else:
            u_a = u_new[0]
            u_b = u_new[1]
        # ---- plant over [t_k, t_{k+1})
        if carrier:
            out[O_I_S_PEAK, k] = carrier_period(x, u_a, u_b, U_dc, ml, ip, mp, Ts, n_sub,
                                                seg_t, seg_ua, seg_ub)
        else:
            out[O_I_S_PEAK, k] = drive_period(x, u_a, u_b, ml, ip, mp, h, n_sub)
    # leave the buffer oldest-first for a continuation call
    if nd > 1 and head != 0:
        tmp = u_buf.copy()
        for i in range(nd):
            u_buf[i, 0] = tmp[(head + i) % nd, 0]
            u_buf[i, 1] = tmp[(head + i) % nd, 1]
