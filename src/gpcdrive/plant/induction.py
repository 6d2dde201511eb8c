"""Squirrel-cage induction machine: the dq model in packed-array (numba) form.

The parameters, their derived values and the equivalent-circuit equations are in
:mod:`gpcdrive.plant.machine` (no numba; re-exported here): the state is the stator current
and the T-circuit rotor flux as real (α, β) pairs in the stationary frame.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gpcdrive.plant.machine import (
    IP_INV_LSIG,
    IP_INV_TAU_R,
    IP_KR,
    IP_LM,
    IP_LR,
    IP_LSIG,
    IP_P,
    IP_RR,
    IP_RS,
    IP_RSIG,
    N_ELEC,
    N_MACHINE,
    InductionMachineParams,
    steady_state_elec,
)

__all__ = ["IP_INV_LSIG", "IP_INV_TAU_R", "IP_KR", "IP_LM", "IP_LR", "IP_LSIG", "IP_P", "IP_RR",
           "IP_RS", "IP_RSIG", "N_ELEC", "N_MACHINE", "InductionMachineParams", "im_deriv",
           "im_torque", "steady_state_elec"]


# ---- numba model -------------------------------------------------------------------------------


@njit(cache=True)
def im_deriv(x: np.ndarray, o: int, u_a: float, u_b: float, w_m: float, ip: np.ndarray,
             dx: np.ndarray) -> None:
    """Write dx/dt of the electrical state ``x[o:o+4] = [i_α, i_β, ψ_α, ψ_β]`` into
    ``dx[o:o+4]`` for stator voltage (u_a, u_b) (V) and mechanical speed ``w_m`` (rad/s);
    stationary frame. (The offset ``o`` lets a kernel embed the state in a larger vector.)"""
    ia = x[o]
    ib = x[o + 1]
    pa = x[o + 2]
    pb = x[o + 3]
    w_el = ip[IP_P] * w_m
    a = ip[IP_INV_TAU_R]
    kr = ip[IP_KR]
    inv_l = ip[IP_INV_LSIG]
    rs = ip[IP_RSIG]
    dx[o] = (u_a - rs * ia + kr * (a * pa + w_el * pb)) * inv_l
    dx[o + 1] = (u_b - rs * ib + kr * (a * pb - w_el * pa)) * inv_l
    dx[o + 2] = a * (ip[IP_LM] * ia - pa) - w_el * pb
    dx[o + 3] = a * (ip[IP_LM] * ib - pb) + w_el * pa


@njit(cache=True)
def im_torque(x: np.ndarray, o: int, ip: np.ndarray) -> float:
    """Air-gap torque 1.5 p k_r (ψ_r × i_s) (Nm) of the electrical state ``x[o:o+4]``."""
    return 1.5 * ip[IP_P] * ip[IP_KR] * (x[o + 2] * x[o + 1] - x[o + 3] * x[o])
