"""The nonlinear two-mass plant of the simulation: :class:`TwoMassParams` plus the clutch's
backlash and Coulomb/viscous friction on both sides (SI units).

The linear model the GPC is designed for is ``params``; the simulation integrates the shaft
with the dead-zone backlash model and the friction of
:mod:`gpcdrive.sim.mechanics` (``backlash_deg = 0`` and zero friction give exactly eq. 3).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from gpcdrive.errors import ParameterError
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.schema import check_fields, param


def _nonneg(doc: str, unit: str, key: str, **kw: Any) -> Any:
    return param(0.0, "float", doc, unit, key=f"plant.{key}", lo=0.0, **kw)


@dataclass(frozen=True)
class NonlinearTwoMass:
    """Two-mass plant with backlash and friction.

    Parameters
    ----------
    params : TwoMassParams
        Inertias, shaft stiffness and damping, torque constant.
    backlash_deg : float
        Total backlash gap of the clutch (deg; paper: 0 to 10.51).
    friction_coulomb_drive_Nm, friction_viscous_drive_Nms : float
        Coulomb (Nm) and viscous (Nm s/rad) friction on the motor side.
    friction_coulomb_load_Nm, friction_viscous_load_Nms : float
        Coulomb (Nm) and viscous (Nm s/rad) friction on the load side.

    Examples
    --------
    >>> p = NonlinearTwoMass(TwoMassParams.kiel2010(), backlash_deg=2.52)
    >>> round(p.params.resonance_hz, 1), p.is_linear
    (40.3, False)
    """

    params: TwoMassParams
    backlash_deg: float = _nonneg("total backlash gap of the clutch (paper: 0 to 10.51)", "deg",
                                  "backlash_deg", hi=360.0, hi_open=True)
    friction_coulomb_drive_Nm: float = _nonneg("Coulomb friction, motor side", "Nm",
                                               "friction_coulomb_drive_Nm")
    friction_viscous_drive_Nms: float = _nonneg("viscous friction, motor side", "Nm s/rad",
                                                "friction_viscous_drive_Nms")
    friction_coulomb_load_Nm: float = _nonneg("Coulomb friction, load side", "Nm",
                                              "friction_coulomb_load_Nm")
    friction_viscous_load_Nms: float = _nonneg("viscous friction, load side", "Nm s/rad",
                                               "friction_viscous_load_Nms")

    def __post_init__(self) -> None:
        if not isinstance(self.params, TwoMassParams):
            raise ParameterError("params", self.params, "a TwoMassParams")
        check_fields(self)

    @property
    def is_linear(self) -> bool:
        """No backlash and no friction: the plant is exactly eq. (3)."""
        return all(v == 0.0 for k, v in asdict(self).items() if k != "params")

    def with_load_ratio(self, ratio: float) -> NonlinearTwoMass:
        """A copy with ``J_load`` multiplied by ``ratio`` (J_load,real / J_load,nominal)."""
        return NonlinearTwoMass(self.params.with_load_ratio(ratio), self.backlash_deg,
                                self.friction_coulomb_drive_Nm, self.friction_viscous_drive_Nms,
                                self.friction_coulomb_load_Nm, self.friction_viscous_load_Nms)

    @classmethod
    def linear(cls, params: TwoMassParams) -> NonlinearTwoMass:
        """``params`` with no backlash and no friction.

        Examples
        --------
        >>> NonlinearTwoMass.linear(TwoMassParams.kiel2010()).is_linear
        True
        """
        return cls(params)
