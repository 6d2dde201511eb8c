"""Squirrel-cage induction machine: parameters (T-equivalent circuit) and derived values.

Equivalent circuit
------------------
The parameters are those of the T-equivalent circuit per phase (R_s, R_r, L_ls, L_lr, L_m), the
form in which machine data are usually given. The dynamic model is the **inverse-Γ** form of that
circuit, which is what the terminal behaviour depends on:

    L_σ = σ L_s = L_s - L_m²/L_r      total leakage inductance (H)
    k_r = L_m / L_r                   rotor coupling factor (-)
    R_σ = R_s + k_r² R_r              stator-side total resistance (Ω)
    τ_r = L_r / R_r                   rotor time constant (s)

The state is the stator current ``i_s`` and the rotor flux linkage ``ψ_r`` of the T-circuit
(the inverse-Γ rotor flux is ``ψ_R' = k_r ψ_r``), both as real (α, β) pairs in the **stationary
frame**, amplitude-invariant space vectors (peak phase values). With ``ω_el = p ω_m``::

    dψ_r/dt  = (R_r/L_r)(L_m i_s - ψ_r) + j ω_el ψ_r
    L_σ di_s/dt = u_s - R_σ i_s + k_r (1/τ_r - j ω_el) ψ_r
    M        = 1.5 p k_r (ψ_r × i_s) = 1.5 p k_r (ψ_rα i_sβ - ψ_rβ i_sα)

so in rotor-flux coordinates (ψ_r = Ψ_R real) the air-gap torque is ``1.5 p (L_m/L_r) Ψ_R i_sq``:
the paper's Ψ_R = 0.6 Vs is the T-circuit rotor flux ``ψ_r``, and the design torque constant
``k_T = 1.5 p (L_m/L_r) Ψ_R`` (:meth:`InductionMachineParams.k_T`).

The 5.5 kW preset (:meth:`InductionMachineParams.kiel_5p5kw`) is an **assumption**: the paper
gives only "squirrel-cage IM, 5.5 kW" (Table III), 400 V / 4 poles are stated in the issue, and
the circuit values are typical of that class (R_s = 1.2 Ω, R_r = 1.0 Ω, L_m = 0.20 H, equal
leakages chosen so that L_m/L_r = 0.95 exactly, giving k_T = 1.71 Nm/A at 0.6 Vs — the value
the design model assumes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from gpcdrive.schema import MISSING, check_fields, param
from gpcdrive.validate import check_positive


def _pos(doc: str, unit: str, name: str) -> float:
    return param(MISSING, "float", doc, unit, key=f"machine.{name}", lo=0.0, lo_open=True)


# ---- packed machine parameters (see pack) -----------------------------------------------------
IP_P, IP_RS, IP_RR, IP_LM, IP_LR, IP_LSIG, IP_KR, IP_RSIG, IP_INV_TAU_R, IP_INV_LSIG = range(10)
N_MACHINE = 10
# electrical state: [i_alpha, i_beta, psi_alpha, psi_beta] (A, A, Vs, Vs)
N_ELEC = 4


@dataclass(frozen=True)
class InductionMachineParams:
    """T-equivalent-circuit parameters of a squirrel-cage induction machine, SI units.

    Parameters
    ----------
    pole_pairs : int
        Number of pole pairs p (-).
    R_s : float
        Stator resistance (Ω).
    R_r : float
        Rotor resistance referred to the stator (Ω).
    L_m : float
        Magnetising inductance (H).
    L_ls : float
        Stator leakage inductance (H).
    L_lr : float
        Rotor leakage inductance referred to the stator (H).

    Examples
    --------
    >>> m = InductionMachineParams.kiel_5p5kw()
    >>> m.pole_pairs, m.L_s == m.L_m + m.L_ls
    (2, True)
    """

    pole_pairs: int = param(MISSING, "int", "pole pairs p (5.5 kW 4-pole preset, assumed)",
                            key="machine.pole_pairs", lo=1, hi=100)
    R_s: float = _pos("stator resistance (assumed, typical of 5.5 kW)", "Ohm", "R_s")
    R_r: float = _pos("rotor resistance referred to the stator (assumed)", "Ohm", "R_r")
    L_m: float = _pos("magnetising inductance (assumed)", "H", "L_m")
    L_ls: float = _pos("stator leakage inductance (chosen: L_m/L_r = 0.95)", "H", "L_ls")
    L_lr: float = _pos("rotor leakage inductance (chosen: L_m/L_r = 0.95, so k_T(0.6 Vs) = "
                       "1.71 Nm/A)", "H", "L_lr")

    def __post_init__(self) -> None:
        check_fields(self)

    # ---- alternate constructors -------------------------------------------------------
    @classmethod
    def kiel_5p5kw(cls) -> InductionMachineParams:
        """Assumed 5.5 kW, 400 V, 50 Hz, 4-pole machine (see module docstring).

        L_ls = L_lr = L_m (1/0.95 - 1) so that L_m/L_r = 0.95 and k_T(0.6 Vs) = 1.71 Nm/A.
        """
        L_l = 0.20 * (1.0 / 0.95 - 1.0)
        return cls(pole_pairs=2, R_s=1.2, R_r=1.0, L_m=0.20, L_ls=L_l, L_lr=L_l)

    def replace(self, **changes: float) -> InductionMachineParams:
        """A copy with some fields changed (validated again)."""
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        vals.update(changes)
        return InductionMachineParams(**vals)

    # ---- derived quantities -----------------------------------------------------------
    @property
    def L_s(self) -> float:
        """Stator self-inductance L_ls + L_m (H)."""
        return self.L_ls + self.L_m

    @property
    def L_r(self) -> float:
        """Rotor self-inductance L_lr + L_m (H)."""
        return self.L_lr + self.L_m

    @property
    def k_r(self) -> float:
        """Rotor coupling factor L_m / L_r (-)."""
        return self.L_m / self.L_r

    @property
    def sigma(self) -> float:
        """Total leakage factor σ = 1 - L_m²/(L_s L_r) (-)."""
        return 1.0 - self.L_m**2 / (self.L_s * self.L_r)

    @property
    def L_sigma(self) -> float:
        """Total leakage inductance σ L_s of the inverse-Γ circuit (H)."""
        return self.L_s - self.L_m * self.k_r

    @property
    def R_sigma(self) -> float:
        """Total resistance R_s + k_r² R_r seen by the stator current (Ω)."""
        return self.R_s + self.k_r**2 * self.R_r

    @property
    def tau_r(self) -> float:
        """Rotor time constant L_r / R_r (s)."""
        return self.L_r / self.R_r

    @property
    def tau_sigma(self) -> float:
        """Stator transient time constant L_σ / R_σ (s)."""
        return self.L_sigma / self.R_sigma

    @property
    def inverse_gamma(self) -> dict[str, float]:
        """Inverse-Γ parameters: R_s, R_R = k_r² R_r, L_sigma, L_M = k_r L_m (Ω, H)."""
        return {"R_s": self.R_s, "R_R": self.k_r**2 * self.R_r, "L_sigma": self.L_sigma,
                "L_M": self.k_r * self.L_m}

    def k_T(self, psi_R: float) -> float:
        """Torque constant 1.5 p (L_m/L_r) Ψ_R (Nm/A) at rotor flux ``psi_R`` (Vs)."""
        return 1.5 * self.pole_pairs * self.k_r * check_positive("psi_R", psi_R)

    def magnetising_current(self, psi_R: float) -> float:
        """Steady-state d-current Ψ_R / L_m (A) for rotor flux ``psi_R`` (Vs)."""
        return check_positive("psi_R", psi_R) / self.L_m

    def slip_speed(self, psi_R: float, i_sq: float) -> float:
        """Steady-state electrical slip speed R_r L_m i_sq / (L_r Ψ_R) (rad/s)."""
        return self.R_r * self.k_r * float(i_sq) / check_positive("psi_R", psi_R)

    def steady_state_voltage(self, psi_R: float, i_sq: float, w_m: float) -> tuple[float, float]:
        """Stator voltage (u_sd, u_sq) (V) in rotor-flux coordinates in steady state.

        ``w_m`` is the mechanical speed (rad/s); the flux-frame speed is p w_m + slip.
        """
        i_sd = self.magnetising_current(psi_R)
        w_s = self.pole_pairs * float(w_m) + self.slip_speed(psi_R, i_sq)
        u_d = self.R_sigma * i_sd - w_s * self.L_sigma * i_sq - self.k_r * psi_R / self.tau_r
        u_q = (self.R_sigma * i_sq + w_s * self.L_sigma * i_sd
               + self.k_r * self.pole_pairs * float(w_m) * psi_R)
        return u_d, u_q

    def pack(self) -> np.ndarray:
        """Packed parameter array of the numba model (indices ``IP_*``)."""
        return np.array([self.pole_pairs, self.R_s, self.R_r, self.L_m, self.L_r,
                         self.L_sigma, self.k_r, self.R_sigma, 1.0 / self.tau_r,
                         1.0 / self.L_sigma], dtype=np.float64)

    def summary(self) -> dict[str, float]:
        """Derived values for reports (SI)."""
        return {"L_s": self.L_s, "L_r": self.L_r, "k_r": self.k_r, "sigma": self.sigma,
                "L_sigma": self.L_sigma, "R_sigma": self.R_sigma, "tau_r_s": self.tau_r,
                "tau_sigma_s": self.tau_sigma}


def steady_state_elec(m: InductionMachineParams, psi_R: float, i_sq: float,
                      theta: float = 0.0) -> np.ndarray:
    """Electrical state [i_α, i_β, ψ_α, ψ_β] in steady state with the flux at angle ``theta``."""
    i_sd = m.magnetising_current(psi_R)
    c, s = math.cos(theta), math.sin(theta)
    return np.array([c * i_sd - s * i_sq, s * i_sd + c * i_sq, c * psi_R, s * psi_R])
