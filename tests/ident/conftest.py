"""Shared experiments of the identification tests (simulated once per session)."""

import pytest
from ident_cases import REALISTIC, UNLIKE, experiment

from gpcdrive.ident.dataio import to_csv


@pytest.fixture(scope="session")
def realistic_multisine():
    return experiment(UNLIKE + REALISTIC)


@pytest.fixture(scope="session")
def realistic_csv(tmp_path_factory, realistic_multisine):
    p = tmp_path_factory.mktemp("ident") / "experiment.csv"
    p.write_text(to_csv(realistic_multisine[1]))
    return p
