"""Two-mass plant and its ZOH + dead-time discretisation."""

import math

import control
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.signal import cont2discrete

import gpcdrive as g
from gpcdrive.errors import ParameterError


def test_resonance_matches_paper(plant):
    # Paper section V: "resonance frequency ... approximately 40.3 Hz" (c_T = 1700, see README)
    assert plant.resonance_hz == pytest.approx(40.3, abs=0.05)
    # Table III as printed (c_T = 17000) gives 127 Hz (brief): the misprint
    assert plant.replace(c_T=17000.0).resonance_hz == pytest.approx(127.4, abs=0.5)


def test_resonance_equals_eigenvalues(plant):
    # independent: imaginary part of the eigenvalues of the undamped state matrix
    A, *_ = plant.replace(d_T=0.0).state_space()
    w = np.max(np.abs(np.linalg.eigvals(A).imag))
    assert w == pytest.approx(plant.resonance_rad_s, rel=1e-12)
    # antiresonance: zeros of the numerator J_load s^2 + d_T s + c_T with d_T = 0
    num, _ = plant.replace(d_T=0.0).tf_coefficients()
    assert np.max(np.abs(np.roots(num).imag)) == pytest.approx(plant.antiresonance_rad_s)


def test_tf_matches_state_space(plant):
    # eq. (3) times k_T vs the state-space model, evaluated at a few frequencies
    num, den = plant.tf_coefficients()
    A, B, C, D = plant.state_space()
    for w in (3.0, 100.0, 253.0, 2000.0):
        s = 1j * w
        tf = np.polyval(num, s) / np.polyval(den, s)
        ss = (C @ np.linalg.solve(s * np.eye(3) - A, B) + D)[0, 0]
        assert tf == pytest.approx(ss, rel=1e-12)


@pytest.mark.parametrize("d", [0, 1, 3])
@pytest.mark.parametrize("fs", [2000.0, 3000.0, 10000.0])
def test_zoh_matches_scipy_and_control(plant, d, fs):
    Ts = 1 / fs
    m = g.discretize(plant, Ts, d)
    num, den = plant.tf_coefficients()
    # scipy.signal.cont2discrete (independent implementation of the same ZOH)
    nz, dz, _ = cont2discrete((num, den), Ts, method="zoh")
    nz = np.atleast_1d(np.squeeze(nz))
    w = np.linspace(0.01, np.pi * 0.99, 50)
    z = np.exp(1j * w)
    ours = (g.poly.evaluate(m.num, z)) / g.poly.evaluate(m.A, z)
    ref = np.polyval(nz, z) / np.polyval(dz, z) * z ** (-d)
    assert np.allclose(ours, ref, rtol=1e-7, atol=0)
    # python-control sample_system, independent again
    sysd = control.sample_system(control.tf(num, den), Ts, method="zoh")
    ref2 = np.array([sysd(zi) for zi in z]).ravel() * z ** (-d)
    assert np.allclose(ours, ref2, rtol=1e-7, atol=0)


def test_zoh_step_response_equals_matrix_exponential(plant):
    # exact sampled step response of the continuous plant (matrix exponential), shifted by d
    Ts, d = 1 / 3000, 2
    m = g.discretize(plant, Ts, d)
    A, B, C, _ = plant.state_space()
    n = 300
    Phi = expm(A * Ts)
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3:] = A, B
    Gam = expm(M * Ts)[:3, 3:]
    x = np.zeros((3, 1))
    y = np.zeros(n)
    for k in range(n):
        y[k] = (C @ x)[0, 0]
        x = Phi @ x + Gam
    ref = np.concatenate([np.zeros(d), y[: n - d]])
    assert np.allclose(m.step_response(n), ref, rtol=1e-9, atol=1e-15)


def test_integrator_pole_is_exact(model):
    assert model.A[0] == 1.0
    assert abs(np.sum(model.A)) < 1e-14  # A(1) = 0: the rigid-body integrator at z = 1
    # DC gain of B/(A/(1-z^-1)) = k_T Ts / J_total (rigid body ramp slope per sample)
    p = g.TwoMassParams.kiel2010()
    A2 = np.polydiv(model.A, [1.0, -1.0])[0]  # z^3 A(z^-1) = (z - 1) z^2 A2(z^-1)
    assert np.sum(model.B) / np.sum(A2) == pytest.approx(p.k_T * model.Ts / p.J_total, rel=1e-9)


def test_time_constants_eq15(plant):
    tc = plant.time_constants(150.0, 36.0)
    assert tc["T_drive"] == pytest.approx(plant.J_drive * 150.0 / 36.0)
    assert tc["T_load"] == pytest.approx(plant.J_load * 150.0 / 36.0)
    assert tc["T_C"] == pytest.approx(36.0 / (plant.c_T * 150.0))
    assert plant.n_p_min(1 / 3000, 150.0, 36.0) == math.ceil(tc["T_load"] * 3000 - 1e-9)


@pytest.mark.parametrize(
    "field,kwargs",
    [
        ("plant.J_drive", dict(J_drive=0.0)),
        ("plant.J_load", dict(J_load=-1.0)),
        ("plant.c_T", dict(c_T=float("nan"))),
        ("plant.d_T", dict(d_T=-0.1)),
        ("plant.k_T", dict(k_T="abc")),
    ],
)
def test_bad_plant_values(plant, field, kwargs):
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")):
        plant.replace(**kwargs)


@pytest.mark.parametrize("d", [-1, 1.5, "2", True])
def test_bad_dead_time(plant, d):
    with pytest.raises(ParameterError, match="dead_time"):
        g.discretize(plant, 1e-3, d)


def test_bad_sampling_time(plant):
    with pytest.raises(ParameterError, match="Ts"):
        g.discretize(plant, 0.0, 1)
