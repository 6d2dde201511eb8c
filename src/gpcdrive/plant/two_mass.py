"""Two-inertia torsional oscillation model (paper Fig. 1, Fig. 2a, eq. 3).

Motor (drive) inertia ``J_drive`` and load inertia ``J_load`` coupled by a shaft with stiffness
``c_T`` and internal damping ``d_T``. Input: q-current reference i_sq* [A] (torque
``k_T·i_sq*``); output: motor speed [rad/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from gpcdrive.schema import MISSING, check_fields, param
from gpcdrive.validate import check_positive


@dataclass(frozen=True)
class TwoMassParams:
    """Parameters of the two-inertia system, SI units.

    Parameters
    ----------
    J_drive : float
        Motor-side inertia incl. clutch (kg m²).
    J_load : float
        Load-side inertia incl. torque sensor and flywheel (kg m²).
    c_T : float
        Torsional shaft stiffness (Nm/rad).
    d_T : float
        Internal shaft damping (Nm s/rad).
    k_T : float
        Torque per unit of the q-current reference (Nm/A).

    Examples
    --------
    The resonance is ``sqrt(c_T (J_drive + J_load) / (J_drive J_load)) / 2π``:

    >>> import math
    >>> p = TwoMassParams.kiel2010()
    >>> w = math.sqrt(p.c_T * (p.J_drive + p.J_load) / (p.J_drive * p.J_load))
    >>> math.isclose(p.resonance_hz, w / (2 * math.pi))
    True
    """

    J_drive: float = param(MISSING, "float", "motor-side inertia incl. clutch", "kg m^2",
                           key="plant.J_drive", lo=0.0, lo_open=True)
    J_load: float = param(MISSING, "float", "load-side inertia incl. torque sensor and flywheel",
                          "kg m^2", key="plant.J_load", lo=0.0, lo_open=True)
    c_T: float = param(MISSING, "float", "shaft stiffness (Table III prints 17000, a misprint: "
                       "1700 gives the measured 40.3 Hz)", "Nm/rad", key="plant.c_T", lo=0.0,
                       lo_open=True)
    d_T: float = param(MISSING, "float", "internal shaft damping", "Nm s/rad", key="plant.d_T",
                       lo=0.0)
    k_T: float = param(1.0, "float", "torque per A of i_sq* (assumed: 1.5 p (Lm/Lr) Psi_R = "
                       "1.5*2*0.95*0.6)", "Nm/A", key="plant.k_T", lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self)

    # ---- alternate constructors -------------------------------------------------------
    @classmethod
    def kiel2010(cls) -> TwoMassParams:
        """The test bench of Hoffmann, Thomsen, Fuchs (2010), Table III.

        ``c_T = 1700`` Nm/rad instead of the printed 17000: 1700 gives the measured resonance of
        40.3 Hz, 17000 would give 127 Hz (a misprint). ``k_T = 1.71`` Nm/A is an assumption
        (1.5·p·(L_m/L_r)·Ψ_R with p = 2, L_m/L_r = 0.95, Ψ_R = 0.6 Vs); the paper does not give it.
        """
        return cls(J_drive=0.03338, J_load=0.12887, c_T=1700.0, d_T=0.15, k_T=1.71)

    def replace(self, **changes: float) -> TwoMassParams:
        """A copy with some fields changed (validated again)."""
        vals = {f.name: getattr(self, f.name) for f in fields(self)}
        vals.update(changes)
        return TwoMassParams(**vals)

    def with_load_ratio(self, ratio: float) -> TwoMassParams:
        """A copy with ``J_load`` multiplied by ``ratio`` (J_load,real / J_load,nominal)."""
        return self.replace(J_load=self.J_load * check_positive("ratio", ratio))

    # ---- derived quantities -----------------------------------------------------------
    @property
    def J_total(self) -> float:
        """Total inertia J_drive + J_load (kg m²)."""
        return self.J_drive + self.J_load

    @property
    def resonance_rad_s(self) -> float:
        """Undamped resonance ω_res = sqrt(c_T (J_drive + J_load) / (J_drive J_load)) (rad/s)."""
        return math.sqrt(self.c_T * self.J_total / (self.J_drive * self.J_load))

    @property
    def antiresonance_rad_s(self) -> float:
        """Undamped antiresonance ω_ares = sqrt(c_T / J_load) (rad/s)."""
        return math.sqrt(self.c_T / self.J_load)

    @property
    def resonance_hz(self) -> float:
        """Resonance frequency (Hz)."""
        return self.resonance_rad_s / (2 * math.pi)

    @property
    def antiresonance_hz(self) -> float:
        """Antiresonance frequency (Hz)."""
        return self.antiresonance_rad_s / (2 * math.pi)

    @property
    def resonance_damping(self) -> float:
        """Damping ratio of the resonant pole pair, d_T ω_res / (2 c_T)."""
        return self.d_T * self.resonance_rad_s / (2 * self.c_T)

    def tf_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous transfer function k_T·G(s) of eq. (3) from i_sq* (A) to motor speed (rad/s).

        Returns ``(num, den)`` in descending powers of s (scipy convention)::

            k_T (J_load s² + d_T s + c_T)
            ------------------------------------------------------
            s (J_drive J_load s² + d_T J_total s + c_T J_total)
        """
        num = self.k_T * np.array([self.J_load, self.d_T, self.c_T])
        den = np.array(
            [self.J_drive * self.J_load, self.d_T * self.J_total, self.c_T * self.J_total, 0.0]
        )
        return num, den

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """State-space form with states (motor speed, load speed, twist) and input i_sq*.

        ``x = [ω_drive, ω_load, Δα]``, ``Δα = ∫(ω_drive - ω_load) dt``, output ω_drive.
        """
        Jd, Jl, c, d, k = self.J_drive, self.J_load, self.c_T, self.d_T, self.k_T
        A = np.array(
            [[-d / Jd, d / Jd, -c / Jd], [d / Jl, -d / Jl, c / Jl], [1.0, -1.0, 0.0]]
        )
        B = np.array([[k / Jd], [0.0], [0.0]])
        C = np.array([[1.0, 0.0, 0.0]])
        D = np.zeros((1, 1))
        return A, B, C, D

    def time_constants(self, speed_rated_rad_s: float, torque_rated_Nm: float) -> dict[str, float]:
        """Mechanical time constants of eq. (15) (s).

        ``T_Drive = J_drive N_N / M_N``, ``T_Load = J_load N_N / M_N``, ``T_C = M_N / (c_T N_N)``.
        """
        n = check_positive("speed_rated_rad_s", speed_rated_rad_s)
        m = check_positive("torque_rated_Nm", torque_rated_Nm)
        return {
            "T_drive": self.J_drive * n / m,
            "T_load": self.J_load * n / m,
            "T_C": m / (self.c_T * n),
        }

    def n_p_min(self, Ts: float, speed_rated_rad_s: float, torque_rated_Nm: float) -> int:
        """Minimum prediction horizon of eq. (16): max(T_Drive, T_Load, T_C) / Ts, rounded up."""
        tc = self.time_constants(speed_rated_rad_s, torque_rated_Nm)
        return int(math.ceil(max(tc.values()) / check_positive("Ts", Ts) - 1e-9))
