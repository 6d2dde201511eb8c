"""Settings of the R-FOC loops (:class:`FOCSettings`), declared once, without numba.

The fields shared with the simulated drive (:class:`gpcdrive.sim.drive.FOCDrive`: the
``[drive]`` keys U_dc, psi_ref, i_s_max, current_bandwidth_hz, flux_bandwidth_hz, pwm_delay,
delay_compensation, decoupling) are declared here with :func:`gpcdrive.schema.param`;
``FOCDrive`` holds the same declarations (:func:`gpcdrive.schema.shared`), so the
configuration, the drive and these settings check one range and report one message. The
numba kernels stay in :mod:`gpcdrive.control.foc`, which re-exports :class:`FOCSettings`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from gpcdrive.control.limits import I_MAX
from gpcdrive.schema import check_fields, param, shared


def _pos(default: float, doc: str, unit: str, key: str) -> float:
    return param(default, "float", doc, unit, key=f"drive.{key}", lo=0.0, lo_open=True)


def _flag(default: bool, doc: str, key: str) -> bool:
    return param(default, "bool", doc, key=f"drive.{key}")


@dataclass(frozen=True)
class FOCSettings:
    """Settings of the R-FOC loops.

    Parameters
    ----------
    current_bandwidth_hz : float
        Designed -3 dB bandwidth of the closed PI current loops (Hz), see
        :func:`gpcdrive.control.foc.current_loop_gain`.
    flux_bandwidth_hz : float
        Double closed-loop pole α_ψ / 2π of the I-P flux loop (Hz).
    psi_ref : float
        Rotor-flux reference Ψ_R* (Vs).
    i_s_max : float
        Total stator-current limit i_S,max (A, peak / space-vector magnitude).
    i_q_max : float
        Additional limit of the q-current reference (A); default: i_s_max.
    U_dc : float
        DC-link voltage (V); voltage limit U_dc/√3.
    pwm_delay : int
        PWM update / sampling delay (control periods, 0..4).
    delay_compensation : bool
        Advance the inverse-Park angle by (pwm_delay + ½) ω̂_s T_s.
    decoupling : bool
        Feed forward the cross-coupling and back-EMF voltages.

    Examples
    --------
    >>> s = FOCSettings()
    >>> s.U_dc, round(s.U_max, 1)
    (565.0, 326.2)
    """

    current_bandwidth_hz: float = _pos(200.0, "designed -3 dB bandwidth of the closed PI "
                                       "current loops (discrete design, no overshoot up to "
                                       "0.073 fs)", "Hz", "current_bandwidth_hz")
    flux_bandwidth_hz: float = _pos(5.0, "double closed-loop pole -2 pi f of the I-P flux "
                                    "loop", "Hz", "flux_bandwidth_hz")
    psi_ref: float = _pos(0.6, "rotor-flux reference Psi_R* (T-circuit rotor flux)", "Vs",
                          "psi_ref")
    i_s_max: float = _pos(8.0, "total stator-current limit i_S,max (default: control.i_max); "
                          "i_sq is limited to sqrt(i_S,max^2 - i_sd*^2)", "A", "i_s_max")
    i_q_max: float | None = shared(dataclasses.replace(I_MAX, default=None, optional=True))
    U_dc: float = _pos(565.0, "DC-link voltage of the averaged VSI (paper's operating point)",
                       "V", "U_dc")
    pwm_delay: int = param(1, "int", "PWM update / sampling delay of the inverter", "periods",
                           key="drive.pwm_delay", lo=0, hi=4)
    delay_compensation: bool = _flag(True, "advance the inverse-Park angle by (pwm_delay + "
                                     "1/2) w_s Ts", "delay_compensation")
    decoupling: bool = _flag(True, "feed forward cross-coupling and back-EMF voltages",
                             "decoupling")

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def U_max(self) -> float:
        """Voltage-vector limit U_dc / √3 (V), the linear range of space-vector PWM."""
        return self.U_dc / math.sqrt(3.0)


__all__ = ["FOCSettings"]
