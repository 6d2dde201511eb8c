"""numba kernel of the linear stability figure of a run (:mod:`gpcdrive.sim.linear`).

:func:`max_pole_magnitude` computes, from the plant's numbers alone, what
``_max_pole_magnitude(rst, discretize(...))`` computes with numpy — the ZOH model of
:func:`~gpcdrive.plant.discrete.discretize` (``tau_s = 0``) or of
:func:`~gpcdrive.plant.discrete.discretize_with_current_lag` (``tau_s > 0``), the
characteristic polynomial ``P = RΔ·A + z^-(d+1) B·S`` and the largest |root| of P — with the
same operations on the same numbers in the same order, so the figure is the numpy figure bit
for bit (``tests/sim/test_linear_kernel.py``):

* the products the numpy path hands to BLAS/LAPACK go to the same routines here (numba
  calls them through scipy's OpenBLAS): matrix products (``dgemm``, ``dgemv``),
  ``np.linalg.solve`` (``dgesv``), the dot products inside ``np.convolve`` (``ddot`` /
  ``zdotu``), and the eigenvalues of the companion matrices of ``np.roots`` (``dgeev``,
  called through numba's own ``numba_ez_rgeev`` helper, which returns the real and imaginary
  parts — numba's ``np.linalg.eigvals`` refuses real matrices with complex eigenvalues);
* ``np.convolve`` is replicated with its internal structure (``_pyarray_correlate``: the
  kernel reversed, the edges as BLAS dot products started from +0.0, the middle by
  ``small_correlate``'s plain sums for kernels of at most 11 coefficients, only for float64);
* elementwise steps (the Padé sums, the scaling, ``exp``, ``hypot``) in numpy's order.

Everything else of the numpy path (argument checks, the plant validity checks with their
messages) stays in Python: the kernel returns a status, and on a non-zero status the caller
runs the numpy path, which raises the error or computes the figure.

Measured per new plant (``python benchmarks/bench_linear.py``, GPC and PI, both current-loop
models): 15-25 µs here against 230-260 µs for the numpy path. The alternative — P from this
kernel (:func:`char_poly`), its roots by one ``np.roots`` in Python — is bit-identical too but
costs 45-60 µs (``np.roots``' own Python overhead), so the roots are taken here.

Imported lazily (numba is heavy; ``gpcdrive design`` / ``config show`` must not load it).
"""

from __future__ import annotations

import cmath
import math
from typing import Any

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

OK = 0
"""Status: the figure was computed."""
BAD_INPUT = 1
"""Status: Ts, d or tau_s outside what the numpy path accepts (it raises the error)."""
BAD_PLANT = 2
"""Status: the shaft-mode or gain-per-sample check of ``_shaft_roots_checked`` fails."""
NOT_FINITE = 3
"""Status: a non-finite intermediate (the numpy path raises or decides)."""
NO_ROOTS = 4
"""Status: P has no roots (a constant): the numpy path raises."""

MAX_DEAD_TIME = 1000
"""``plant.discrete.DEAD_TIME.hi``."""

_THETA13 = 5.371920351148152
_B13 = np.array([64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                 1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
                 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0])
"""Padé 13 coefficients, the values of :data:`gpcdrive.plant.expm._B13`."""

_rgeev: Any = types.ExternalFunction("numba_ez_rgeev", types.intc(
    types.char, types.char, types.char, types.intp, types.CPointer(types.float64), types.intp,
    types.CPointer(types.float64), types.CPointer(types.float64),
    types.CPointer(types.float64), types.intp, types.CPointer(types.float64), types.intp))
"""LAPACK ``dgeev`` through numba's helper (what ``np.linalg.eigvals`` calls)."""


