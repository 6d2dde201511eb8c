"""Two-mass mechanics with backlash and friction: numba functions shared by every kernel.

State ``x = [w_drive, w_load, theta]`` (rad/s, rad/s, rad), theta the shaft twist
``∫(w_drive - w_load) dt`` measured at the clutch. Parameters are packed in one float64 array
(see :func:`pack_mechanics`) so the kernels stay free of Python objects.

Shaft torque with the dead-zone backlash model (total gap ``2·half_gap``)::

    M_shaft = c_T (theta - half_gap) + d_T Δw    if theta >=  half_gap
              c_T (theta + half_gap) + d_T Δw    if theta <= -half_gap
              0                                  otherwise

With ``half_gap = 0`` this is exactly the linear shaft of eq. (3). Friction on each side is
viscous plus Coulomb, the Coulomb sign regularised linearly over ``|w| < w_eps``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gpcdrive.plant.two_mass import TwoMassParams

# indices of the packed parameter array
MJ_DRIVE, MJ_LOAD, MC_T, MD_T, MHALF_GAP, MFC_D, MFV_D, MFC_L, MFV_L, MW_EPS = range(10)
N_MECH = 10


def pack_mechanics(p: TwoMassParams, backlash_deg: float = 0.0,
                   friction_coulomb_drive_Nm: float = 0.0,
                   friction_viscous_drive_Nms: float = 0.0,
                   friction_coulomb_load_Nm: float = 0.0,
                   friction_viscous_load_Nms: float = 0.0,
                   w_eps_rad_s: float = 1e-2) -> np.ndarray:
    """Packed parameter array of the mechanics kernels (backlash as total gap in degrees)."""
    return np.array([
        p.J_drive, p.J_load, p.c_T, p.d_T, 0.5 * math.radians(backlash_deg),
        friction_coulomb_drive_Nm, friction_viscous_drive_Nms,
        friction_coulomb_load_Nm, friction_viscous_load_Nms, w_eps_rad_s,
    ], dtype=np.float64)


@njit(cache=True)
def shaft_torque(theta, dw, mp):
    """Shaft torque (Nm) for twist theta (rad) and speed difference dw (rad/s)."""
    hg = mp[MHALF_GAP]
    if theta >= hg:  # '>=': with zero gap the shaft is linear everywhere, theta = 0 included
        return mp[MC_T] * (theta - hg) + mp[MD_T] * dw
    if theta <= -hg:
        return mp[MC_T] * (theta + hg) + mp[MD_T] * dw
    return 0.0


@njit(cache=True)
def friction(w, coulomb, viscous, w_eps):
    """Friction torque (Nm) opposing speed w."""
    s = w / w_eps
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    return coulomb * s + viscous * w


@njit(cache=True)
def two_mass_deriv(x, M_motor, M_load, mp, dx):
    """dx/dt of the two-mass system for motor torque M_motor and load torque M_load (Nm)."""
    dw = x[0] - x[1]
    ms = shaft_torque(x[2], dw, mp)
    fd = friction(x[0], mp[MFC_D], mp[MFV_D], mp[MW_EPS])
    fl = friction(x[1], mp[MFC_L], mp[MFV_L], mp[MW_EPS])
    dx[0] = (M_motor - ms - fd) / mp[MJ_DRIVE]
    dx[1] = (ms - M_load - fl) / mp[MJ_LOAD]
    dx[2] = dw
