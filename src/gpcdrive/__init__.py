"""gpcdrive: Generalized Predictive speed control for drives with resonant two-mass loads.

The chain of the paper (Hoffmann, Thomsen, Fuchs, 2010)::

    TwoMassParams ──discretize──► DiscreteModel ──design_gpc──► GPCDesign ──► RST
                                                                   │
                                                 RSTController / TimeDomainGPC (runtime)
"""

from gpcdrive.control.rst import RSTController, TimeDomainGPC
from gpcdrive.design.gpc import GPCDesign, GPCSettings, Scaling, design_gpc, t_filter
from gpcdrive.design.rst import RST
from gpcdrive.errors import ConfigError, GpcdriveError, ParameterError, UnstableDesignWarning
from gpcdrive.plant.discrete import DiscreteModel, discretize
from gpcdrive.plant.two_mass import TwoMassParams

__version__ = "0.1.0"

__all__ = [
    "RST",
    "ConfigError",
    "DiscreteModel",
    "GPCDesign",
    "GPCSettings",
    "GpcdriveError",
    "ParameterError",
    "RSTController",
    "Scaling",
    "TimeDomainGPC",
    "TwoMassParams",
    "UnstableDesignWarning",
    "__version__",
    "design_gpc",
    "discretize",
    "t_filter",
]
