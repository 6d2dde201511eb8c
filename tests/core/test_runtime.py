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


# ---- glitches: plausibility bound, no overflow, bounded recovery (issue #11, 5.1) ----------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from gpcdrive.codegen.verify import recovery_steps  # noqa: E402

W_MAX = 607.2  # rad/s: the config default 4 x plant.speed_rated_rad_s (151.8)
I_MAX = 8.0
TOL = 1e-3  # A
G_LAST = 300  # glitches happen in periods [20, G_LAST)


@pytest.fixture(scope="module")
def glitch_design():
    # N_p = 100 at 3 kHz: nominally stable, max |z| = 0.98992 (recovery within ~0.8 s)
    m = g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1)
    return g.design_gpc(m, g.GPCSettings(N_p=100), warn_unstable=False)


def glitch_loop(ctl, model, n, glitches, y0=40.0):
    """Closed loop against the design model (reference 40 -> 45 rad/s at period 10) with
    glitches {t: (kind, value)}: kind 'y' / 'w' replaces the measurement / reference,
    'u' applies the split compute/update path with ``value`` as the realised output (the
    plant gets it clipped to the limit, as a saturating actuator would)."""
    A, num = [float(a) for a in model.A], [float(b) for b in model.num]
    yh, uh = [y0] * 8, [0.0] * 8
    out = np.empty(n)
    lo, hi = ctl.limits
    for t in range(n):
        y = 0.0
        for j in range(1, len(num)):
            y += num[j] * uh[j - 1]
        for i in range(1, len(A)):
            y -= A[i] * yh[i - 1]
        w = 45.0 if t >= 10 else y0
        kind, val = glitches.get(t, ("", 0.0))
        if kind == "u":
            ctl.compute(y, w)
            ctl.update(val)
            u = min(max(val, lo), hi) if math.isfinite(val) else ctl.u
        else:
            u = ctl.step(val if kind == "y" else y, val if kind == "w" else w)
        yh = [y] + yh[:-1]
        uh = [u] + uh[:-1]
        out[t] = u
    return out


HUGE = [math.nan, math.inf, -math.inf, 1e300, -2e306, 1.78e308, 5e36, 1e6, W_MAX * 1.0001]
glitch_value = st.one_of(st.sampled_from(HUGE),
                         st.floats(-W_MAX, W_MAX, allow_nan=False))  # plausible but wrong
glitch = st.tuples(st.integers(20, G_LAST - 1), st.sampled_from(["y", "w", "u"]), glitch_value)


@pytest.mark.parametrize("cls", [g.RSTController, g.TimeDomainGPC])
@settings(max_examples=25, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(gl=st.lists(glitch, min_size=1, max_size=6))
def test_recovery_after_random_glitches(glitch_design, cls, gl):
    """After any glitch sequence the output is back within 1e-3 A of the glitch-free run
    within the stated bound N (``recovery_steps``), and stays finite within ±i_max meanwhile;
    no period after the glitches faults (no lock-up)."""
    d = glitch_design
    N = recovery_steps(d.rst, I_MAX, TOL)
    glitches = {t: (kind, val) for t, kind, val in gl}
    n = max(glitches) + N + 20
    ref = glitch_loop(cls(d, I_MAX, y0=40.0, y_max=W_MAX), d.model, n, {})
    ctl = cls(d, I_MAX, y0=40.0, y_max=W_MAX)
    u = glitch_loop(ctl, d.model, n, glitches)
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= I_MAX)
    t_rec = max(glitches) + N
    assert np.max(np.abs(u[t_rec:] - ref[t_rec:])) <= TOL
    held = ctl.fault_count
    ctl.step(45.0, 45.0)  # one more plausible period: no new fault
    assert ctl.fault_count == held and held <= len(glitches)


def test_recovery_bound_is_not_vacuous(glitch_design):
    """The worst plausible glitch really deviates (saturates) and needs most of N to recover:
    measured 1037 periods (0.35 s) for y = 600 rad/s once, against N = recovery_steps."""
    d = glitch_design
    N = recovery_steps(d.rst, I_MAX, TOL)
    n = 100 + N
    ref = glitch_loop(g.RSTController(d, I_MAX, y0=40.0, y_max=W_MAX), d.model, n, {})
    u = glitch_loop(g.RSTController(d, I_MAX, y0=40.0, y_max=W_MAX), d.model, n,
                    {100: ("y", 600.0)})
    err = np.abs(u - ref)
    assert err.max() == pytest.approx(2 * I_MAX)  # from one limit to the other
    last_bad = int(np.nonzero(err > TOL)[0][-1])
    assert 0.2 * N < last_bad - 100 < N


