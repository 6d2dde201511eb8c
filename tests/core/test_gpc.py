"""GPC design: Diophantine identities, predictor, gain vector vs brute-force cost (9), RST form."""

import warnings

import numpy as np
import pytest

import gpcdrive as g
from gpcdrive import poly
from gpcdrive.design.gpc import _Series
from gpcdrive.errors import ParameterError, UnstableDesignWarning

SETTINGS = [
    dict(N_p=60, N_u=1, T_order=2),
    dict(N_p=60, N_u=4, T_order=1, tau=0.9),
    dict(N_p=45, N_u=3, T_order=0, lam=[1.0, 2.0, 3.0]),
    dict(N_p=50, N_u=2, T=(1.0, -1.2, 0.5, -0.05), N1=3, N2=40),
]


def carima_simulate(model, du, e, T):
    """Independent CARIMA simulation: ΔA y(t) = z^-d B Δu(t-1) + T e(t), zero initial state."""
    At = np.convolve(model.A, [1.0, -1.0])
    Bb = model.B_delayed
    n = du.size
    y = np.zeros(n)
    for t in range(n):
        acc = sum(T[i] * e[t - i] for i in range(T.size) if t - i >= 0)
        acc += sum(Bb[i] * du[t - 1 - i] for i in range(Bb.size) if t - 1 - i >= 0)
        acc -= sum(At[i] * y[t - i] for i in range(1, At.size) if t - i >= 0)
        y[t] = acc
    return y


def filt(x, T):
    """x / T(z^-1) from zero initial state."""
    out = np.zeros_like(x)
    for t in range(x.size):
        out[t] = x[t] - sum(T[i] * out[t - i] for i in range(1, T.size) if t - i >= 0)
    return out


@pytest.mark.parametrize("kw", SETTINGS)
def test_diophantine_identities_every_j(model, kw):
    d = g.design_gpc(model, g.GPCSettings(**kw), warn_unstable=False)
    F, Gm = d.free_response_matrices()
    At = poly.mul(model.A, poly.DELTA)
    for row, j in enumerate(range(d.N1, d.N2 + 1)):
        # reference: plain long division (poly.diophantine), independent of the closed form
        E, Fref = poly.diophantine(d.T, At, j)
        n = max(F.shape[1], Fref.size)
        assert np.allclose(np.pad(F[row], (0, n - F.shape[1])), np.pad(Fref, (0, n - Fref.size)),
                           rtol=1e-10, atol=1e-10 * np.max(np.abs(Fref)))
        # identity T = E ΔA + z^-j F
        rhs = poly.add(poly.mul(E, At), poly.shift(F[row], j))
        assert np.allclose(poly.add(rhs, -d.T), 0.0, atol=1e-9 * np.max(np.abs(rhs)))
        # second identity E z^-d B = G T + z^-j Γ with G = g_0..g_{j-1}
        lhs = poly.mul(E, model.B_delayed)
        rhs2 = poly.add(poly.mul(d.g[:j], d.T), poly.shift(Gm[row], j))
        diff = poly.add(lhs, -rhs2)
        assert np.max(np.abs(diff)) <= 1e-9 * max(1.0, np.max(np.abs(lhs)))


@pytest.mark.parametrize("kw", SETTINGS)
def test_free_response_equals_simulation(model, kw, rng):
    # Past: random input moves and CARIMA noise; future: Δu = 0, e = 0.
    # Then y(t+j) equals the free response f_j exactly (the prediction error E_j e(t+j) = 0).
    d = g.design_gpc(model, g.GPCSettings(**kw), warn_unstable=False)
    T = d.T
    t0, n = 150, 150 + d.N2 + 1
    du = np.zeros(n)
    du[:t0] = rng.normal(0, 1.0, t0)
    e = np.zeros(n)
    e[:t0 + 1] = rng.normal(0, 0.01, t0 + 1)
    y = carima_simulate(model, du, e, T)
    yf, duf = filt(y, T), filt(du, T)
    F, Gm = d.free_response_matrices()
    f = F @ yf[t0 - np.arange(F.shape[1])] + Gm @ duf[t0 - 1 - np.arange(Gm.shape[1])]
    ref = y[t0 + np.arange(d.N1, d.N2 + 1)]
    assert np.allclose(f, ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))


def brute_force_first_move(model, s: g.GPCSettings, rng):
    """Minimise cost (9) by least squares over all N_u moves, predictions by simulation."""
    N1, N2 = s.horizons(model.d)
    Nu = s.N_u
    T = np.asarray(s.T)
    t0 = 100
    n = t0 + N2 + 1
    du_past = np.zeros(n)
    du_past[:t0] = rng.normal(0, 1.0, t0)
    e = np.zeros(n)
    e[:t0 + 1] = rng.normal(0, 0.01, t0 + 1)
    w = 3.0

    def future(moves):
        du = du_past.copy()
        du[t0:t0 + Nu] = moves
        return carima_simulate(model, du, e, T)[t0 + np.arange(N1, N2 + 1)]

    base = future(np.zeros(Nu))
    cols = np.column_stack([future(np.eye(Nu)[k]) - base for k in range(Nu)])
    delta = np.broadcast_to(np.asarray(s.delta, float), (N2 - N1 + 1,))
    lam = np.broadcast_to(np.asarray(s.lam, float), (Nu,))
    Amat = np.vstack([np.sqrt(delta)[:, None] * cols, np.diag(np.sqrt(lam))])
    b = np.concatenate([np.sqrt(delta) * (w - base), np.zeros(Nu)])
    x, *_ = np.linalg.lstsq(Amat, b, rcond=None)
    # the same state, filtered signals for the design's law
    y = carima_simulate(model, du_past, e, T)
    return x[0], (w, filt(y, T), filt(du_past, T), t0)


