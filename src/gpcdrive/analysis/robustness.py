"""Robustness of a fixed GPC/RST design against plant variations (paper Sec. IV-A, Fig. 6).

The controller is designed once for the nominal plant; the *real* plant is varied — the load
inertia ratio ``J_load,real / J_load,nominal`` (Fig. 6), or ``c_T``, ``d_T``, ``k_T``,
``J_drive`` by a ratio, or the dead time in samples — and the closed-loop poles of
``P = R ΔA_real + z^-(d_real+1) B_real S`` are computed for every variant.

Also here: the stability boundary by bisection, the damping ratio of the resonant closed-loop
pole pair, and a small-gain robust-stability margin from the multiplicative uncertainty
``Δ_m = (G_real - G_nom)/G_nom`` and ``S_G = T_comp`` (sufficient condition
``max_ω |Δ_m T_comp| < 1``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from gpcdrive import poly
from gpcdrive.analysis.sensitivity import frequency_grid
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import DiscreteModel, check_dead_time, discretize
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.validate import check_positive

RATIO_PARAMS: tuple[str, ...] = ("J_load", "J_drive", "c_T", "d_T", "k_T")
"""Plant parameters varied by a multiplicative ratio (real / nominal)."""

PARAMS: tuple[str, ...] = RATIO_PARAMS + ("dead_time",)
"""Every parameter a sweep can vary; ``dead_time`` takes absolute values in samples."""


def _rst_of(design: GPCDesign | RST) -> RST:
    return design.rst if isinstance(design, GPCDesign) else design


def _check_param(param: str) -> str:
    if param not in PARAMS:
        raise ParameterError("param", param, "one of " + ", ".join(PARAMS))
    return param


def varied_plant(plant: TwoMassParams, param: str, value: float) -> TwoMassParams:
    """``plant`` with ``param`` multiplied by the ratio ``value`` (unchanged for the dead time,
    which is not a parameter of the continuous plant).

    Parameters
    ----------
    plant : TwoMassParams
        The nominal plant.
    param : str
        The varied parameter (``"J_load"``, ``"c_T"``, ... or ``"dead_time"``).
    value : float
        Its ratio to the nominal value (dead time: samples).

    Returns
    -------
    TwoMassParams
        The varied plant.
    """
    if _check_param(param) == "dead_time":
        return plant
    r = check_positive("ratio", value)
    return plant.replace(**{param: getattr(plant, param) * r})


def varied_model(design: GPCDesign | RST, plant: TwoMassParams, param: str,
                 value: float) -> DiscreteModel:
    """The real plant's discrete model: ``param`` of ``plant`` times ``value`` (a ratio), or the
    dead time set to ``value`` samples for ``param == "dead_time"``; Ts and (unless varied) d
    from the design model.

    Parameters
    ----------
    design : GPCDesign or RST
        The fixed controller, designed for the nominal ``plant``.
    plant : TwoMassParams
        The nominal plant.
    param : str
        The varied parameter (``"J_load"``, ``"c_T"``, ... or ``"dead_time"``).
    value : float
        Its ratio to the nominal value (dead time: samples).

    Returns
    -------
    DiscreteModel
        The varied plant, sampled like the design model.
    """
    m = _rst_of(design).model
    if _check_param(param) == "dead_time":
        return discretize(plant, m.Ts, check_dead_time(value, "dead_time"))
    return discretize(varied_plant(plant, param, value), m.Ts, m.d)


# ---- damping of the resonant pair --------------------------------------------------------------


class PoleDamping(NamedTuple):
    """Damping of one complex closed-loop pole pair.

    zeta: damping ratio ``-Re(s)/|s|`` with ``z = exp(s Ts)``; f_n_hz: natural frequency
    ``|s|/(2π)`` (Hz); f_d_hz: damped frequency ``Im(s)/(2π)`` (Hz); z: the pole (Im z > 0).
    """

    zeta: float
    f_n_hz: float
    f_d_hz: float
    z: complex


def resonant_pole_damping(poles: np.ndarray, Ts: float, f_hint_hz: float | None = None,
                          im_tol: float = 1e-9) -> PoleDamping:
    """Damping ratio of the resonant closed-loop pole pair.

    Each pole with ``Im z > im_tol`` is mapped to ``s = ln(z)/Ts``; the resonant pair is the one
    with the highest damped frequency ``Im s`` (default) or, with ``f_hint_hz`` (e.g. the plant
    resonance ``TwoMassParams.resonance_hz``; recommended, since a well-damped fast pair could
    otherwise be taken for it), the one whose damped frequency is nearest to it. Without any
    complex pole the loop has no oscillatory mode: returns ``zeta = 1.0`` (critically or
    over-damped), frequencies 0 and ``z = nan``.

    Parameters
    ----------
    poles : array_like
        Closed-loop poles (z-plane).
    Ts : float
        Sampling time (s).
    f_hint_hz : float, optional
        Frequency (Hz) the resonant pair's damped frequency should be nearest to.
    im_tol : float
        Poles with ``Im z`` at most this are taken as real.

    Returns
    -------
    PoleDamping
        ``zeta``, natural and damped frequency (Hz) and the pole ``z``.
    """
    Ts = check_positive("Ts", Ts)
    p = np.asarray(poles, dtype=complex).ravel()
    p = p[p.imag > im_tol]
    if p.size == 0:
        return PoleDamping(1.0, 0.0, 0.0, complex(math.nan, math.nan))
    s = np.log(p) / Ts
    if f_hint_hz is None:
        i = int(np.argmax(s.imag))
    else:
        i = int(np.argmin(np.abs(s.imag / (2 * np.pi) - float(f_hint_hz))))
    si = s[i]
    wn = abs(si)
    zeta = -si.real / wn
    return PoleDamping(float(zeta), float(wn / (2 * np.pi)), float(si.imag / (2 * np.pi)),
                       complex(p[i]))


# ---- sweeps ------------------------------------------------------------------------------------


def _assign(prev: np.ndarray, p: np.ndarray, im_tol: float = 1e-9) -> np.ndarray:
    """``p`` reordered to continue the branches ``prev`` (minimum total displacement,
    :func:`scipy.optimize.linear_sum_assignment`).

    At a bifurcation — a complex pair of ``prev`` that lands on two real poles — the branch
    of the upper member (Im > 0) continues with the real pole of larger magnitude, the lower
    member with the smaller one. Without this rule the choice between the two real poles,
    which move away from the collision point symmetrically, would depend on the grid.
    """
    cost = np.abs(prev[:, None] - p[None, :])
    rows, cols = linear_sum_assignment(cost)
    nxt = np.empty_like(prev)
    nxt[rows] = p[cols]
    done: set[int] = set()
    for a in np.flatnonzero(prev.imag > im_tol):
        b = int(np.argmin(np.abs(prev - np.conj(prev[a]))))
        if b in done or b == a or prev[b].imag >= -im_tol:
            continue
        if abs(nxt[a].imag) <= im_tol and abs(nxt[b].imag) <= im_tol:
            hi, lo = sorted((nxt[a], nxt[b]), key=abs, reverse=True)
            nxt[a], nxt[b] = hi, lo
        done.update((int(a), b))
    return nxt


def _track(pole_sets: list[np.ndarray],
           poles_at: Callable[[float], np.ndarray] | None = None,
           values: np.ndarray | None = None, max_depth: int = 6) -> np.ndarray:
    """Order the poles of consecutive sets so that each column is a continuous branch.

    Neighbouring sets are matched by :func:`_assign`. With ``poles_at`` (poles as a function
    of the swept value) and ``values``, an interval whose poles move more than a third of the
    smallest distance between two poles is subdivided (up to ``2**max_depth`` sub-steps) and
    tracked through the intermediate values, so the branches do not depend on how coarse the
    output grid is. Sets of unequal size are padded with nan (dead-time sweeps change the loop
    order) and start new branches sorted by magnitude.
    """
    n = max(p.size for p in pole_sets)
    out = np.full((len(pole_sets), n), complex(np.nan, np.nan))
    prev = None
    for k, p in enumerate(pole_sets):
        if prev is None or p.size != n or np.any(np.isnan(prev)):
            order = np.argsort(-np.abs(p), kind="stable")
            out[k, : p.size] = p[order]
        elif poles_at is None or values is None:
            out[k] = _assign(prev, p)
        else:
            out[k] = _track_interval(prev, float(values[k - 1]), float(values[k]), p,
                                     poles_at, max_depth)
        prev = out[k]
    return out


def _track_interval(prev: np.ndarray, a: float, b: float, p_b: np.ndarray,
                    poles_at: Callable[[float], np.ndarray], depth: int) -> np.ndarray:
    nxt = _assign(prev, p_b)
    if depth <= 0 or prev.size < 2:
        return nxt
    gaps = np.abs(prev[:, None] - prev[None, :])
    np.fill_diagonal(gaps, np.inf)
    sep = float(np.min(gaps))
    move = float(np.max(np.abs(nxt - prev)))
    if move <= sep / 3.0:
        return nxt
    mid = 0.5 * (a + b)
    p_mid = poles_at(mid)
    if p_mid.size != prev.size:
        return nxt
    half = _track_interval(prev, a, mid, p_mid, poles_at, depth - 1)
    return _track_interval(half, mid, b, p_b, poles_at, depth - 1)


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    """Closed-loop poles of a fixed design for a sweep of one plant parameter.

    Attributes
    ----------
    param : str
        The varied parameter (see :data:`PARAMS`).
    values : ndarray
        Ratios real/nominal (or dead times in samples).
    poles : ndarray (complex, n_values × n_poles)
        Closed-loop poles; columns are branches tracked continuously over ``values``.
    max_pole_magnitude : ndarray
        Largest pole magnitude per value.
    stable : ndarray (bool)
        All poles strictly inside the unit circle, per value.
    critical : tuple of int
        Columns of ``poles`` holding the critical pole pairs (upper half-plane members), largest
        magnitude over the sweep first (the paper's z∞,2 and z∞,1 of Fig. 6).
    resonant_damping : ndarray
        Damping ratio of the resonant pair (the complex pair nearest to the varied plant's
        resonance frequency) per value.
    small_gain_margin : ndarray
        ``1 / max_ω |Δ_m T_comp|`` per value (inf for the nominal plant); > 1 guarantees
        stability by the small-gain theorem (sufficient, not necessary).
    Ts : float
        Sampling time (s).
    zeros : ndarray (complex, n_values × n_zeros), optional
        Zeros of the reference-to-speed transfer ``g T z^-(d+1) B / P`` (roots of T·B of the
        real plant), for the pole-zero map of Fig. 6a.
    """

    param: str
    values: np.ndarray
    poles: np.ndarray
    max_pole_magnitude: np.ndarray
    stable: np.ndarray
    critical: tuple[int, ...]
    resonant_damping: np.ndarray
    small_gain_margin: np.ndarray
    Ts: float
    zeros: np.ndarray | None = None

    @property
    def critical_magnitudes(self) -> np.ndarray:
        """``|z|`` of the critical pairs, shape (n_values, n_critical) (Fig. 6 b-c)."""
        return np.abs(self.poles[:, list(self.critical)])

    def summary(self) -> dict[str, object]:
        """Lists for JSON: values, max magnitude, stable flags, critical magnitudes, damping."""
        return {
            "param": self.param,
            "values": self.values.tolist(),
            "max_pole_magnitude": self.max_pole_magnitude.tolist(),
            "stable": [bool(s) for s in self.stable],
            "critical_pole_magnitudes": self.critical_magnitudes.T.tolist(),
            "resonant_damping": self.resonant_damping.tolist(),
            "small_gain_margin": self.small_gain_margin.tolist(),
        }


def _critical_columns(poles: np.ndarray, n_critical: int, im_tol: float = 1e-9) -> tuple[int, ...]:
    with np.errstate(invalid="ignore"):
        mean_im = np.nanmean(poles.imag, axis=0)
        max_mag = np.nanmax(np.abs(poles), axis=0)
    cols = np.nonzero(mean_im > im_tol)[0]
    cols = cols[np.argsort(-max_mag[cols], kind="stable")]
    return tuple(int(c) for c in cols[:n_critical])


def parameter_sweep(design: GPCDesign | RST, plant: TwoMassParams, param: str,
                    values: np.ndarray | list[float], *, n_critical: int = 2,
                    n_freq: int = 2000) -> RobustnessResult:
    """Closed-loop poles of the fixed ``design`` for the real plant ``plant`` with ``param``
    varied over ``values`` (ratios; dead time in samples). ``plant`` is the nominal plant.

    Parameters
    ----------
    design : GPCDesign or RST
        The fixed controller, designed for the nominal ``plant``.
    plant : TwoMassParams
        The nominal plant.
    param : str
        The varied parameter (``"J_load"``, ``"c_T"``, ... or ``"dead_time"``).
    values : array_like
        Ratios to the nominal value (dead time: samples).
    n_critical : int
        Number of critical (largest-magnitude) pole branches tracked.
    n_freq : int
        Frequency grid of the small-gain margins.

    Returns
    -------
    RobustnessResult
        Poles, max |z|, stability, resonant damping and small-gain margin per value.
    """
    rst = _rst_of(design)
    vals = np.asarray(values, dtype=float).ravel()
    if vals.size == 0:
        raise ParameterError("values", list(vals), "at least one value")
    models = [varied_model(rst, plant, param, v) for v in vals]
    pole_sets = [rst.poles(m) for m in models]
    poles = _track(pole_sets, None if param == "dead_time" else
                   (lambda v: rst.poles(varied_model(rst, plant, param, v))), vals)
    mags = np.array([np.max(np.abs(p)) for p in pole_sets])
    zeta = np.array([resonant_pole_damping(p, rst.Ts, varied_plant(plant, param, v).resonance_hz
                                           ).zeta for p, v in zip(pole_sets, vals, strict=True)])
    nominal = discretize(plant, rst.Ts, rst.model.d)
    margins = np.array([small_gain_margin(rst, m, nominal, n_freq).margin for m in models])
    zeros = _track([poly.roots_z(poly.mul(rst.T, m.B)) for m in models])
    return RobustnessResult(
        param=param, values=vals, poles=poles, max_pole_magnitude=mags, stable=mags < 1.0,
        critical=_critical_columns(poles, n_critical), resonant_damping=zeta,
        small_gain_margin=margins, Ts=rst.Ts, zeros=zeros,
    )


def load_ratio_sweep(design: GPCDesign | RST, plant: TwoMassParams,
                     ratios: np.ndarray | list[float], **kw: int) -> RobustnessResult:
    """:func:`parameter_sweep` over ``J_load,real / J_load,nominal`` (paper Fig. 6).

    Parameters
    ----------
    design : GPCDesign or RST
        The fixed controller, designed for the nominal ``plant``.
    plant : TwoMassParams
        The nominal plant.
    ratios : array_like
        Real-to-nominal load-inertia ratios.
    **kw : int
        ``n_critical``, ``n_freq`` of :func:`parameter_sweep`.

    Returns
    -------
    RobustnessResult
        Closed-loop poles, max |z|, stability and margins per ratio.

    Examples
    --------
    >>> import gpcdrive as g
    >>> p = g.TwoMassParams.kiel2010()
    >>> d = g.design_gpc(g.discretize(p, 1 / 3000, 1), g.GPCSettings(N_p=150))
    >>> r = load_ratio_sweep(d, p, [0.5, 1.0, 2.0])
    >>> r.stable.tolist(), bool(r.max_pole_magnitude[1] == d.rst.max_pole_magnitude())
    ([True, True, True], True)
    """
    return parameter_sweep(design, plant, "J_load", ratios, **kw)


def is_stable_at(design: GPCDesign | RST, plant: TwoMassParams, param: str,
                 value: float) -> bool:
    """Closed loop of the fixed design stable with ``param`` varied to ``value``.

    Parameters
    ----------
    design : GPCDesign or RST
        The fixed controller, designed for the nominal ``plant``.
    plant : TwoMassParams
        The nominal plant.
    param : str
        The varied parameter (``"J_load"``, ``"c_T"``, ... or ``"dead_time"``).
    value : float
        Its ratio to the nominal value (dead time: samples).

    Returns
    -------
    bool
        All closed-loop poles inside the unit circle.
    """
    rst = _rst_of(design)
    return rst.is_stable(varied_model(rst, plant, param, value))


def stability_boundary(design: GPCDesign | RST, plant: TwoMassParams, lo: float, hi: float,
                       param: str = "J_load", *, n_scan: int = 16,
                       rtol: float = 1e-6) -> tuple[float, float]:
    """``(min_stable_ratio, max_stable_ratio)``: the connected stable interval around the
    nominal ratio 1, clipped to ``[lo, hi]`` (``lo <= 1 <= hi``).

    From 1 outwards, ``n_scan`` geometric steps to each end locate the first unstable ratio;
    geometric bisection then narrows the bracket to a relative width ``rtol`` and the stable
    end is returned. If no instability is found the end of the range is returned (so a result
    equal to ``lo``/``hi`` means "stable up to the end of the range"). Returns ``(nan, nan)``
    if the nominal loop is unstable. For the dead time use :func:`max_stable_dead_time`.

    Parameters
    ----------
    design : GPCDesign or RST
        The fixed controller, designed for the nominal ``plant``.
    plant : TwoMassParams
        The nominal plant.
    lo, hi : float
        The search range of the ratio, ``0 < lo <= 1 <= hi``.
    param : str
        The varied parameter (a ratio parameter such as ``"J_load"`` or ``"c_T"``).
    n_scan : int
        Geometric scan steps from 1 to each end.
    rtol : float
        Relative width of the final bracket.

    Returns
    -------
    tuple of float
        ``(min_stable_ratio, max_stable_ratio)``.

    Examples
    --------
    >>> import gpcdrive as g
    >>> p = g.TwoMassParams.kiel2010()
    >>> d = g.design_gpc(g.discretize(p, 1 / 3000, 1), g.GPCSettings(N_p=150))
    >>> lo, hi = stability_boundary(d, p, 0.1, 10.0)
    >>> 0.1 <= lo < 1.0 <= hi <= 10.0
    True
    >>> bool(load_ratio_sweep(d, p, [lo * 0.99]).stable[0])  # just beyond: unstable
    False
    """
    if _check_param(param) == "dead_time":
        raise ParameterError("param", param, "a ratio parameter: " + ", ".join(RATIO_PARAMS))
    lo, hi = check_positive("lo", lo), check_positive("hi", hi)
    if not lo <= 1.0 <= hi:
        raise ParameterError("lo, hi", (lo, hi), "lo <= 1 <= hi (ratios around the nominal)")
    rst = _rst_of(design)
    if not is_stable_at(rst, plant, param, 1.0):
        return math.nan, math.nan

    def edge(end: float) -> float:
        if end == 1.0:
            return 1.0
        grid = np.geomspace(1.0, end, n_scan + 1)
        good = 1.0
        for r in grid[1:]:
            if is_stable_at(rst, plant, param, float(r)):
                good = float(r)
                continue
            bad = float(r)
            while abs(math.log(bad / good)) > rtol:
                mid = math.sqrt(good * bad)
                if is_stable_at(rst, plant, param, mid):
                    good = mid
                else:
                    bad = mid
            return good
        return float(end)

    return edge(lo), edge(hi)


def max_stable_dead_time(design: GPCDesign | RST, plant: TwoMassParams, d_max: int = 100) -> int:
    """Largest dead time (samples) such that every dead time from the design's d up to it
    gives a stable loop; ``-1`` if the nominal loop is unstable.

    Parameters
    ----------
    design : GPCDesign or RST
        The fixed controller, designed for the nominal ``plant``.
    plant : TwoMassParams
        The nominal plant.
    d_max : int
        Largest dead time tried (samples).

    Returns
    -------
    int
        The dead time in samples (``d_max`` if stable up to it).
    """
    rst = _rst_of(design)
    d_max = check_dead_time(d_max, "d_max")
    best = -1
    for d in range(rst.model.d, d_max + 1):
        if not is_stable_at(rst, plant, "dead_time", d):
            break
        best = d
    return best


# ---- small-gain margin -------------------------------------------------------------------------


class SmallGainResult(NamedTuple):
    """Small-gain robust-stability test of one plant variant.

    margin: ``1 / max_ω |Δ_m(e^{jω}) T_comp(e^{jω})|`` (inf if the variant equals the nominal
    plant); f_hz: frequency of the maximum (Hz); valid: Δ_m is stable (its poles — the real
    plant's poles except the common integrator and the nominal zeros — inside the unit circle)
    and causal (real dead time >= nominal), the premise of the theorem.
    """

    margin: float
    f_hz: float
    valid: bool


def multiplicative_uncertainty(nominal: DiscreteModel, real: DiscreteModel,
                               f_hz: np.ndarray) -> np.ndarray:
    """``Δ_m = (G_real - G_nom) / G_nom`` at ``f_hz`` (Hz), complex.

    Parameters
    ----------
    nominal, real : DiscreteModel
        The nominal and the real plant model (same ``Ts``).
    f_hz : ndarray
        Frequencies (Hz).

    Returns
    -------
    numpy.ndarray
        Complex Δ_m, one value per frequency.
    """
    nominal.check_timebase(real.Ts)
    z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * nominal.Ts)
    g_n = poly.evaluate(nominal.num, z) / poly.evaluate(nominal.A, z)
    g_r = poly.evaluate(real.num, z) / poly.evaluate(real.A, z)
    return g_r / g_n - 1.0


def small_gain_margin(rst: RST, real: DiscreteModel, nominal: DiscreteModel | None = None,
                      n_freq: int = 2000) -> SmallGainResult:
    """Small-gain margin of the loop ``rst`` (stable on ``nominal``, default ``rst.model``)
    against the variant ``real``.

    ``Δ_m T_comp = (G_real - G_nom) C/(1 + G_nom C)`` is evaluated in the cancelled form
    ``(num_r A_n - num_n A_r) S / (A_r P_n)`` so the nominal antiresonance zeros (nearly on the
    unit circle) do not amplify rounding errors.

    Parameters
    ----------
    rst : RST
        The controller.
    real : DiscreteModel
        The plant variant.
    nominal : DiscreteModel, optional
        The nominal plant (default ``rst.model``).
    n_freq : int
        Frequency grid size.

    Returns
    -------
    SmallGainResult
        The margin and where it is attained.
    """
    nom = rst.model if nominal is None else nominal
    nom.check_timebase(real.Ts)
    f = frequency_grid(nom.Ts, n_freq)
    z = np.exp(2j * np.pi * f * nom.Ts)
    diff = poly.add(poly.mul(real.num, nom.A), -poly.mul(nom.num, real.A))
    scale = max(float(np.max(np.abs(poly.mul(real.num, nom.A)))), 1e-300)
    if np.max(np.abs(diff)) <= 1e-13 * scale:
        return SmallGainResult(math.inf, math.nan, True)
    # P_n = R Δ A_n + N_n S evaluated factor by factor (its expanded form loses digits at z -> 1)
    P_n = (poly.evaluate(rst.R, z) * (1.0 - 1.0 / z) * poly.evaluate(nom.A, z)
           + poly.evaluate(nom.num, z) * poly.evaluate(rst.S, z))
    val = np.abs(poly.evaluate(diff, z) * poly.evaluate(rst.S, z)
                 / (poly.evaluate(real.A, z) * P_n))
    i = int(np.argmax(val))
    r_real = poly.roots_z(real.A)
    r_real = r_real[np.abs(r_real - 1.0) > 1e-6]
    inside = np.all(np.abs(np.concatenate([r_real, poly.roots_z(nom.B)])) < 1.0)
    valid = bool(inside and real.d >= nom.d)
    return SmallGainResult(float(1.0 / val[i]), float(f[i]), valid)
