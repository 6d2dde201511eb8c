"""Sensitivity functions: identities, the loop-delay convention, independent frequency responses."""

import numpy as np
import pytest
from scipy.signal import freqz, lfilter

import gpcdrive as g
from gpcdrive import poly
from gpcdrive.analysis.sensitivity import NAMES, frequency_grid, sensitivities

CASES = [
    dict(d=1, kw=dict(N_p=120, N_u=1, T_order=2)),
    dict(d=1, kw=dict(N_p=80, N_u=3, T_order=1, tau=0.9)),
    dict(d=2, kw=dict(N_p=100, N_u=2, T_order=0)),
    dict(d=0, kw=dict(N_p=60, N_u=1, T_order=2, tau=0.8)),
]


def _design(plant, case):
    model = g.discretize(plant, 1 / 3000, case["d"])
    return g.design_gpc(model, g.GPCSettings(**case["kw"]), warn_unstable=False)


def _rounding_bound(res):
    """Rounding bound of S + T_comp - 1 = (RΔA + NS - P)/P with P evaluated as RΔA + NS:
    a few eps times (|RΔA| + |NS|)/|P| (factor-wise evaluation, see sensitivity.py)."""
    return 64 * np.finfo(float).eps * (np.abs(res.S) + np.abs(res.T_comp) + 1.0)


@pytest.mark.parametrize("case", CASES)
def test_S_plus_T_is_one(plant, case):
    res = sensitivities(_design(plant, case).rst, n_freq=800)
    err = np.abs(res.S + res.T_comp - 1.0)
    # identity of the standard pair; tolerance from the conditioning of the evaluation
    assert np.all(err <= _rounding_bound(res))


@pytest.mark.parametrize("case", CASES)
def test_paper_forms_are_standard_forms_times_T(plant, case):
    des = _design(plant, case)
    res = sensitivities(des.rst, n_freq=800)
    # T(e^{jω}) evaluated independently (direct power sum, not Horner)
    w = 2 * np.pi * res.f_hz * res.Ts
    Tw = sum(c * np.exp(-1j * k * w) for k, c in enumerate(des.T))
    np.testing.assert_allclose(res.S_yn, Tw * res.S, rtol=1e-9)       # eq. (22) = T·S
    np.testing.assert_allclose(res.S_un, -Tw * res.CS, rtol=1e-9)     # eq. (21) = -T·CS
    np.testing.assert_allclose(res.S_G, res.T_comp, rtol=0, atol=0)   # eq. (20) = T_comp


@pytest.mark.parametrize("case", CASES)
def test_denominator_is_characteristic_polynomial(plant, case):
    des = _design(plant, case)
    variant = g.discretize(plant.with_load_ratio(1.3), 1 / 3000, case["d"])
    for p in (None, variant):
        res = sensitivities(des.rst, p, n_freq=64)
        np.testing.assert_array_equal(res.denominator, des.rst.characteristic_polynomial(p))


@pytest.mark.parametrize("case", CASES)
def test_against_independent_frequency_response(plant, case):
    # G and C from scipy.signal.freqz of the transfer functions; S = 1/(1+GC) etc.
    des = _design(plant, case)
    r, m = des.rst, des.model
    res = sensitivities(r, n_freq=400)
    w = 2 * np.pi * res.f_hz * res.Ts
    _, G = freqz(m.num, m.A, worN=w)
    _, C = freqz(r.S, np.convolve(r.R, [1.0, -1.0]), worN=w)
    L = G * C
    for name, ref in (("S", 1 / (1 + L)), ("T_comp", L / (1 + L)), ("CS", C / (1 + L))):
        # freqz evaluates the expanded polynomials: it loses digits where they nearly vanish
        # (z -> 1, the antiresonance); 1e-6 relative covers that on this grid
        np.testing.assert_allclose(getattr(res, name), ref, rtol=1e-6)


def test_full_loop_delay_convention_by_time_simulation(plant):
    # Independent time-domain loop: plant A y = z^-(d+1) B u + output disturbance v (a unit
    # step added to y), controller R Δu = -S y. The response of y to v must be the step
    # response of S = RΔA/P — with P = RΔA + z^-(d+1) B S (the full delay), not z^-1 B S.
    des = _design(plant, dict(d=2, kw=dict(N_p=100, N_u=1, T_order=1, tau=0.9)))
    r, m = des.rst, des.model
    n = 400
    x = np.zeros(n)   # plant output without disturbance
    y = np.zeros(n)   # measured = x + v
    u = np.zeros(n)
    du = np.zeros(n)
    v = np.ones(n)
    for t in range(n):
        x[t] = (sum(m.num[i] * u[t - i] for i in range(1, m.num.size) if t - i >= 0)
                - sum(m.A[i] * x[t - i] for i in range(1, m.A.size) if t - i >= 0))
        y[t] = x[t] + v[t]
        du[t] = (-sum(r.S[i] * y[t - i] for i in range(r.S.size) if t - i >= 0)
                 - sum(r.R[i] * du[t - i] for i in range(1, r.R.size) if t - i >= 0))
        u[t] = du[t] + (u[t - 1] if t else 0.0)
    res = sensitivities(r, n_freq=16)
    ref = lfilter(res.numerators["S"], res.denominator, v)
    # two recursions with poles near |z| = 1 accumulate rounding: 1e-8 of the signal scale
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-8 * np.max(np.abs(ref)))
    # the printed z^-1 form gives a different loop as soon as d > 0
    wrong = poly.add(poly.mul(r.R, poly.DELTA, m.A), poly.mul(poly.shift(m.B, 1), r.S))
    assert np.max(np.abs(lfilter(res.numerators["S"], wrong, v) - y)) > 1e-3


def test_at_and_peak(model):
    des = g.design_gpc(model, g.GPCSettings(N_p=150), warn_unstable=False)
    res = sensitivities(des.rst, n_freq=300)
    for name in NAMES:
        # .at evaluates the same rational function as the grid arrays
        np.testing.assert_allclose(res.at(name, res.f_hz[::37]), res.response(name)[::37],
                                   rtol=1e-10)
        pk_db, pk_hz = res.peak(name)
        grid_max = float(np.max(res.magnitude_db(name)))
        assert pk_db >= grid_max - 1e-12        # refinement never loses the grid maximum
        # a 20x denser independent grid does not find a higher value (within 0.01 dB)
        dense = sensitivities(des.rst, n_freq=6000)
        assert float(np.max(dense.magnitude_db(name))) <= pk_db + 1e-2
        assert res.f_hz[0] <= pk_hz <= 0.5 / model.Ts
        assert res.nyquist_db(name) == pytest.approx(
            20 * np.log10(abs(res.response(name)[-1])), abs=1e-9)
    s = res.summary()
    assert set(s) == set(NAMES)
    assert all(set(v) == {"peak_db", "peak_hz", "nyquist_db"} for v in s.values())


def test_grid_and_errors(model):
    f = frequency_grid(model.Ts, 50)
    assert f.size == 50 and f[-1] == 0.5 / model.Ts and np.all(np.diff(f) > 0)
    des = g.design_gpc(model, g.GPCSettings(N_p=60), warn_unstable=False)
    with pytest.raises(g.ParameterError):
        sensitivities(des.rst, n_freq=1)
    with pytest.raises(g.ParameterError):
        sensitivities(des.rst).peak("nope")
    with pytest.raises(ValueError):  # TimebaseError: another sampling time
        sensitivities(des.rst, g.discretize(g.TwoMassParams.kiel2010(), 1 / 2000, 1))
