"""Plant models: the two-inertia torsional system, its discretisation, the induction machine."""

from gpcdrive.plant.discrete import DiscreteModel, discretize
from gpcdrive.plant.two_mass import TwoMassParams

__all__ = ["DiscreteModel", "TwoMassParams", "discretize"]