def _fma_typer(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """numba intrinsic: ``a·b + c`` rounded once (LLVM's ``llvm.fma.f64``)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


_fma: Any = intrinsic(_fma_typer)


@njit(cache=True)
def _cabs(re, im, mode):
    """numpy's ``np.absolute`` of one element of a contiguous complex128 array.

    ``mode`` (:data:`ABS_MODE`, probed at import): 0 — numpy's SIMD loop on a CPU with FMA
    (``larger·sqrt(fma(ratio, ratio, 1))``), 1 — the same loop without FMA, 2 — C ``hypot``.
    """
    if mode == 2:
        return math.hypot(re, im)
    re = abs(re)
    im = abs(im)
    if re == math.inf or im == math.inf:
        return math.inf
    if math.isnan(re) or math.isnan(im):
        return math.nan
    larger = max(re, im)
    smaller = min(im, re)
    ratio = smaller / larger if larger != 0.0 and smaller != math.inf else 0.0
    if mode == 0:
        return math.sqrt(_fma(ratio, ratio, 1.0)) * larger
    return math.sqrt(ratio * ratio + 1.0) * larger


@njit(cache=True)
def _cabs_all(re, im, mode, out):
    """:func:`_cabs` of every element (for :func:`_probe_abs_mode`)."""
    for k in range(re.size):
        out[k] = _cabs(re[k], im[k], mode)


def _probe_abs_mode() -> int:
    """Which :func:`_cabs` formula this numpy's ``np.abs`` of complex arrays is (checked on
    4096 random values of all magnitudes; 0 if none matches — the bit-identity tests then
    fail rather than pass by luck)."""
    rng = np.random.default_rng(0)
    z = (rng.standard_normal(4096) * 10.0 ** rng.uniform(-5, 5, 4096)
         + 1j * rng.standard_normal(4096) * 10.0 ** rng.uniform(-5, 5, 4096))
    ref = np.abs(z)
    out = np.empty(z.size)
    for mode in (0, 1, 2):
        _cabs_all(z.real.copy(), z.imag.copy(), mode, out)
        if np.array_equal(out, ref):
            return mode
    return 0


@njit(cache=True)
def _eigvals(a, wr, wi):
    """Eigenvalues of the square matrix ``a`` into ``wr + i·wi`` (``dgeev``, no vectors, as
    ``np.linalg.eigvals``); returns False if LAPACK did not converge."""
    n = a.shape[0]
    acpy = np.asfortranarray(a)
    vl = np.empty(1)
    vr = np.empty(1)
    r = _rgeev(ord("d"), ord("N"), ord("N"), n, acpy.ctypes, n, wr.ctypes, wi.ctypes,
               vl.ctypes, 1, vr.ctypes, 1)
    # keep the buffers alive past the call (.ctypes does not)
    return r == 0 and acpy.size + vl.size + vr.size > 0


@njit(cache=True)
def _ddot(x, y):
    """numpy's ``DOUBLE_dot``: ``0.0 + cblas_ddot``."""
    return 0.0 + np.dot(x, y)


@njit(cache=True)
def _zdot(x, y):
    """numpy's ``CDOUBLE_dot``: real and imaginary sums started from 0.0, ``zdotu``."""
    r = np.dot(x, y)
    return complex(0.0 + r.real, 0.0 + r.imag)


@njit(cache=True)
def _convolve(a0, v0):
    """``np.convolve(a0, v0)`` (full) of float64 arrays, numpy's operations."""
    if v0.size > a0.size:
        a, v = v0, a0
    else:
        a, v = a0, v0
    n1 = a.size
    n2 = v.size
    vr = v[::-1].copy()
    out = np.empty(n1 + n2 - 1)
    o = 0
    for i in range(n2 - 1):  # left edge: dot products of growing length
        out[o] = _ddot(a[0:i + 1], vr[n2 - 1 - i:n2])
        o += 1
    if n2 <= 11:  # small_correlate
        for i in range(n1 - n2 + 1):
            s = 0.0
            for j in range(n2):
                s += a[i + j] * vr[j]
            out[o] = s
            o += 1
    else:
        for i in range(n1 - n2 + 1):
            out[o] = _ddot(a[i:i + n2], vr)
            o += 1
    for i in range(n2 - 1):  # right edge
        m = n2 - 1 - i
        lo = n1 - n2 + 1 + i
        out[o] = _ddot(a[lo:lo + m], vr[0:m])
        o += 1
    return out


@njit(cache=True)
def _zconvolve(a0, v0):
    """``np.convolve`` of complex128 arrays (no small_correlate: every output a ``zdotu``)."""
    if v0.size > a0.size:
        a, v = v0, a0
    else:
        a, v = a0, v0
    n1 = a.size
    n2 = v.size
    vr = v[::-1].copy()
    out = np.empty(n1 + n2 - 1, dtype=np.complex128)
    o = 0
    for i in range(n2 - 1):
        out[o] = _zdot(a[0:i + 1], vr[n2 - 1 - i:n2])
        o += 1
    for i in range(n1 - n2 + 1):
        out[o] = _zdot(a[i:i + n2], vr)
        o += 1
    for i in range(n2 - 1):
        m = n2 - 1 - i
        lo = n1 - n2 + 1 + i
        out[o] = _zdot(a[lo:lo + m], vr[0:m])
        o += 1
    return out


