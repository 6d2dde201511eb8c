"""Robustness: poles vs an independent state-space loop, bisection boundary, damping, small gain."""

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq, linear_sum_assignment
from scipy.signal import BadCoefficients, tf2ss

import gpcdrive as g
from gpcdrive import poly
from gpcdrive.analysis.robustness import (
    is_stable_at,
    load_ratio_sweep,
    max_stable_dead_time,
    multiplicative_uncertainty,
    parameter_sweep,
    resonant_pole_damping,
    small_gain_margin,
    stability_boundary,
)
from gpcdrive.analysis.sensitivity import sensitivities

TS = 1 / 3000


@pytest.fixture(scope="module")
def design():
    """The paper's operating point (Np = 600, λ = 20, δ = 0.4, T = (1 - 0.97 z^-1)^2)."""
    return g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), TS, 1), g.GPCSettings())


def _ss(num_zinv, den_zinv):
    """scipy state-space realisation of NUM(z^-1)/DEN(z^-1) (equal-length = positive powers)."""
    n = max(len(num_zinv), len(den_zinv))
    with warnings.catch_warnings():  # leading zeros of the delayed numerator are intended
        warnings.simplefilter("ignore", BadCoefficients)
        return tf2ss(np.pad(num_zinv, (0, n - len(num_zinv))),
                     np.pad(den_zinv, (0, n - len(den_zinv))))


def closed_loop_eigenvalues(rst, plant):
    """Plant z^-(d+1)B/A and controller u = -S/(RΔ) y as two state-space systems, interconnected."""
    Ap, Bp, Cp, Dp = _ss(plant.num, plant.A)
    Ac, Bc, Cc, Dc = _ss(-rst.S, poly.mul(rst.R, poly.DELTA))
    assert np.allclose(Dp, 0.0)  # strictly proper plant (ZOH + dead time)
    top = np.hstack([Ap + Bp @ Dc @ Cp, Bp @ Cc])
    bottom = np.hstack([Bc @ Cp, Ac])
    return np.linalg.eigvals(np.vstack([top, bottom]))


def _match(a, b):
    a = a[np.abs(a) > 1e-6]
    b = b[np.abs(b) > 1e-6]
    assert a.size == b.size
    r, c = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
    return np.max(np.abs(a[r] - b[c]))


@pytest.mark.parametrize("ratio", [0.8, 1.3, 2.0])
@pytest.mark.parametrize("d_real", [1, 3])
def test_poles_equal_state_space_eigenvalues(design, ratio, d_real):
    plant = g.discretize(g.TwoMassParams.kiel2010().with_load_ratio(ratio), TS, d_real)
    eig = closed_loop_eigenvalues(design.rst, plant)
    poles = design.rst.poles(plant)
    # simple poles: agreement to rounding (well separated for these variants)
    assert _match(poles, eig) < 1e-7
    # and the characteristic polynomials agree coefficient by coefficient
    P = design.rst.characteristic_polynomial(plant)
    cp = np.real(np.poly(eig))
    cp = cp[: P.size] if cp.size >= P.size else np.pad(cp, (0, P.size - cp.size))
    np.testing.assert_allclose(cp, P, atol=1e-9 * np.max(np.abs(P)))


def test_nominal_double_pole_of_T(design):
    # nominal loop: the T roots (double at 0.97) are closed-loop poles; a double root is only
    # determined to ~sqrt(eps)·scale, so the comparison tolerance is 1e-5 there
    eig = closed_loop_eigenvalues(design.rst, design.model)
    assert _match(design.rst.poles(), eig) < 1e-5
    assert np.min(np.abs(design.rst.poles() - 0.97)) < 1e-5


def test_sweep_matches_direct_computation(design, plant):
    ratios = np.linspace(0.5, 1.5, 11)
    rob = load_ratio_sweep(design, plant, ratios, n_freq=256)
    for k, r in enumerate(ratios):
        m = g.discretize(plant.with_load_ratio(r), TS, 1)
        assert rob.max_pole_magnitude[k] == pytest.approx(design.rst.max_pole_magnitude(m),
                                                          rel=1e-14)
        assert rob.stable[k] == design.rst.is_stable(m)
        # tracked branches are a permutation of the poles of that ratio
        assert _match(rob.poles[k], design.rst.poles(m)) < 1e-12
    # tracking: consecutive points of a branch are close (no jumps between branches)
    steps = np.abs(np.diff(rob.poles, axis=0))
    assert np.max(steps) < 0.02
    # the critical columns are upper-half-plane pairs with the largest magnitudes
    assert len(rob.critical) == 2
    assert np.all(rob.poles[:, rob.critical[0]].imag > 0)
    np.testing.assert_allclose(rob.critical_magnitudes[:, 0], rob.max_pole_magnitude)


