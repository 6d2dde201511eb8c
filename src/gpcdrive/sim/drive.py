"""The induction-machine drive as a plant object: machine + inverter + R-FOC settings +
two-mass mechanics (no numba here: the configuration derives ``[drive]`` from these fields).

Simulated by :func:`gpcdrive.sim.foc_sim.simulate_foc` (through
:func:`gpcdrive.sim.simulate.simulate`); see that module for the initial state and limits.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from gpcdrive.control.foc_settings import FOCSettings
from gpcdrive.errors import ParameterError
from gpcdrive.plant.machine import InductionMachineParams
from gpcdrive.plant.nonlinear import NonlinearTwoMass
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import check_fields, param, shared, spec_of


def _pos(default: float | None, doc: str, unit: str, key: str, **kw: Any) -> Any:
    return param(default, "float", doc, unit, key=f"drive.{key}", lo=0.0, lo_open=True, **kw)


def _flag(default: bool, doc: str, key: str) -> Any:
    return param(default, "bool", doc, key=f"drive.{key}")


def _same(name: str, **changes: Any) -> Any:
    """The declaration of :class:`~gpcdrive.control.foc_settings.FOCSettings` field ``name``
    (with ``changes``, e.g. an optional ``i_s_max``)."""
    f = spec_of(FOCSettings, name)
    return shared(dataclasses.replace(f, **changes) if changes else f)


@dataclass(frozen=True)
class FOCDrive:
    """Induction-machine drive under rotor-flux-oriented control (SI units).

    Parameters
    ----------
    mechanics : NonlinearTwoMass or TwoMassParams
        The two-mass mechanics (``params.k_T`` unused: the machine makes the torque).
    machine : InductionMachineParams
        The simulated machine (default the assumed 5.5 kW machine).
    U_dc : float
        DC-link voltage (V).
    psi_ref : float
        Rotor-flux reference Ψ_R* (Vs).
    i_s_max : float, optional
        Total stator-current limit i_S,max (A); default the scenario's ``i_max_A``.
    current_bandwidth_hz, flux_bandwidth_hz : float
        Designed bandwidth of the PI current loops; double pole of the flux loop (Hz).
    pwm_delay : int
        PWM update / sampling delay (periods).
    pwm : {"averaged", "carrier"}
        Inverter model.
    delay_compensation, decoupling, start_magnetised : bool
        Angle advance for the PWM delay; cross-coupling feed-forward; magnetised start.
    est_R_r_ratio, est_L_m_ratio : float
        The estimator's R_r and L_m relative to the machine's (parameter mismatch).

    Examples
    --------
    >>> d = FOCDrive(NonlinearTwoMass(TwoMassParams.kiel2010()))
    >>> round(d.k_T, 4)
    1.71
    """

    mechanics: NonlinearTwoMass
    machine: InductionMachineParams = field(default_factory=InductionMachineParams.kiel_5p5kw)
    # the fields the R-FOC settings share: declared once, on FOCSettings (control layer)
    U_dc: float = _same("U_dc")
    psi_ref: float = _same("psi_ref")
    i_s_max: float | None = _same("i_s_max", default=None, optional=True)  # None: i_max
    current_bandwidth_hz: float = _same("current_bandwidth_hz")
    flux_bandwidth_hz: float = _same("flux_bandwidth_hz")
    pwm_delay: int = _same("pwm_delay")
    pwm: str = param("averaged", "str", "inverter model: averaged VSI (voltage vector held "
                     "over the period) or carrier-comparison PWM (7 switching segments per "
                     "period, switching frequency = control.fs)", key="drive.pwm",
                     choices=("averaged", "carrier"))
    delay_compensation: bool = _same("delay_compensation")
    decoupling: bool = _same("decoupling")
    start_magnetised: bool = _flag(True, "start with the rotor flux at psi_ref (else from "
                                   "zero flux)", "start_magnetised")
    est_R_r_ratio: float = _pos(1.0, "estimator's R_r / machine's R_r (parameter mismatch)",
                                "", "est_R_r_ratio")
    est_L_m_ratio: float = _pos(1.0, "estimator's L_m / machine's L_m (parameter mismatch)",
                                "", "est_L_m_ratio")

    def __post_init__(self) -> None:
        if isinstance(self.mechanics, TwoMassParams):
            object.__setattr__(self, "mechanics", NonlinearTwoMass(self.mechanics))
        if not isinstance(self.mechanics, NonlinearTwoMass):
            raise ParameterError("mechanics", self.mechanics, "a NonlinearTwoMass")
        if not isinstance(self.machine, InductionMachineParams):
            raise ParameterError("machine", self.machine, "an InductionMachineParams")
        check_fields(self)

    @property
    def k_T(self) -> float:
        """Torque constant 1.5 p (L_m/L_r) Ψ_R* (Nm/A): the design model's k_T."""
        return self.machine.k_T(self.psi_ref)

    @property
    def estimator_machine(self) -> InductionMachineParams:
        """The controller's copy of the machine: R_r, L_m scaled by ``est_*_ratio``."""
        m = self.machine
        return m.replace(R_r=m.R_r * self.est_R_r_ratio, L_m=m.L_m * self.est_L_m_ratio)

    def foc_settings(self, i_max_A: float) -> FOCSettings:
        """:class:`~gpcdrive.control.foc_settings.FOCSettings` with the speed loop's limit
        i_max_A."""
        return FOCSettings(
            current_bandwidth_hz=self.current_bandwidth_hz,
            flux_bandwidth_hz=self.flux_bandwidth_hz, psi_ref=self.psi_ref,
            i_s_max=i_max_A if self.i_s_max is None else self.i_s_max, i_q_max=i_max_A,
            U_dc=self.U_dc, pwm_delay=self.pwm_delay,
            delay_compensation=self.delay_compensation, decoupling=self.decoupling)

    def with_load_ratio(self, ratio: float) -> FOCDrive:
        """A copy with the mechanics' J_load multiplied by ``ratio``."""
        vals = {k: getattr(self, k) for k in self.__dataclass_fields__}
        vals["mechanics"] = self.mechanics.with_load_ratio(ratio)
        return FOCDrive(**vals)

    def record(self) -> dict[str, dict[str, Any]]:
        """``[drive]`` and ``[machine]`` as configuration-shaped data."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__
             if k not in ("mechanics", "machine")}
        m = self.machine
        return {"drive": d, "machine": {k: getattr(m, k) for k in m.__dataclass_fields__}}
