"""Polynomials in the backshift operator z^-1.

A polynomial ``P(z^-1) = p0 + p1 z^-1 + ... + pn z^-n`` is a 1-D float array ``[p0, ..., pn]``
(ascending powers of z^-1), the convention of ``scipy.signal.lfilter`` numerators.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Poly = NDArray[np.float64]

DELTA: Poly = np.array([1.0, -1.0])
"""The difference operator Δ = 1 - z^-1."""


def as_poly(p: ArrayLike) -> Poly:
    """Return ``p`` as a 1-D float64 coefficient array (at least one coefficient)."""
    a = np.atleast_1d(np.asarray(p, dtype=float))
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"a polynomial must be a non-empty 1-D array, got shape {a.shape}")
    return a


def mul(*ps: ArrayLike) -> Poly:
    """Product of polynomials."""
    out = np.array([1.0])
    for p in ps:
        out = np.convolve(out, as_poly(p))
    return out


def add(p: ArrayLike, q: ArrayLike) -> Poly:
    """Sum of two polynomials of possibly different length."""
    p, q = as_poly(p), as_poly(q)
    n = max(p.size, q.size)
    return np.pad(p, (0, n - p.size)) + np.pad(q, (0, n - q.size))


def shift(p: ArrayLike, k: int) -> Poly:
    """``z^-k · P(z^-1)`` for ``k >= 0``."""
    return np.concatenate([np.zeros(k), as_poly(p)])


def trim(p: ArrayLike, tol: float = 0.0) -> Poly:
    """Drop trailing coefficients with magnitude ``<= tol`` (keeps at least one)."""
    p = as_poly(p)
    nz = np.nonzero(np.abs(p) > tol)[0]
    return p[: nz[-1] + 1] if nz.size else p[:1].copy()


def value_at_one(p: ArrayLike) -> float:
    """P(1), the static gain of the polynomial."""
    return float(np.sum(as_poly(p)))


def evaluate(p: ArrayLike, z: ArrayLike) -> NDArray[np.complex128]:
    """Evaluate P(z^-1) at the complex points ``z``."""
    p = as_poly(p)
    zinv = 1.0 / np.asarray(z, dtype=complex)
    # Horner in z^-1
    out: NDArray[np.complex128] = np.zeros_like(zinv)
    for c in p[::-1]:
        out = out * zinv + c
    return out


def freqresp(p: ArrayLike, w_rad: ArrayLike) -> NDArray[np.complex128]:
    """P(e^{-jω}) for normalised angular frequencies ``w_rad`` in rad/sample."""
    return evaluate(p, np.exp(1j * np.asarray(w_rad, dtype=float)))


def roots_z(p: ArrayLike) -> NDArray[np.complex128]:
    """Roots in the z-plane of P(z^-1) (i.e. of z^n P(z^-1)), trailing zeros dropped."""
    p = trim(p)
    if p.size == 1:
        return np.zeros(0, dtype=complex)
    return np.roots(p).astype(complex)


def deflate_delta(p: ArrayLike) -> tuple[float, Poly]:
    """Write P = P(1) + Δ·Q and return ``(P(1), Q)``; ``deg Q = deg P - 1``.

    This is the deviation (increment) form used by the runtime controllers: coefficients of
    P may cancel strongly near z = 1 while P(1) and Q stay well conditioned.
    """
    p = as_poly(p)
    p1 = float(np.sum(p))
    if p.size == 1:
        return p1, np.zeros(1)
    # Q_k = sum_{i<=k} p_i - P(1) = -sum_{i>k} p_i
    q = -np.cumsum(p[::-1])[::-1][1:]
    return p1, q


def series(num: ArrayLike, den: ArrayLike, n: int) -> Poly:
    """First ``n`` coefficients of the power series of NUM(z^-1)/DEN(z^-1) (DEN(0) != 0).

    ``scipy.signal.lfilter(num, den, unit impulse)``, written out here in the same direct
    form II transposed and the same operation order (so the same rounding: the series of
    ``T/(A·Δ)`` grows and cancels), so that importing gpcdrive does not load scipy.signal.
    """
    b, a = as_poly(num), as_poly(den)
    if a[0] == 0.0:
        raise ValueError("series: DEN(0) must be nonzero")
    m = max(a.size, b.size)
    bl = (np.pad(b, (0, m - b.size)) / a[0]).tolist()
    al = (np.pad(a, (0, m - a.size)) / a[0]).tolist()
    z = [0.0] * m
    h = [0.0] * n
    for k in range(n):
        x = 1.0 if k == 0 else 0.0
        y = z[0] + bl[0] * x
        for i in range(m - 2):
            z[i] = z[i + 1] + x * bl[i + 1] - y * al[i + 1]
        if m > 1:
            z[m - 2] = x * bl[m - 1] - y * al[m - 1]
        h[k] = y
    return np.array(h, dtype=float)


def diophantine(T: ArrayLike, A: ArrayLike, j: int) -> tuple[Poly, Poly]:
    """Solve ``T = E_j·A + z^-j·F_j`` with ``deg E_j = j - 1`` (A monic, ``j >= 1``).

    Returns ``(E_j, F_j)``; ``F_j`` has ``max(len(A) - 1, len(T) - j)`` coefficients
    (at least one). Plain long division, used as the reference implementation.
    """
    T, A = as_poly(T), as_poly(A)
    if A[0] != 1.0:
        raise ValueError("A must be monic (A[0] == 1)")
    if j < 1:
        raise ValueError(f"j must be >= 1, got {j}")
    nF = max(A.size - 1, T.size - j, 1)
    rem = np.zeros(j + nF)
    rem[: T.size] = T
    E = np.zeros(j)
    for k in range(j):
        E[k] = rem[k]
        rem[k : k + A.size] -= E[k] * A
    return E, rem[j : j + nF].copy()
