"""Analysis of GPC/RST loops: sensitivity functions, robustness, step metrics, interop.

Imported here: :mod:`~gpcdrive.analysis.sensitivity` and :mod:`~gpcdrive.analysis.robustness`
(numpy/scipy only). Import :mod:`gpcdrive.analysis.interop` (loads python-control) and
:mod:`gpcdrive.analysis.metrics` explicitly. The tuning studies that run simulations live in
:mod:`gpcdrive.studies.tuning`.
"""

from gpcdrive.analysis.robustness import (
    PoleDamping,
    RobustnessResult,
    is_stable_at,
    load_ratio_sweep,
    max_stable_dead_time,
    multiplicative_uncertainty,
    parameter_sweep,
    resonant_pole_damping,
    small_gain_margin,
    stability_boundary,
    varied_model,
    varied_plant,
)
from gpcdrive.analysis.sensitivity import SensitivityResult, sensitivities

__all__ = [
    "PoleDamping",
    "RobustnessResult",
    "SensitivityResult",
    "is_stable_at",
    "load_ratio_sweep",
    "max_stable_dead_time",
    "multiplicative_uncertainty",
    "parameter_sweep",
    "resonant_pole_damping",
    "sensitivities",
    "small_gain_margin",
    "stability_boundary",
    "varied_model",
    "varied_plant",
]
