"""Sensitivity functions of an RST (GPC) loop on a frequency grid up to Nyquist (paper eqs. 20-22).

The loop of Fig. 4a with the plant ``y/u = z^-(d+1) B/A`` (one sample ZOH + d samples dead time)
and the controller ``R Δu = g T w - S y`` (feedback ``C = S/(RΔ)`` in negative feedback)::

    P  = R ΔA + z^-(d+1) B S                       closed-loop characteristic polynomial

    S      = R ΔA / P            = 1/(1 + G C)         sensitivity (output disturbance -> y)
    T_comp = z^-(d+1) B S / P    = G C/(1 + G C)       complementary sensitivity
    CS     = S A / P             = C/(1 + G C)         control sensitivity (noise -> -u)

The paper prints ``z^-1`` in eqs. (20)-(22) where the whole loop delay ``z^-(d+1)`` belongs
(for d = 0 the two agree). With the full delay, the paper's forms are::

    S_G  =  z^-(d+1) B S / P     = T_comp              (20) multiplicative plant uncertainty
    S_un = -T S A / P            = -T · CS             (21) actuating-value noise
    S_yn =  T R ΔA / P           =  T · S              (22) output noise

i.e. S_un and S_yn are the standard functions for a disturbance coloured by the T-polynomial
(the CARIMA noise model ``T ξ/Δ`` of eq. 1 with C = T). Units: S, T_comp, S_G, S_yn are
dimensionless; CS and S_un are in A per rad/s (u per y).

All evaluation is vectorised over the frequency grid (Horner over the few coefficients) and
done factor by factor (R, Δ, A, z^-(d+1) B, S, T evaluated separately): the expanded
numerators have zeros at and near z = 1 and lose most digits at low frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpcdrive import poly
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import DiscreteModel

NAMES: tuple[str, ...] = ("S_G", "S_un", "S_yn", "S", "T_comp", "CS")
"""Names of the sensitivity functions held by :class:`SensitivityResult`."""

PAPER_NAMES: tuple[str, ...] = ("S_G", "S_un", "S_yn")
STANDARD_NAMES: tuple[str, ...] = ("S", "T_comp", "CS")


def sensitivity_polynomials(rst: RST, plant: DiscreteModel | None = None
                            ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Numerators (ascending powers of z^-1) of every function in :data:`NAMES` and the common
    denominator ``P = R ΔA + z^-(d+1) B S`` (= ``rst.characteristic_polynomial(plant)``).

    Parameters
    ----------
    rst : RST
        The controller.
    plant : DiscreteModel, optional
        The plant (default ``rst.model``).

    Returns
    -------
    tuple
        ``({name: numerator}, P)``.
    """
    p = rst.model if plant is None else plant
    P = rst.characteristic_polynomial(p)
    RdA = poly.mul(rst.R, poly.DELTA, p.A)
    BS = poly.mul(p.num, rst.S)
    SA = poly.mul(rst.S, p.A)
    nums = {
        "S": RdA,
        "T_comp": BS,
        "CS": SA,
        "S_G": BS,
        "S_un": -poly.mul(rst.T, SA),
        "S_yn": poly.mul(rst.T, RdA),
    }
    return nums, P


def _base_polynomials(rst: RST, p: DiscreteModel) -> dict[str, np.ndarray]:
    return {"R": rst.R, "S": rst.S, "T": rst.T, "A": p.A, "N": p.num}


def _evaluate(base: dict[str, np.ndarray], z: np.ndarray) -> dict[str, np.ndarray]:
    """Every function of :data:`NAMES` at the points ``z``, evaluated factor by factor.

    The expanded numerators (e.g. T·R·Δ·A) have zeros at z = 1 and near it; evaluating them
    expanded loses most digits at low frequencies, so each factor is evaluated on its own and
    P as ``R·Δ·A + N·S`` (N = z^-(d+1) B).
    """
    v = {k: poly.evaluate(c, z) for k, c in base.items()}
    dz = 1.0 - 1.0 / z
    rda = v["R"] * dz * v["A"]
    ns = v["N"] * v["S"]
    P = rda + ns
    out = {"S": rda / P, "T_comp": ns / P, "CS": v["S"] * v["A"] / P}
    out["S_G"] = out["T_comp"]
    out["S_un"] = -v["T"] * out["CS"]
    out["S_yn"] = v["T"] * out["S"]
    return out