@njit(cache=True)
def _poly_real(z):
    """``np.real(np.poly(z))`` of complex roots ``z``."""
    a = np.ones(1, dtype=np.complex128)
    f = np.empty(2, dtype=np.complex128)
    for k in range(z.size):
        f[0] = 1.0
        f[1] = -z[k]
        a = _zconvolve(a, f)
    return a.real.copy()


@njit(cache=True)
def _expm(Ain):
    """``plant.expm.expm(A)``: Padé 13 with scaling and squaring, numpy's operations."""
    n = Ain.shape[0]
    ident = np.eye(n)
    norm1 = 0.0
    for j in range(n):
        c = abs(Ain[0, j])
        for i in range(1, n):
            c = c + abs(Ain[i, j])
        if c > norm1 or j == 0:
            norm1 = c
    s = max(0, math.ceil(math.log2(norm1 / _THETA13))) if norm1 > _THETA13 else 0
    A = Ain / 2.0 ** s
    b = _B13
    A2 = np.dot(A, A)
    A4 = np.dot(A2, A2)
    A6 = np.dot(A4, A2)
    U = np.dot(A, np.dot(A6, b[13] * A6 + b[11] * A4 + b[9] * A2)
               + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * ident)
    V = (np.dot(A6, b[12] * A6 + b[10] * A4 + b[8] * A2)
         + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * ident)
    # numpy's solve returns a C-ordered array (numba's: Fortran): the squarings below must
    # multiply in numpy's layout (the same BLAS call)
    R = np.ascontiguousarray(np.linalg.solve(V - U, V + U))
    for _ in range(s):
        R = np.dot(R, R)
    return R


@njit(cache=True)
def _roots_max_abs(p, wr, wi):
    """``max |np.roots(p)|`` of a polynomial with no trailing zero (its eigenvalues into
    ``wr``/``wi``, the count returned; -1 if none / not finite / no convergence)."""
    lead = 0
    while lead < p.size and p[lead] == 0.0:
        lead += 1
    N = p.size - lead
    if N <= 1:
        return -1
    c = np.zeros((N - 1, N - 1))
    for i in range(1, N - 1):
        c[i, i - 1] = 1.0
    for j in range(N - 1):
        c[0, j] = -p[lead + 1 + j] / p[lead]
    for j in range(N - 1):
        if not math.isfinite(c[0, j]):
            return -1
    if not _eigvals(c, wr, wi):
        return -1
    return N - 1


@njit(cache=True)
def model_AB(J_drive, J_load, c_T, d_T, k_T, Ts, tau_s, abs_mode):
    """``(status, A, B)`` of the ZOH model (``discretize``: ``tau_s = 0``;
    ``discretize_with_current_lag``: ``tau_s > 0``), the numpy path's numbers."""
    empty = np.zeros(1)
    if not (Ts > 0.0) or not math.isfinite(Ts) or tau_s < 0.0 or not math.isfinite(tau_s):
        return BAD_INPUT, empty, empty
    J = J_drive + J_load
    # _shaft_roots_checked
    c0 = J_drive * J_load
    c1 = d_T * J
    c2 = c_T * J
    if not (math.isfinite(c0) and math.isfinite(c1) and math.isfinite(c2) and c0 > 0.0):
        return BAD_PLANT, empty, empty
    q = np.array([c0, c1, c2])
    wr2 = np.empty(2)
    wi2 = np.empty(2)
    if q[2] == 0.0:  # a trailing zero: np.roots gives the other root and 0
        return BAD_PLANT, empty, empty  # c_T = 0 is refused upstream; the numpy path decides
    nr = _roots_max_abs(q, wr2, wi2)
    if nr != 2:
        return BAD_PLANT, empty, empty
    fastest = max(_cabs(wr2[0], wi2[0], abs_mode), _cabs(wr2[1], wi2[1], abs_mode)) * Ts
    gain = k_T * Ts / J
    if not math.isfinite(fastest) or fastest > 1e4 or not (1e-100 <= gain <= 1e100):
        return BAD_PLANT, empty, empty
    # state space (TwoMassParams.state_space), optionally with the current lag
    lag = tau_s > 0.0
    n = 4 if lag else 3
    M = np.zeros((n + 1, n + 1))
    M[0, 0] = -d_T / J_drive
    M[0, 1] = d_T / J_drive
    M[0, 2] = -c_T / J_drive
    M[1, 0] = d_T / J_load
    M[1, 1] = -d_T / J_load
    M[1, 2] = c_T / J_load
    M[2, 0] = 1.0
    M[2, 1] = -1.0
    if lag:
        M[0, 3] = k_T / J_drive
        M[3, 3] = -1.0 / tau_s
        M[3, 4] = 1.0 / tau_s
    else:
        M[0, 3] = k_T / J_drive
    for i in range(n + 1):
        for j in range(n + 1):
            M[i, j] = M[i, j] * Ts
            if not math.isfinite(M[i, j]):
                return NOT_FINITE, empty, empty
    E = _expm(M)
    Phi = np.ascontiguousarray(E[:n, :n])
    x = np.ascontiguousarray(E[:n, n])
    Cc = np.zeros(n)
    Cc[0] = 1.0
    # A from the exact poles 1, exp(s_res Ts)[, exp(-Ts/tau)]
    z = np.empty(n, dtype=np.complex128)
    z[0] = 1.0
    for k in range(2):
        s = complex(wr2[k], wi2[k])
        z[1 + k] = cmath.exp(complex(s.real * Ts - s.imag * 0.0, s.real * 0.0 + s.imag * Ts))
    if lag:
        z[3] = math.exp(-Ts / tau_s)
    A = _poly_real(z)
    h = np.zeros(n + 1)
    for k in range(1, n + 1):
        h[k] = _ddot(Cc, x)
        x = np.dot(Phi, x)
    full = _convolve(A, h)
    B = full[1:n + 1].copy()
    for k in range(A.size):
        if not math.isfinite(A[k]):
            return NOT_FINITE, empty, empty
    for k in range(B.size):
        if not math.isfinite(B[k]):
            return NOT_FINITE, empty, empty
    return OK, A, B


