"""Physics identities of the mechanics as integrated by the kernel's RK4 (rk4_period).

Free two-mass oscillation (no motor or load torque):
* energy E = ½J_d w_d² + ½J_l w_l² + ½c_T (|θ| - gap/2)₊² decreases exactly by the dissipated
  work ∫ (d_T Δw² [in contact] + friction·w) dt — only d_T (and friction) dissipates;
* total angular momentum J_d w_d + J_l w_l is conserved (a linear invariant: RK4 keeps it to
  rounding) without friction.
"""

import math

import numpy as np
import pytest

import gpcdrive.config as cfg
from gpcdrive.sim import kernels as sk
from gpcdrive.sim.mechanics import friction, pack_mechanics


def free_run(mp, x0, h, n):
    x = np.array(x0, float)
    xs = np.empty((n + 1, 3))
    xs[0] = x
    for i in range(n):
        sk.rk4_period(x, 0.0, 0.0, 0.0, 0.0, mp, h)
        xs[i + 1] = x
    return xs


def energy(p, hg, xs):
    el = np.maximum(np.abs(xs[:, 2]) - hg, 0.0)
    return 0.5 * p.J_drive * xs[:, 0] ** 2 + 0.5 * p.J_load * xs[:, 1] ** 2 + 0.5 * p.c_T * el**2


def dissipated_power(p, mp, hg, xs, fr):
    dw = xs[:, 0] - xs[:, 1]
    contact = np.abs(xs[:, 2]) > hg
    P = np.where(contact, p.d_T * dw**2, 0.0)
    if fr:
        P += np.array([friction(w, fr[0], fr[1], 1e-2) * w for w in xs[:, 0]])
        P += np.array([friction(w, fr[2], fr[3], 1e-2) * w for w in xs[:, 1]])
    return P


def simpson(y, h):
    n = y.size - 1
    assert n % 2 == 0
    return h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


@pytest.mark.parametrize("case", ["linear", "friction"])
def test_energy_balance_free_oscillation(case):
    p = cfg.load().plant()
    fr = (0.05, 0.002, 0.03, 0.001) if case == "friction" else ()
    mp = pack_mechanics(p, 0.0, *fr) if fr else pack_mechanics(p)
    h, n = 2e-5, 20000  # 0.4 s, omega_res h = 0.005
    xs = free_run(mp, [3.0, 1.0, 0.01], h, n)
    E = energy(p, 0.0, xs)
    D = simpson(dissipated_power(p, mp, 0.0, xs, fr), h)
    assert D > 0.3 * E[0]  # a real test: most oscillation energy (not the rigid-body part) goes
    assert abs((E[0] - E[-1]) - D) < 1e-7 * E[0]  # Simpson + RK4 errors ~1e-10 here


def test_energy_conserved_without_damping():
    p = cfg.load().plant().replace(d_T=0.0)
    xs = free_run(pack_mechanics(p), [3.0, 1.0, 0.01], 2e-5, 20000)
    E = energy(p, 0.0, xs)
    # RK4 energy drift for omega h = 0.005: ~(omega h)^6 per step -> 1e-10 relative
    assert np.max(np.abs(E - E[0])) < 1e-9 * E[0]


def test_backlash_is_conservative_without_damping():
    """d_T = 0: the dead zone stores no energy and dissipates none (torque continuous)."""
    p = cfg.load().plant().replace(d_T=0.0)
    hg = math.radians(2.52) / 2
    xs = free_run(pack_mechanics(p, backlash_deg=2.52), [3.0, -2.0, hg + 0.01], 2e-5, 20000)
    assert np.count_nonzero(np.diff(np.abs(xs[:, 2]) > hg)) >= 4
    E = energy(p, hg, xs)
    # a kink in the torque's slope at each contact costs RK4 its order there (locally O(h^3)
    # instead of O(h^5)): measured 1.7e-6 relative over 34 crossings; smooth case: 1e-10
    assert np.max(np.abs(E - E[0])) < 1e-5 * E[0]


def test_energy_balance_with_backlash():
    p = cfg.load().plant()
    hg = math.radians(2.52) / 2
    mp = pack_mechanics(p, backlash_deg=2.52)
    h, n = 2e-5, 20000
    xs = free_run(mp, [3.0, -2.0, hg + 0.01], h, n)
    crossings = np.count_nonzero(np.diff(np.abs(xs[:, 2]) > hg))
    assert crossings >= 4  # the twist leaves and re-enters contact several times
    E = energy(p, hg, xs)
    P = dissipated_power(p, mp, hg, xs, ())
    D = simpson(P, h)
    assert D > 0.05 * E[0]
    # d_T*dw^2 jumps at each contact change: the quadrature (and RK4) err by up to one
    # sample of the jump per crossing
    bound = crossings * p.d_T * np.max((xs[:, 0] - xs[:, 1]) ** 2) * h
    assert abs((E[0] - E[-1]) - D) < bound
    assert bound < 0.02 * D  # ... still tight enough to mean something (measured: 0.09 % D)


def test_momentum_conserved_without_friction():
    p = cfg.load().plant()
    mp = pack_mechanics(p, backlash_deg=5.0)
    xs = free_run(mp, [3.0, -2.0, 0.05], 1e-4, 5000)
    L = p.J_drive * xs[:, 0] + p.J_load * xs[:, 1]
    np.testing.assert_allclose(L, L[0], rtol=0, atol=1e-13)


def test_motor_angle_increment_is_rk4_of_phi():
    """Δphi returned by rk4_period equals the RK4 of the augmented state (phi' = w_drive)."""
    p = cfg.load().plant()
    mp = pack_mechanics(p)
    Ac, Bc, _, _ = p.state_space()
    A4 = np.zeros((4, 4))
    A4[:3, :3] = Ac
    A4[3, 0] = 1.0
    b4 = np.r_[Bc[:, 0], 0.0]
    u, h = 1.3, 1e-3
    z = np.array([2.0, 1.0, 0.004, 0.0])

    def f(v):
        return A4 @ v + b4 * u

    k1 = f(z)
    k2 = f(z + h / 2 * k1)
    k3 = f(z + h / 2 * k2)
    k4 = f(z + h * k3)
    z1 = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x = z[:3].copy()
    dphi = sk.rk4_period(x, p.k_T * u, p.k_T * u, p.k_T * u, 0.0, mp, h)
    np.testing.assert_allclose(x, z1[:3], rtol=1e-13)
    assert dphi == pytest.approx(z1[3], rel=1e-13)