def test_bisection_boundary_between_grid_points(design, plant):
    ratios = np.linspace(0.5, 1.5, 11)
    rob = load_ratio_sweep(design, plant, ratios, n_freq=64)
    lo, hi = stability_boundary(design, plant, 0.5, 1.5)
    # the boundary lies between the largest unstable and the smallest stable grid point
    unstable_below = ratios[(~rob.stable) & (ratios < 1)]
    stable_grid = ratios[rob.stable & (ratios < 1)]
    assert unstable_below.size > 0
    assert unstable_below.max() < lo <= stable_grid.min()
    assert is_stable_at(design, plant, "J_load", lo)
    assert not is_stable_at(design, plant, "J_load", lo * (1 - 1e-5))
    # independent method: root of max|z| - 1 by Brent's method
    def f(r):
        return design.rst.max_pole_magnitude(g.discretize(plant.with_load_ratio(r), TS, 1)) - 1

    ref = brentq(f, unstable_below.max(), stable_grid.min(), xtol=1e-10)
    assert lo == pytest.approx(ref, rel=2e-6)
    assert hi == 1.5 and rob.stable[-1]  # no boundary above: the end of the range


@pytest.mark.parametrize("param", ["c_T", "k_T", "J_drive"])
def test_boundary_other_parameters(design, plant, param):
    lo, hi = stability_boundary(design, plant, 0.25, 4.0, param)
    for end, r in ((0.25, lo), (4.0, hi)):
        assert is_stable_at(design, plant, param, r)
        if r != end:  # a boundary inside the range: just beyond it is unstable
            beyond = r * (1 - 1e-5) if r < 1 else r * (1 + 1e-5)
            assert not is_stable_at(design, plant, param, beyond)
    rob = parameter_sweep(design, plant, param, [lo, 1.0, hi], n_freq=64)
    assert np.all(rob.stable)


def test_dead_time(design, plant):
    dmax = max_stable_dead_time(design, plant, 10)
    assert dmax >= design.model.d
    assert design.rst.is_stable(design.model.with_dead_time(dmax))
    if dmax < 10:
        assert not design.rst.is_stable(design.model.with_dead_time(dmax + 1))
    rob = parameter_sweep(design, plant, "dead_time", [0, 1, 2, 3], n_freq=64)
    assert list(rob.stable) == [design.rst.is_stable(design.model.with_dead_time(d))
                                for d in range(4)]


def test_resonant_damping_recovers_known_poles():
    # poles built from known s = -ζ ω_n ± j ω_n sqrt(1-ζ²): 40 Hz with ζ = 0.05 and a slow
    # 2 Hz pair with ζ = 0.7, plus real poles and a negative real pole (no pair)
    def pair(f, zeta):
        wn = 2 * np.pi * f
        s = -zeta * wn + 1j * wn * math.sqrt(1 - zeta ** 2)
        return [np.exp(s * TS), np.exp(np.conj(s) * TS)]

    poles = np.array(pair(40.0, 0.05) + pair(2.0, 0.7) + [0.97, 0.5, -0.3])
    r = resonant_pole_damping(poles, TS)
    assert r.zeta == pytest.approx(0.05, rel=1e-10)
    assert r.f_n_hz == pytest.approx(40.0, rel=1e-10)
    slow = resonant_pole_damping(poles, TS, f_hint_hz=1.0)
    assert slow.zeta == pytest.approx(0.7, rel=1e-10)
    none = resonant_pole_damping(np.array([0.9, 0.5]), TS)
    assert none.zeta == 1.0 and math.isnan(none.z.real)


def test_small_gain_margin(design, plant):
    nominal = design.model
    # identity: the nominal plant itself has no uncertainty
    assert small_gain_margin(design.rst, nominal).margin == math.inf
    ratios = [0.7, 0.9, 1.1, 1.3]
    for r in ratios:
        real = g.discretize(plant.with_load_ratio(r), TS, 1)
        sg = small_gain_margin(design.rst, real, n_freq=1000)
        assert sg.valid
        # the cancelled form equals the direct product Δ_m·T_comp where both are well defined
        sens = sensitivities(design.rst, n_freq=1000)
        direct = np.abs(multiplicative_uncertainty(nominal, real, sens.f_hz) * sens.T_comp)
        ok = np.abs(sens.f_hz - plant.antiresonance_hz) > 2.0
        assert 1 / np.max(direct[ok]) >= sg.margin * (1 - 1e-6)
        # small-gain theorem: margin > 1 implies a stable loop
        if sg.margin > 1:
            assert design.rst.is_stable(real)


def test_errors(design, plant):
    with pytest.raises(g.ParameterError):
        stability_boundary(design, plant, 1.2, 2.0)
    with pytest.raises(g.ParameterError):
        parameter_sweep(design, plant, "stiffness", [1.0])
    with pytest.raises(g.ParameterError):
        stability_boundary(design, plant, 0.5, 2.0, "dead_time")
