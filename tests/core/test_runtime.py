"""Runtime controllers: RST form vs the literal law, limitation network, faults."""

import math

import numpy as np
import pytest

import gpcdrive as g
from gpcdrive.control import kernels as k


def closed_loop(model_plant, ctl, w, noise, y0=40.0, u0=0.0, limit_hook=None):
    """Run ctl against a discrete plant  A y = z^-(d+1) B u  (difference equation)."""
    A, num = model_plant.A, model_plant.num
    n = w.size
    y = np.full(n, y0)
    u = np.full(n, u0)
    for t in range(n):
        if t > 0:
            acc = -sum(A[i] * (y[t - i] - y0) for i in range(1, A.size) if t - i >= 0)
            acc += sum(num[i] * (u[t - i] - u0) for i in range(1, num.size) if t - i >= 0)
            y[t] = y0 + acc
        ym = y[t] + noise[t]
        if limit_hook is None:
            u[t] = ctl.step(ym, w[t])
        else:
            u[t] = limit_hook(ctl, ym, w[t])
    return y, u


def conditioning_bound(design, y_max):
    """Rounding bound for the literal law: eps · Σ|K_j| Σ|F_jk| · max|y_f| (see docstring).

    The literal law forms f_j = F_j y_f with y_f = y/T ≈ y/T(1) and coefficients F_jk that
    cancel to F_j(1) = T(1); its absolute rounding error per step is of order eps times
    Σ|K_j|·Σ_k|F_jk|·|y_f|. The RST increment form has no such cancellation.
    """
    F, _ = design.free_response_matrices()
    T1 = abs(np.sum(design.T))
    return np.finfo(float).eps * np.sum(np.abs(design.K) @ np.abs(F)) * y_max / T1


CASES = [
    dict(N_p=120, N_u=1, T_order=2),
    dict(N_p=120, N_u=1, T_order=1),
    dict(N_p=120, N_u=1, T_order=0),
    dict(N_p=120, N_u=3, T_order=2, lam=5.0),
    dict(N_p=80, N_u=2, T_order=1, tau=0.8, delta=2.0),
]


@pytest.mark.parametrize("kw", CASES)
@pytest.mark.parametrize("u_max", [1e6, 2.0])
def test_rst_equals_literal_law_in_closed_loop(model, plant, kw, u_max, rng):
    d = g.design_gpc(model, g.GPCSettings(**kw), warn_unstable=False)
    true_plant = g.discretize(plant.with_load_ratio(1.2), model.Ts, model.d)
    n = 1500
    w = np.where(np.arange(n) < 50, 40.0, 50.0)
    w[900:] = 35.0
    noise = rng.normal(0, 0.02, n)
    r = g.RSTController(d, u_max=u_max, y0=40.0)
    td = g.TimeDomainGPC(d, u_max=u_max, y0=40.0)
    # each controller in its own closed loop with the same plant, reference and noise: the loop
    # is stable, so rounding differences stay bounded (driving the literal law open-loop with
    # the RST loop's data would let them grow along the controller's own modes, roots of RΔ)
    _, u_rst = closed_loop(true_plant, r, w, noise)
    _, u_td = closed_loop(true_plant, td, w, noise)
    if u_max < 100:
        assert np.mean(np.abs(u_rst) >= u_max - 1e-12) > 0.02  # the limit really was active
    tol = 50 * conditioning_bound(d, 60.0) * np.arange(1, n + 1) ** 0.5
    err = np.abs(u_rst - u_td)
    assert np.all(err <= tol + 1e-12), (err.max(), tol.max())


def test_literal_law_closed_loop_itself(model, plant, rng):
    # and the literal law in its own closed loop stays on the same trajectory
    d = g.design_gpc(model, g.GPCSettings(N_p=150, N_u=1), warn_unstable=False)
    n = 600
    w = np.full(n, 45.0)
    noise = np.zeros(n)
    y1, u1 = closed_loop(model, g.RSTController(d, 3.0, y0=40.0), w, noise)
    y2, u2 = closed_loop(model, g.TimeDomainGPC(d, 3.0, y0=40.0), w, noise)
    assert np.max(np.abs(u1 - u2)) < 1e-7 * 3.0


def test_limit_never_exceeded_and_increment_is_clipped(model, rng):
    d = g.design_gpc(model, g.GPCSettings(N_p=100), warn_unstable=False)
    c = g.RSTController(d, u_max=1.5, y0=0.0)
    y = rng.normal(0, 20.0, 2000)
    u = c.run(y, rng.normal(0, 20.0, 2000))
    assert np.all(np.abs(u) <= 1.5)
    # the a-history holds the realised increments (eq. 11): last entry = u(t) - u(t-1)
    nt, nG = int(c.coef[0]), int(c.coef[1])
    a0 = c.state[k.RST_HIST + nt]
    assert a0 == pytest.approx(u[-1] - u[-2], abs=1e-15)
    assert nG >= 1


def test_compute_update_split_equals_step(model, rng):
    d = g.design_gpc(model, g.GPCSettings(N_p=100, N_u=2), warn_unstable=False)
    a = g.RSTController(d, u_max=2.0, y0=10.0)
    b = g.RSTController(d, u_max=2.0, y0=10.0)
    for _ in range(500):
        y, w = rng.normal(10, 2), rng.normal(10, 5)
        ua = a.step(y, w)
        ub = min(max(b.compute(y, w), -2.0), 2.0)
        b.update(ub)
        assert ua == ub
    # a caller's own, tighter limit is respected and fed back
    c = g.RSTController(d, u_max=2.0, y0=10.0)
    for _ in range(100):
        req = c.compute(rng.normal(10, 2), 30.0)
        c.update(min(max(req, -0.5), 0.5))
        assert abs(c.u) <= 0.5


@pytest.mark.parametrize("cls", [g.RSTController, g.TimeDomainGPC])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_measurement_holds_output(model, cls, bad, rng):
    d = g.design_gpc(model, g.GPCSettings(N_p=100), warn_unstable=False)
    c = cls(d, u_max=4.0, y0=40.0)
    ref = cls(d, u_max=4.0, y0=40.0)
    ys = rng.normal(40, 1, 300)
    for t in range(300):
        if t in (100, 101, 102):
            u_hold = c.u
            out = c.step(bad, 45.0)
            assert out == u_hold and math.isfinite(out) and abs(out) <= 4.0
            assert c.fault
            continue
        # state frozen during the fault: afterwards c continues exactly like ref
        assert c.step(ys[t], 45.0) == ref.step(ys[t], 45.0)
    assert c.fault_count == 3
    c.step(40.0, bad)
    assert c.fault_count == 4
    c.reset(40.0)
    assert not c.fault


def test_set_limit_and_bad_limits(model):
    d = g.design_gpc(model, g.GPCSettings(N_p=100), warn_unstable=False)
    c = g.RSTController(d, u_max=8.0)
    c.set_limit(1.0)
    assert abs(c.step(0.0, 1000.0)) <= 1.0
    for bad in (0.0, -1.0, math.nan, "x"):
        with pytest.raises(g.ParameterError, match="i_max"):
            g.RSTController(d, u_max=bad)


def test_bumpless_start(model):
    # in steady state (w = y = y0) the controller keeps its initial output
    d = g.design_gpc(model, g.GPCSettings(N_p=100), warn_unstable=False)
    for cls in (g.RSTController, g.TimeDomainGPC):
        c = cls(d, u_max=8.0, y0=40.0, u0=1.25)
        out = c.run(np.full(50, 40.0), np.full(50, 40.0))
        assert np.allclose(out, 1.25, atol=1e-9)