def frequency_grid(Ts: float, n_freq: int = 2000, f_min_hz: float | None = None) -> np.ndarray:
    """Logarithmic grid of ``n_freq`` frequencies (Hz) from ``f_min_hz`` (default Nyquist/10^4)
    to the Nyquist frequency ``1/(2 Ts)`` inclusive.

    Parameters
    ----------
    Ts : float
        Sampling time (s).
    n_freq : int
        Number of frequencies.
    f_min_hz : float, optional
        Lowest frequency (Hz).

    Returns
    -------
    numpy.ndarray
        Frequencies (Hz), increasing.
    """
    if isinstance(n_freq, bool) or not isinstance(n_freq, int | np.integer) or n_freq < 2:
        raise ParameterError("analysis.freq_points", n_freq, "an integer >= 2")
    f_nyq = 0.5 / Ts
    lo = f_nyq * 1e-4 if f_min_hz is None else float(f_min_hz)
    if not (np.isfinite(lo) and 0.0 < lo < f_nyq):
        raise ParameterError("f_min_hz", f_min_hz, f"a number in (0, Nyquist = {f_nyq:g} Hz)")
    f = np.geomspace(lo, f_nyq, int(n_freq))
    f[-1] = f_nyq
    return f


def _db(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(x))


@dataclass(frozen=True, eq=False)
class SensitivityResult:
    """Sensitivity functions on a frequency grid (see the module docstring for the forms).

    Attributes
    ----------
    f_hz : ndarray
        Frequency grid (Hz), up to and including Nyquist.
    Ts : float
        Sampling time (s).
    S_G, S_un, S_yn : ndarray (complex)
        The paper's forms, eqs. (20)-(22) with the full loop delay.
    S, T_comp, CS : ndarray (complex)
        Standard sensitivity, complementary sensitivity and control sensitivity C/(1+GC).
    numerators : dict
        Numerator polynomial of each function (ascending powers of z^-1), expanded.
    denominator : ndarray
        The common denominator P (closed-loop characteristic polynomial), expanded.
    base : dict
        The factors R, S, T, A and N = z^-(d+1) B the values are computed from.
    """

    f_hz: np.ndarray
    Ts: float
    S_G: np.ndarray
    S_un: np.ndarray
    S_yn: np.ndarray
    S: np.ndarray
    T_comp: np.ndarray
    CS: np.ndarray
    numerators: dict[str, np.ndarray] = field(repr=False)
    denominator: np.ndarray = field(repr=False)
    base: dict[str, np.ndarray] = field(repr=False)

    def _check(self, name: str) -> None:
        if name not in NAMES:
            raise ParameterError("name", name, "one of " + ", ".join(NAMES))

    def response(self, name: str) -> np.ndarray:
        """The complex response of ``name`` on :attr:`f_hz`."""
        self._check(name)
        return getattr(self, name)

    def magnitude_db(self, name: str) -> np.ndarray:
        """``20 log10 |name|`` on :attr:`f_hz` (dB)."""
        return _db(self.response(name))

    def at(self, name: str, f_hz: float | np.ndarray) -> np.ndarray | complex:
        """Exact value of ``name`` at the frequencies ``f_hz`` (Hz), from the polynomials."""
        self._check(name)
        f = np.asarray(f_hz, dtype=float)
        z = np.exp(2j * np.pi * np.atleast_1d(f) * self.Ts)
        v = _evaluate(self.base, z)[name]
        return complex(v[0]) if f.ndim == 0 else v

    def peak(self, name: str, n_candidates: int = 6) -> tuple[float, float]:
        """``(peak_db, peak_hz)``: largest magnitude of ``name`` on [f_min, Nyquist].

        Candidates: the ``n_candidates`` largest local maxima of the grid and the frequencies
        of the closed-loop poles with ``|z| > 0.9`` (a lightly damped pole gives a peak
        narrower than the grid spacing); each is refined between its neighbouring grid points
        by a vectorised zoom search.
        """
        f = self.f_hz
        m = np.abs(self.response(name))
        loc = np.flatnonzero(np.r_[True, m[1:] >= m[:-1]] & np.r_[m[:-1] >= m[1:], True])
        loc = loc[np.argsort(-m[loc], kind="stable")][:n_candidates]
        cand = [int(i) for i in loc]
        poles = poly.roots_z(self.denominator)
        fp = np.abs(np.angle(poles[np.abs(poles) > 0.9])) / (2 * np.pi * self.Ts)
        fp = fp[(fp > f[0]) & (fp < f[-1])]
        cand += [int(i) for i in np.searchsorted(f, fp)]
        idx = np.array(sorted(set(cand)))
        lo = f[np.maximum(idx - 1, 0)]
        hi = f[np.minimum(idx + 1, f.size - 1)]
        best_f, best_m = float(f[loc[0]]), float(m[loc[0]])
        # vectorised zoom: 33 points per bracket, narrowed to ±1 spacing, 6 rounds
        # (bracket shrinks by 16x per round: ~1e-7 of a grid spacing at the end)
        u = np.linspace(0.0, 1.0, 33)
        for _ in range(6):
            x = lo[:, None] + (hi - lo)[:, None] * u[None, :]
            v = np.abs(self.at(name, x))
            k = np.argmax(v, axis=1)
            rows = np.arange(x.shape[0])
            j = int(np.argmax(v[rows, k]))
            if v[j, k[j]] > best_m:
                best_f, best_m = float(x[j, k[j]]), float(v[j, k[j]])
            step = (hi - lo) / 32.0
            centre = x[rows, k]
            lo, hi = np.maximum(centre - step, f[0]), np.minimum(centre + step, f[-1])
        return float(_db(np.array(best_m))), best_f

    def nyquist_db(self, name: str) -> float:
        """Magnitude of ``name`` at the Nyquist frequency (z = -1) (dB)."""
        return float(_db(np.array(self.at(name, 0.5 / self.Ts))))

    def summary(self, names: tuple[str, ...] = NAMES) -> dict[str, Any]:
        """``{name: {"peak_db", "peak_hz", "nyquist_db"}}`` (the JSON of ``gpcdrive analyze``)."""
        out: dict[str, Any] = {}
        for n in names:
            pk_db, pk_hz = self.peak(n)
            out[n] = {"peak_db": pk_db, "peak_hz": pk_hz, "nyquist_db": self.nyquist_db(n)}
        return out

    def table(self) -> tuple[list[str], np.ndarray]:
        """Column names and a real array (f_hz, then |X| in dB of every function) for CSV."""
        cols = ["f_hz"] + [f"{n}_db" for n in NAMES]
        data = np.column_stack([self.f_hz] + [self.magnitude_db(n) for n in NAMES])
        return cols, data