WEIGHTED = dict(N_p=30, N_u=2, delta=list(np.linspace(0.1, 2, 30)))


@pytest.mark.parametrize("kw", SETTINGS + [WEIGHTED])
def test_gain_equals_brute_force_least_squares(model, kw, rng):
    s = g.GPCSettings(**kw)
    d = g.design_gpc(model, s, warn_unstable=False)
    x0, (w, yf, duf, t0) = brute_force_first_move(model, s, rng)
    F, Gm = d.free_response_matrices()
    f = F @ yf[t0 - np.arange(F.shape[1])] + Gm @ duf[t0 - 1 - np.arange(Gm.shape[1])]
    du = d.K @ (w - f)
    assert du == pytest.approx(x0, rel=1e-7, abs=1e-12)


def test_per_unit_scaling_changes_weights_not_units(model):
    s_si = g.GPCSettings(N_p=100)
    base_w, base_i = 150.0, 8.0
    # per-unit design with lam, delta rescaled so the cost is identical to the SI one
    s_pu = g.GPCSettings(N_p=100, lam=20.0 * base_i**2, delta=0.4 * base_w**2,
                         scaling=g.Scaling.per_unit(base_w, base_i))
    d1 = g.design_gpc(model, s_si, warn_unstable=False)
    d2 = g.design_gpc(model, s_pu, warn_unstable=False)
    assert np.allclose(d1.K, d2.K, rtol=1e-10)
    assert np.allclose(d1.S, d2.S, rtol=1e-8)
    assert np.allclose(d1.R, d2.R, rtol=1e-10)


@pytest.mark.parametrize("kw", SETTINGS)
def test_integral_action(model, kw):
    d = g.design_gpc(model, g.GPCSettings(**kw), warn_unstable=False)
    # S(1) = g T(1) (F_j(1) = T(1) because ΔA(1) = 0)
    assert abs(d.rst.integral_action_residual) < 1e-12


@pytest.mark.parametrize("kw", SETTINGS)
def test_rst_degrees_do_not_depend_on_horizon(model, kw):
    d1 = g.design_gpc(model, g.GPCSettings(**kw), warn_unstable=False)
    d2 = g.design_gpc(model, g.GPCSettings(**{**kw, "N_p": 300, "N2": None}), warn_unstable=False)
    assert d1.rst.R.size == d2.rst.R.size and d1.rst.S.size == d2.rst.S.size
    assert d1.R[0] == 1.0


@pytest.mark.parametrize("Nu", [1, 3])
def test_T_filter_adds_its_roots_to_closed_loop(model, Nu):
    # Known GPC property (Clarke & Mohtadi 1989): P_cl = T · P_c with P_c the T = 1 loop.
    dT = g.design_gpc(model, g.GPCSettings(N_p=300, N_u=Nu), warn_unstable=False)
    d1 = g.design_gpc(model, g.GPCSettings(N_p=300, N_u=Nu, T_order=0), warn_unstable=False)
    assert np.allclose(dT.K, d1.K, rtol=1e-12)  # K does not depend on T
    P = dT.rst.characteristic_polynomial()
    Q = poly.mul(d1.rst.characteristic_polynomial(), dT.T)
    n = max(P.size, Q.size)
    assert np.allclose(np.pad(P, (0, n - P.size)), np.pad(Q, (0, n - Q.size)),
                       atol=1e-9 * np.max(np.abs(Q)))


def test_design_work_is_linear_in_horizon(model):
    # no Np x Np objects: the design keeps only vectors of length ~Np
    d = g.design_gpc(model, g.GPCSettings(N_p=20000), warn_unstable=False)
    assert d.K.shape == (20000,) and d.g.shape == (20000,)
    ser = _Series.of(model, d.T, 20000)
    assert ser.h.ndim == 1


def test_unstable_design_warns(model):
    with pytest.warns(UnstableDesignWarning, match="unstable"):
        d = g.design_gpc(model, g.GPCSettings(N_p=200))  # λ=20, δ=0.4: max |z| slightly > 1
    assert not d.rst.stable


@pytest.mark.parametrize(
    "field,kw",
    [
        ("gpc.lam", dict(lam=0.0)),
        ("gpc.lam", dict(lam=-1.0)),
        ("gpc.delta", dict(delta=0.0)),
        ("gpc.delta", dict(delta=float("nan"))),
        ("gpc.tau", dict(tau=1.0)),
        ("gpc.tau", dict(tau=-0.1)),
        ("gpc.T_order", dict(T_order=1.5)),
        ("gpc.Np", dict(N_p=0)),
        ("gpc.Nu", dict(N_u=0)),
        ("gpc.N1", dict(N_p=10, N1=11)),
        ("gpc.T", dict(T=(1.0, -1.5))),
        ("gpc.T", dict(T=(2.0, -0.5))),
    ],
)
def test_bad_settings(model, field, kw):
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")):
        s = g.GPCSettings(**kw)
        g.design_gpc(model, s, warn_unstable=False)


def test_bad_horizons(model):
    with pytest.raises(ParameterError, match=r"gpc\.Nu"):
        g.design_gpc(model, g.GPCSettings(N_p=10, N_u=11), warn_unstable=False)
    with pytest.raises(ParameterError, match=r"gpc\.delta"):
        g.design_gpc(model, g.GPCSettings(N_p=10, delta=[1.0, 2.0]), warn_unstable=False)
    with pytest.raises(ParameterError, match=r"gpc\.lam"):
        g.design_gpc(model, g.GPCSettings(N_p=10, N_u=2, lam=[1.0]), warn_unstable=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError, match=r"gpc\.Np"):
            g.design_gpc(model.with_dead_time(5), g.GPCSettings(N_p=3))
