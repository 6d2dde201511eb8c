"""Numba kernel of the full drive: induction machine + averaged VSI + two-mass mechanics + R-FOC
+ speed controller (GPC in RST form via ``rst_step``, the PI baseline of
:mod:`gpcdrive.control.pi`, both through ``gpcdrive.sim.kernels.ctl_step``; or an external
q-current reference).

Timing of one control period k (sampling instant t_k = k T_s)::

    sample i_αβ(t_k), the motor speed (sensor model of gpcdrive.sim.sensors)
    R-FOC: Park, flux PI → i_sd*, q-limit; speed controller → i_sq*; current PI → u_αβ*(k)
    inverter: u_αβ*(k) is applied during [t_{k+n}, t_{k+n+1}) (n = PWM delay, default 1),
              averaged VSI: the voltage vector is constant over a period and limited to U_DC/√3
              by the current controller (its anti-windup sees the limited value)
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
from gpcdrive.plant.induction import im_deriv, im_torque
from gpcdrive.sim.kernels import CTL_GPC, CTL_PI, ctl_step, profile_value
from gpcdrive.sim.mechanics import shaft_torque, two_mass_deriv
from gpcdrive.sim.sensors import measure_speed

# joint plant state: the two-mass state first (so gpcdrive.sim.mechanics.two_mass_deriv acts on
# it directly), then the machine's electrical state, then the motor angle
N_X = 8
X_WD, X_WL, X_TW, X_IA, X_IB, X_PA, X_PB, X_PHI = range(N_X)
X_ELEC = X_IA  # offset of [i_α, i_β, ψ_α, ψ_β]

# speed-controller kinds: CTL_GPC (RST kernel rst_step), CTL_PI (gpcdrive.control.pi), or
CTL_EXTERNAL = 2  # i_sq* given as an array (current-loop tests)
__all__ = ["CTL_EXTERNAL", "CTL_GPC", "CTL_PI", "N_OUT", "N_X", "OUT_NAMES", "drive_rk4",
           "run_foc"]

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
def _deriv(x, u_a, u_b, M_load, ip, mp, dx):
    im_deriv(x, X_ELEC, u_a, u_b, x[X_WD], ip, dx)
    two_mass_deriv(x, im_torque(x, X_ELEC, ip), M_load, mp, dx)
    dx[X_PHI] = x[X_WD]


@njit(cache=True)
def drive_rk4(x, u_a, u_b, M_load, ip, mp, h, k1, k2, k3, k4, xt):
    """One RK4 step of length h (s) of the joint state; k1..k4, xt: scratch arrays (N_X)."""
    _deriv(x, u_a, u_b, M_load, ip, mp, k1)
    for i in range(N_X):
        xt[i] = x[i] + 0.5 * h * k1[i]
    _deriv(xt, u_a, u_b, M_load, ip, mp, k2)
    for i in range(N_X):
        xt[i] = x[i] + 0.5 * h * k2[i]
    _deriv(xt, u_a, u_b, M_load, ip, mp, k3)
    for i in range(N_X):
        xt[i] = x[i] + h * k3[i]
    _deriv(xt, u_a, u_b, M_load, ip, mp, k4)
    for i in range(N_X):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def run_foc(n_steps, n_sub, x, mp, ip, fp, fs, kind, coef, cstate, sp, ss, rng, ref_k, ref_v,
            w0, load_k, load_v, M_load0, iq_ext, u_buf, out):
    """Simulate ``n_steps`` control periods in place; fills ``out[N_OUT, n_steps]``.

    ``x`` (N_X) joint plant state, ``fs`` FOC state, ``cstate`` speed-controller state,
    ``ss``/``rng`` sensor and generator state: all initialised by the caller and mutated.
    ``kind``: ``CTL_GPC`` / ``CTL_PI`` of :mod:`gpcdrive.sim.kernels`, or ``CTL_EXTERNAL``
    (i_sq* = ``iq_ext[k]``, limited; for current-loop tests). Reference and load torque are
    piecewise-constant profiles (``profile_value``). ``u_buf`` (n_delay, 2): voltages computed
    but not yet applied, oldest first; n_delay = 0 (a (0, 2) array): applied at once.
    """
    Ts = fp[f.FP_TS]
    h = Ts / n_sub
    nd = u_buf.shape[0]
    head = 0
    k1 = np.zeros(N_X)
    k2 = np.zeros(N_X)
    k3 = np.zeros(N_X)
    k4 = np.zeros(N_X)
    xt = np.zeros(N_X)
    u_new = np.zeros(2)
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
        i_pk = math.sqrt(x[X_IA] * x[X_IA] + x[X_IB] * x[X_IB])
        for _ in range(n_sub):
            drive_rk4(x, u_a, u_b, ml, ip, mp, h, k1, k2, k3, k4, xt)
            i_abs = math.sqrt(x[X_IA] * x[X_IA] + x[X_IB] * x[X_IB])
            if i_abs > i_pk:
                i_pk = i_abs
        out[O_I_S_PEAK, k] = i_pk
    # leave the buffer oldest-first for a continuation call
    if nd > 1 and head != 0:
        tmp = u_buf.copy()
        for i in range(nd):
            u_buf[i, 0] = tmp[(head + i) % nd, 0]
            u_buf[i, 1] = tmp[(head + i) % nd, 1]
