"""Induction-machine model: preset, inverse-Γ reduction, steady state, power balance.

Expected values come from identities of the T-equivalent circuit (flux-linkage form, written
out independently here), an independent ODE solution (scipy solve_ivp of the flux-linkage
model) and the preset's defining choice L_m/L_r = 0.95.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gpcdrive.errors import ParameterError
from gpcdrive.plant.induction import (
    InductionMachineParams,
    im_deriv,
    im_torque,
    steady_state_elec,
)
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim import foc_kernel as fk
from gpcdrive.sim.mechanics import pack_mechanics

M = InductionMachineParams.kiel_5p5kw()


def t_circuit_deriv(m, i_s, psi_r, u, w_m):
    """Independent T-circuit model with flux linkages: returns (di_s/dt, dpsi_r/dt, torque)."""
    i_r = (psi_r - m.L_m * i_s) / m.L_r
    psi_s = m.L_s * i_s + m.L_m * i_r
    dpsi_s = u - m.R_s * i_s
    dpsi_r = -m.R_r * i_r + 1j * m.pole_pairs * w_m * psi_r
    det = m.L_s * m.L_r - m.L_m**2
    di_s = (m.L_r * dpsi_s - m.L_m * dpsi_r) / det
    torque = 1.5 * m.pole_pairs * (psi_s.real * i_s.imag - psi_s.imag * i_s.real)
    return di_s, dpsi_r, torque, i_r


def test_preset_torque_constant():
    # issue: 1.5 p (L_m/L_r) Psi_R at 0.6 Vs = 1.5 * 2 * 0.95 * 0.6 = 1.71 Nm/A (design k_T)
    assert M.k_r == pytest.approx(0.95, rel=1e-14)
    assert M.k_T(0.6) == pytest.approx(1.71, rel=1e-14)
    assert TwoMassParams.kiel2010().k_T == pytest.approx(M.k_T(0.6), rel=1e-14)
    # inverse-Gamma identities: L_sigma = sigma L_s, L_M = k_r L_m
    assert M.L_sigma == pytest.approx(M.sigma * M.L_s, rel=1e-12)
    assert M.inverse_gamma["L_M"] == pytest.approx(M.L_m**2 / M.L_r, rel=1e-12)


def test_derivative_matches_t_circuit(rng):
    ip = M.pack()
    for _ in range(20):
        i_s = complex(*rng.normal(0, 5, 2))
        psi = complex(*rng.normal(0, 0.5, 2))
        u = complex(*rng.normal(0, 200, 2))
        w_m = rng.normal(0, 100)
        x = np.array([i_s.real, i_s.imag, psi.real, psi.imag])
        dx = np.zeros(4)
        im_deriv(x, 0, u.real, u.imag, w_m, ip, dx)
        di, dpsi, torque, _ = t_circuit_deriv(M, i_s, psi, u, w_m)
        np.testing.assert_allclose(dx, [di.real, di.imag, dpsi.real, dpsi.imag],
                                   rtol=1e-10, atol=1e-9)
        # torque from stator flux x stator current (independent of the k_r psi_r form)
        assert im_torque(x, 0, ip) == pytest.approx(torque, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("i_sq, w_m", [(0.0, 40.0), (5.0, 40.0), (-3.0, 120.0), (4.0, 0.0)])
def test_steady_state_rotates_and_balances_power(i_sq, w_m):
    psi = 0.6
    x = steady_state_elec(M, psi, i_sq, theta=0.3)
    u_d, u_q = M.steady_state_voltage(psi, i_sq, w_m)
    u = complex(u_d, u_q) * np.exp(0.3j)
    dx = np.zeros(4)
    im_deriv(x, 0, u.real, u.imag, w_m, M.pack(), dx)
    # steady state in the flux frame <=> d/dt x = j w_s x in the stationary frame
    w_s = M.pole_pairs * w_m + M.slip_speed(psi, i_sq)
    i_s, psi_r = complex(x[0], x[1]), complex(x[2], x[3])
    np.testing.assert_allclose(dx, [(1j * w_s * i_s).real, (1j * w_s * i_s).imag,
                                    (1j * w_s * psi_r).real, (1j * w_s * psi_r).imag],
                               atol=1e-9)
    # power balance: 1.5 Re(u i*) = copper losses + air-gap torque * mechanical speed
    torque = im_torque(x, 0, M.pack())
    assert torque == pytest.approx(M.k_T(psi) * i_sq, abs=1e-12)
    _, _, _, i_r = t_circuit_deriv(M, i_s, psi_r, u, w_m)
    p_in = 1.5 * (u * i_s.conjugate()).real
    p_loss = 1.5 * (M.R_s * abs(i_s) ** 2 + M.R_r * abs(i_r) ** 2)
    assert p_in == pytest.approx(p_loss + torque * w_m, rel=1e-10, abs=1e-9)


def test_rk4_trajectory_matches_solve_ivp():
    """Kernel RK4 (drive_rk4, locked rotor by a huge inertia) vs solve_ivp of the T-circuit."""
    p = TwoMassParams(1e12, 1e12, 1700.0, 0.0, 1.0)
    mp = pack_mechanics(p)
    ip = M.pack()
    w_m = 30.0
    u = complex(40.0, -25.0)  # constant voltage vector (DC injection)
    x = np.zeros(fk.N_X)
    x[fk.X_WD] = x[fk.X_WL] = w_m
    h, n = 1e-5, 5000
    for _ in range(n // 10):
        fk.drive_period(x, u.real, u.imag, 0.0, ip, mp, h, 10)

    def rhs(_t, y):
        di, dpsi, _, _ = t_circuit_deriv(M, complex(y[0], y[1]), complex(y[2], y[3]), u, w_m)
        return [di.real, di.imag, dpsi.real, dpsi.imag]

    sol = solve_ivp(rhs, (0, n * h), [0, 0, 0, 0], rtol=1e-11, atol=1e-12, method="DOP853")
    e = fk.X_ELEC
    np.testing.assert_allclose(x[e:e + 4], sol.y[:, -1], rtol=1e-7, atol=1e-8)
    assert x[fk.X_WD] == pytest.approx(w_m, abs=1e-9)  # locked: the inertia is 1e12 kg m^2
    assert x[fk.X_PHI] == pytest.approx(w_m * n * h, rel=1e-12)


def test_validation_names_the_field():
    with pytest.raises(ParameterError, match="machine.R_s"):
        M.replace(R_s=-1.0)
    with pytest.raises(ParameterError, match="machine.pole_pairs"):
        M.replace(pole_pairs=0)
    with pytest.raises(ParameterError, match="psi_R"):
        M.k_T(0.0)
    assert math.isfinite(M.tau_sigma)


def test_scalar_joint_derivative_equals_array_form(rng):
    """The kernel's register form vs im_deriv + mechanics.two_mass_deriv (backlash, friction)."""
    p = TwoMassParams.kiel2010()
    mp = pack_mechanics(p, 2.52, 0.3, 0.01, 0.2, 0.02)
    ip = M.pack()
    for _ in range(50):
        x = np.concatenate([rng.normal(0, 50, 2), rng.normal(0, 0.05, 1), rng.normal(0, 5, 2),
                            rng.normal(0, 0.5, 2), [0.0]])
        u_a, u_b, ml = rng.normal(0, 200), rng.normal(0, 200), rng.normal(0, 10)
        dx = np.zeros(fk.N_X)
        fk.joint_deriv_array(x, u_a, u_b, ml, ip, mp, dx)
        d = fk.joint_deriv(*x[:7], u_a, u_b, ml, ip, mp, 1 / p.J_drive, 1 / p.J_load)
        np.testing.assert_allclose(d, dx[:7], rtol=1e-12, atol=1e-9)
        assert dx[fk.X_PHI] == x[fk.X_WD]
    # one RK4 step of the register form vs a textbook RK4 on the array form
    x = np.array([40.0, 39.0, 0.03, 3.0, 1.0, 0.6, 0.1, 0.0])
    h = 1e-4
    k = []
    for c, prev in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
        xs = x if prev is None else x + c * h * k[prev]
        dx = np.zeros(fk.N_X)
        fk.joint_deriv_array(xs, 100.0, -50.0, 2.0, ip, mp, dx)
        k.append(dx)
    expected = x + h / 6 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
    y = x.copy()
    fk.drive_rk4(y, 100.0, -50.0, 2.0, ip, mp, h)
    np.testing.assert_allclose(y, expected, rtol=1e-13, atol=1e-13)
