"""Shared fixtures: the paper's plant and design model (kiel2010 preset)."""

import numpy as np
import pytest

import gpcdrive as g


@pytest.fixture(scope="session")
def plant() -> g.TwoMassParams:
    return g.TwoMassParams.kiel2010()


@pytest.fixture(scope="session")
def model(plant) -> g.DiscreteModel:
    return g.discretize(plant, 1 / 3000, 1)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