def sensitivities(rst: RST, plant: DiscreteModel | None = None, n_freq: int = 2000,
                  f_min_hz: float | None = None) -> SensitivityResult:
    """Sensitivity functions of the RST loop ``rst`` closed around ``plant``.

    Parameters
    ----------
    rst : RST
        The controller (e.g. ``design.rst``).
    plant : DiscreteModel, optional
        The plant the loop is closed around (default: the design model ``rst.model``); must have
        the controller's sampling time.
    n_freq : int
        Number of grid points (logarithmic, up to Nyquist inclusive).
    f_min_hz : float, optional
        Lowest grid frequency (Hz), default Nyquist/10^4.

    Returns
    -------
    SensitivityResult
        The frequency grid and the responses ``S_un``, ``S_yn``, ``S``, ``CS``, ... on it.

    Examples
    --------
    With integral action the sensitivity S vanishes at low frequency:

    >>> import gpcdrive as g
    >>> d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
    ...                  g.GPCSettings(N_p=150))
    >>> s = sensitivities(d.rst, n_freq=200)
    >>> s.f_hz.size, bool(s.magnitude_db("S")[0] < -40.0)
    (200, True)
    """
    p = rst.model if plant is None else plant
    rst.model.check_timebase(p.Ts)
    f = frequency_grid(p.Ts, n_freq, f_min_hz)
    nums, P = sensitivity_polynomials(rst, p)
    base = _base_polynomials(rst, p)
    vals = _evaluate(base, np.exp(2j * np.pi * f * p.Ts))
    return SensitivityResult(f_hz=f, Ts=p.Ts, numerators=nums, denominator=P, base=base,
                             **vals)
