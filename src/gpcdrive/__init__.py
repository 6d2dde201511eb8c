"""gpcdrive: Generalized Predictive speed control for drives with resonant two-mass loads.

The chain of the paper (Hoffmann, Thomsen, Fuchs, 2010)::

    TwoMassParams ──discretize──► DiscreteModel ──design_gpc──► GPCDesign ──► RST
                                                                   │
                                                 RSTController / TimeDomainGPC (runtime)

The public names below are imported lazily (PEP 562): ``import gpcdrive`` loads none of
numba, python-control or matplotlib; ``gpcdrive.RSTController`` imports its module on first
access. To export a name, add one line ``"Name": "gpcdrive.module"`` to ``_EXPORTS``.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

_EXPORTS: dict[str, str] = {
    # public name: module that defines it (one line per name)
    "RSTController": "gpcdrive.control.rst",
    "TimeDomainGPC": "gpcdrive.control.rst",
    "GPCDesign": "gpcdrive.design.gpc",
    "GPCSettings": "gpcdrive.design.gpc",
    "Scaling": "gpcdrive.design.gpc",
    "design_gpc": "gpcdrive.design.gpc",
    "t_filter": "gpcdrive.design.gpc",
    "RST": "gpcdrive.design.rst",
    "ConfigError": "gpcdrive.errors",
    "GpcdriveError": "gpcdrive.errors",
    "ParameterError": "gpcdrive.errors",
    "UnstableDesignWarning": "gpcdrive.errors",
    "DiscreteModel": "gpcdrive.plant.discrete",
    "discretize": "gpcdrive.plant.discrete",
    "TwoMassParams": "gpcdrive.plant.two_mass",
    # the simulation's object API: plant objects, the run, the entry point
    "NonlinearTwoMass": "gpcdrive.plant.nonlinear",
    "InductionMachineParams": "gpcdrive.plant.induction",
    "PIController": "gpcdrive.control.pi",
    "Scenario": "gpcdrive.sim.scenario",
    "FOCDrive": "gpcdrive.sim.foc_sim",
    "SimulationResult": "gpcdrive.sim.result",
    "simulate": "gpcdrive.sim.simulate",
    # analysis, code generation, tuning entry points
    "sensitivities": "gpcdrive.analysis.sensitivity",
    "load_ratio_sweep": "gpcdrive.analysis.robustness",
    "stability_boundary": "gpcdrive.analysis.robustness",
    "to_control": "gpcdrive.analysis.interop",
    "generate_c": "gpcdrive.codegen.c",
    "tune": "gpcdrive.tuner.search",
}

__all__ = sorted([*_EXPORTS, "__version__"])


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gpcdrive' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # cache: the next access is a plain attribute lookup
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})

