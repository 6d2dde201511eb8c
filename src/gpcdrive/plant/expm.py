"""Matrix exponential in plain numpy (Padé 13 with scaling and squaring).

The algorithm of Higham (2005), "The scaling and squaring method for the matrix exponential
revisited", SIAM J. Matrix Anal. Appl. 26(4), the one behind ``scipy.linalg.expm``. It lives
here so that the ZOH discretisation — and with it ``gpcdrive design`` and ``config show`` —
does not import scipy (several tenths of a second of start-up). The models are small (n ≤ 10).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

_THETA13 = 5.371920351148152
"""Largest 1-norm for which Padé 13 needs no scaling (Higham 2005, Table 2.3)."""

_B13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
        129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
        40840800.0, 960960.0, 16380.0, 182.0, 1.0)
"""Coefficients of the [13/13] Padé approximant of exp (Higham 2005, eq. 2.10)."""


def expm(a: ArrayLike) -> NDArray[np.float64]:
    """Matrix exponential ``e^A`` of a real square matrix.

    Parameters
    ----------
    a : array_like, shape (n, n)
        Real square matrix with finite entries.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        ``e^A``, agreeing with ``scipy.linalg.expm`` to rounding for well-scaled inputs.

    Raises
    ------
    ValueError
        If ``a`` is not square or has non-finite entries.

    Examples
    --------
    A nilpotent matrix (A² = 0) has the exact exponential I + A:

    >>> import numpy as np
    >>> bool(np.allclose(expm([[0.0, 1.0], [0.0, 0.0]]), [[1.0, 1.0], [0.0, 1.0]],
    ...                  rtol=0.0, atol=1e-15))
    True
    """
    A = np.array(a, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"expm: a square matrix is required, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("expm: the matrix has non-finite entries")
    n = A.shape[0]
    ident = np.eye(n)
    norm1 = float(np.max(np.sum(np.abs(A), axis=0))) if n else 0.0
    s = max(0, math.ceil(math.log2(norm1 / _THETA13))) if norm1 > _THETA13 else 0
    A = A / 2.0**s
    b = _B13
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2)
             + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * ident)
    V = (A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2)
         + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * ident)
    R = np.asarray(np.linalg.solve(V - U, V + U), dtype=np.float64)
    for _ in range(s):
        R = R @ R
    return R
