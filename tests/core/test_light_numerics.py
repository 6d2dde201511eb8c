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
        # relative to the largest entry: entries far below it carry absolute rounding only
        # (scaling and squaring of a norm-30·n matrix amplifies rounding ~1e3-fold)
        err = np.max(np.abs(expm(a) - ref)) / np.max(np.abs(ref))
        assert err < (1e-10 if scale > 1 else 1e-12)


def test_expm_exact_cases():
    # nilpotent: e^N = I + N; diagonal: e^D = diag(e^d)
    assert np.allclose(expm([[0.0, 2.5], [0.0, 0.0]]), [[1.0, 2.5], [0.0, 1.0]], rtol=1e-15, atol=0)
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