@njit(cache=True)
def char_poly(A, B, d, r_delta, S):
    """``P = RΔ·A + z^-(d+1) B·S`` with trailing zeros dropped (``poly.trim``), the numpy
    path's ``np.convolve`` products and zero-padded sum."""
    p = _convolve(r_delta, A)
    num = np.zeros(d + 1 + B.size)
    num[d + 1:] = B
    q = _convolve(num, S)
    m = max(p.size, q.size)
    P = np.zeros(m)
    for k in range(m):
        a = p[k] if k < p.size else 0.0
        b = q[k] if k < q.size else 0.0
        P[k] = a + b
    last = m - 1
    while last > 0 and P[last] == 0.0:
        last -= 1
    return P[:last + 1].copy()


@njit(cache=True)
def max_pole_magnitude(J_drive, J_load, c_T, d_T, k_T, Ts, d, tau_s, r_delta, S, abs_mode):
    """``(status, max |pole|)`` of the loop ``RΔ·A + z^-(d+1) B·S`` (see module docstring).

    Parameters
    ----------
    J_drive, J_load, c_T, d_T, k_T : float
        The two-mass plant (SI: kg m², N m/rad, N m s/rad, N m/A).
    Ts : float
        Sampling time (s).
    d : int
        Dead time (samples), 0..1000.
    tau_s : float
        Current-lag time constant (s); 0.0 for the pure dead-time model.
    r_delta, S : ndarray
        The controller's ``R·Δ`` and ``S`` (ascending powers of z^-1).
    abs_mode : int
        :data:`ABS_MODE` (how numpy computes |z|).

    Returns
    -------
    (int, float)
        Status (:data:`OK` or why the numpy path must decide) and the figure (NaN unless OK).
    """
    if d < 0 or d > MAX_DEAD_TIME:
        return BAD_INPUT, math.nan
    st, A, B = model_AB(J_drive, J_load, c_T, d_T, k_T, Ts, tau_s, abs_mode)
    if st != OK:
        return st, math.nan
    P = char_poly(A, B, d, r_delta, S)
    last = P.size - 1
    if last == 0:
        return NO_ROOTS, math.nan
    wr = np.empty(last)
    wi = np.empty(last)
    nr = _roots_max_abs(P, wr, wi)
    if nr <= 0:
        return NO_ROOTS if nr == 0 else NOT_FINITE, math.nan
    mag = 0.0
    for k in range(nr):
        v = _cabs(wr[k], wi[k], abs_mode)
        if v > mag or k == 0:
            mag = v
    return OK, mag


ABS_MODE = _probe_abs_mode()
"""How this numpy computes ``np.abs`` of a complex array (see :func:`_cabs`)."""