def test_issue_example_huge_realised_output_does_not_lock_up(model):
    """#11 5.1: c.compute(40, 40); c.update(1e308), then 30,000 x step(40, 40) used to fault
    29,999 times with u pinned at 8 A. Now the realised output is clamped to the limit: the run
    is exactly the one after a realised u = 8 A (a legitimate limit hit), never faults, and
    settles off the limit (open loop: y = w = 40 held, so v -> 0 and u comes to rest)."""
    d = g.design_gpc(model, g.GPCSettings(N_p=600), warn_unstable=False)
    runs = []
    for u_real in (1e308, 8.0):
        c = g.RSTController(d, u_max=8.0, y0=40.0)
        c.compute(40.0, 40.0)
        c.update(u_real)
        runs.append(c.run(np.full(30_000, 40.0), np.full(30_000, 40.0)))
        assert c.fault_count == 0  # a finite realised output is clamped, not a fault
    u = runs[0]
    np.testing.assert_array_equal(u, runs[1])
    assert np.all(np.isfinite(u)) and abs(u[-1]) < 8.0 and abs(u[-1] - u[-2]) < 1e-12
    # the huge finite samples of the campaign: held (state frozen), counted, no lock-up: the
    # periods after them equal a run that never saw them, bit for bit
    for cls in (g.RSTController, g.TimeDomainGPC):
        c = cls(d, u_max=8.0, y0=40.0)
        for bad in (2e306, -2e306, 5e36, 1e6):
            assert c.step(bad, 40.0) == 0.0 and c.step(40.0, bad) == 0.0
        assert c.fault_count == 8
        ys = 40.0 + np.sin(np.arange(200) / 7.0)
        out = c.run(ys, np.full(200, 41.0))
        ref = cls(d, u_max=8.0, y0=40.0).run(ys, np.full(200, 41.0))
        assert c.fault_count == 8
        np.testing.assert_array_equal(out, ref)


@pytest.mark.parametrize("cls", [g.RSTController, g.TimeDomainGPC])
def test_implausible_initial_state_and_bound_rejected(model, cls):
    d = g.design_gpc(model, g.GPCSettings(N_p=100), warn_unstable=False)
    for y0 in (1e308, -1e5, math.nan, math.inf):
        with pytest.raises(g.ParameterError, match="y0"):
            cls(d, u_max=8, y0=y0)
    for bad in (0.0, -1.0, math.nan, math.inf, 1e300, True, "x"):
        with pytest.raises(g.ParameterError, match="w_max_rad_s"):
            cls(d, u_max=8, y_max=bad)
    c = cls(d, u_max=8, y0=40.0, y_max=100.0)
    with pytest.raises(g.ParameterError, match="y0"):
        c.reset(100.5)
    assert c.step(100.0, 100.0) != 0.0 and not c.fault   # on the bound: used
    assert c.step(100.0001, 40.0) == c.u and c.fault       # beyond: held


def test_state_bound_holds_under_worst_case_inputs(model, rng):
    """state_bound: |v| stays below the analytic worst case under bang-bang inputs at the
    bound, and that worst case is far from overflow even in float."""
    from gpcdrive.control.rst import state_bound

    d = g.design_gpc(model, g.GPCSettings(N_p=100), warn_unstable=False)
    c = g.RSTController(d, u_max=8.0, y0=0.0, y_max=W_MAX)
    vmax = 0.0
    for _ in range(3000):
        c.step(float(rng.choice([-W_MAX, W_MAX])), float(rng.choice([-W_MAX, W_MAX])))
        vmax = max(vmax, abs(c.state[k.V_PEND]))
    bound = state_bound(d.rst, W_MAX, 8.0)
    # sound, and loose (measured vmax / bound ~ 2e-4: it treats every Δy as independent, while
    # Δy of a bounded y telescopes) — it only has to prove "no overflow"
    assert 0.0 < vmax <= bound < 1e-20 * np.finfo(np.float32).max
