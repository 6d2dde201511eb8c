"""The numpy replacements that keep scipy out of start-up: ``plant.expm`` and ``poly.series``.

Expected values: ``scipy.linalg.expm`` and ``scipy.signal.lfilter`` (independent
implementations), and the exact exponential of a nilpotent / diagonal matrix.
"""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from gpcdrive import poly
from gpcdrive.plant.expm import expm


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
@pytest.mark.parametrize("scale", [1e-8, 1e-2, 1.0, 30.0])
def test_expm_matches_scipy(n, scale):
    rng = np.random.default_rng(n)
    for _ in range(10):
        a = rng.normal(size=(n, n)) * scale
        ref = scipy.linalg.expm(a)
        assert np.allclose(expm(a), ref, rtol=1e-11, atol=1e-13 * np.max(np.abs(ref)))


def test_expm_exact_cases():
    # nilpotent: e^N = I + N; diagonal: e^D = diag(e^d)
    assert np.array_equal(expm([[0.0, 2.5], [0.0, 0.0]]), [[1.0, 2.5], [0.0, 1.0]])
    d = np.array([-3.0, 0.5, 7.0])
    assert np.allclose(expm(np.diag(d)), np.diag(np.exp(d)), rtol=1e-13)
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))


def test_series_is_lfilter_bit_for_bit():
    rng = np.random.default_rng(0)
    for nb in (1, 2, 5, 9):
        for na in (1, 2, 4, 7):
            b = rng.normal(size=nb)
            a = np.r_[rng.normal() + 3.0, rng.normal(size=na - 1)]
            for n in (1, 3, 60):
                imp = np.zeros(n)
                imp[0] = 1.0
                assert np.array_equal(poly.series(b, a, n), scipy.signal.lfilter(b, a, imp))
