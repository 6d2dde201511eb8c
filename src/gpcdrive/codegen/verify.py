"""Verification of generated C code against the Python runtime, with the system C compiler.

Used by the tests and the benchmark, and usable on your own toolchain (``CC`` / ``build(...,
cc=...)``): compile the generated controller with a small harness, drive both it and
:class:`~gpcdrive.control.rst.RSTController` with the same sequences, compare.

The harness reads commands on stdin, one per line, and prints one line per output::

    i y0 u0        gpc_init                       (no output)
    l u_max        gpc_set_limit                  (no output)
    s y w          gpc_step        -> "u fault fault_count"
    c y w          gpc_compute     -> "u_requested"
    u u_applied    gpc_update                     (no output)
    P nA A.. nN num.. y0 N   closed loop against A y = num u (num = z^-(d+1) B); then N lines
                   "w n dist": reference, additive measurement error (may be nan), input
                   disturbance (A) -> per step "u y"

Numbers are printed with %.17g (exact round trip of a double).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np

from gpcdrive import poly
from gpcdrive.codegen.c import CCode
from gpcdrive.control import kernels as k
from gpcdrive.control.rst import Y_MAX_DEFAULT, RSTController
from gpcdrive.design.rst import RST
from gpcdrive.plant.discrete import DiscreteModel

CC = shutil.which("cc")
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "@P@.h"

#define MAXN 64
int main(void)
{
    @P@_state_t s;
    char op[4];
    double a, b;
    @P@_init(&s, 0.0, 0.0);
    while (scanf("%3s", op) == 1) {
        if (op[0] == 'i') { if (scanf("%lf %lf", &a, &b) != 2) return 3; @P@_init(&s, a, b); }
        else if (op[0] == 'l') { if (scanf("%lf", &a) != 1) return 3; @P@_set_limit(&s, a); }
        else if (op[0] == 's') {
            double u;
            if (scanf("%lf %lf", &a, &b) != 2) return 3;
            u = @P@_step(&s, a, b);
            printf("%.17g %u %u\n", u, (unsigned)s.fault, (unsigned)s.fault_count);
        }
        else if (op[0] == 'c') {
            if (scanf("%lf %lf", &a, &b) != 2) return 3;
            printf("%.17g\n", @P@_compute(&s, a, b));
        }
        else if (op[0] == 'u') { if (scanf("%lf", &a) != 1) return 3; @P@_update(&s, a); }
        else if (op[0] == 'P') {
            double A[MAXN], num[MAXN], yh[MAXN], uh[MAXN], y0;
            int nA, nN, i, j;
            long N, t;
            if (scanf("%d", &nA) != 1 || nA > MAXN) return 3;
            for (i = 0; i < nA; ++i) if (scanf("%lf", &A[i]) != 1) return 3;
            if (scanf("%d", &nN) != 1 || nN > MAXN) return 3;
            for (i = 0; i < nN; ++i) if (scanf("%lf", &num[i]) != 1) return 3;
            if (scanf("%lf %ld", &y0, &N) != 2) return 3;
            for (i = 0; i < MAXN; ++i) { yh[i] = y0; uh[i] = 0.0; }
            @P@_init(&s, y0, 0.0);
            for (t = 0; t < N; ++t) {
                double w, n, dist, y = 0.0, u;
                if (scanf("%lf %lf %lf", &w, &n, &dist) != 3) return 3;
                for (j = 1; j < nN; ++j) y += num[j] * uh[j - 1];
                for (i = 1; i < nA; ++i) y -= A[i] * yh[i - 1];
                u = @P@_step(&s, y + n, w);
                for (i = nA - 1; i > 0; --i) yh[i] = yh[i - 1];
                yh[0] = y;
                for (j = nN - 1; j > 0; --j) uh[j] = uh[j - 1];
                uh[0] = u + dist;
                printf("%.17g %.17g\n", u, y);
            }
        }
        else return 4;
    }
    return 0;
}
"""


def build(code: CCode, directory: Path, extra_flags: tuple[str, ...] = (),
          cc: str | None = None) -> Path:
    """Write the generated files and the harness into ``directory``; compile; return the exe.

    ``cc`` defaults to ``cc`` on PATH; raises ``FileNotFoundError`` when there is none and
    ``subprocess.CalledProcessError`` (with the compiler's output) when compilation fails.
    """
    cc = cc or CC
    if cc is None:
        raise FileNotFoundError("no C compiler: `cc` is not on PATH")
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in code.files().items():
        (directory / name).write_text(text)
    (directory / "harness.c").write_text(HARNESS.replace("@P@", code.prefix))
    exe = directory / "harness"
    cmd = [cc, *CFLAGS, *extra_flags, "-o", str(exe), str(directory / "harness.c"),
           str(directory / code.source_name)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


def run(exe: Path, commands: list[str]) -> list[list[float]]:
    """Feed ``commands`` to the harness; the printed lines as lists of floats."""
    out = subprocess.run([str(exe)], input="\n".join(commands) + "\n", capture_output=True,
                         text=True, check=True, timeout=60)
    return [[float(x) for x in line.split()] for line in out.stdout.splitlines()]


def f17(x: float) -> str:
    """%.17g of x (exact round trip); nan/inf as C's strtod reads them."""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


def random_session(seed: int, n: int, i_max: float, y0: float = 40.0) -> list[tuple]:
    """A random command sequence: speed random walk, reference steps, saturation episodes
    (big reference jumps, limit changes), NaN / inf inputs, re-inits and split periods."""
    rng = np.random.default_rng(seed)
    cmds: list[tuple] = [("i", y0, 0.0)]
    y, w = y0, y0
    for _ in range(n):
        r = rng.random()
        if r < 0.01:
            w = y0 + rng.uniform(-30.0, 30.0)        # big step: saturates
        elif r < 0.03:
            w = w + rng.normal(0.0, 1.0)
        y += rng.normal(0.0, 0.05) + 0.002 * (w - y)
        ym, wm = y, w
        r2 = rng.random()
        if r2 < 0.01:
            ym = math.nan
        elif r2 < 0.013:
            wm = math.inf if rng.random() < 0.5 else -math.inf
        elif r2 < 0.016:
            wm = math.nan
        if rng.random() < 0.005:
            cmds.append(("l", float(rng.uniform(0.5, 2.0) * i_max)))
        if rng.random() < 0.001:
            cmds.append(("i", y, float(rng.uniform(-i_max, i_max))))
        if rng.random() < 0.05:
            cmds.append(("c", ym, wm))
            cmds.append(("u_ext", 0.5))  # external limiter at half the limit
        else:
            cmds.append(("s", ym, wm))
    return cmds


def python_reference(rst: RST, i_max: float, cmds: list[tuple],
                     y_max: float = Y_MAX_DEFAULT) -> tuple[list[str], list[list[float]]]:
    """Run ``cmds`` through the Python :class:`RSTController` (plausibility bound ``y_max``);
    returns the harness commands and the expected output lines."""
    ctl = RSTController(rst, u_max=i_max, y_max=y_max)
    lines: list[str] = []
    expect: list[list[float]] = []
    last_req = 0.0
    for c in cmds:
        if c[0] == "i":
            ctl = RSTController(rst, u_max=i_max, y0=c[1], u0=c[2], y_max=y_max)
            lines.append(f"i {f17(c[1])} {f17(c[2])}")
        elif c[0] == "l":
            ctl.set_limit(c[1])
            lines.append(f"l {f17(c[1])}")
        elif c[0] == "s":
            u = ctl.step(c[1], c[2])
            lines.append(f"s {f17(c[1])} {f17(c[2])}")
            expect.append([u, float(ctl.fault), float(ctl.fault_count)])
        elif c[0] == "c":
            last_req = ctl.compute(c[1], c[2])
            lines.append(f"c {f17(c[1])} {f17(c[2])}")
            expect.append([last_req])
        elif c[0] == "u_ext":
            lim = c[1] * ctl.limits[1]
            ua = min(max(last_req, -lim), lim)
            ctl.update(ua)
            lines.append(f"u {f17(ua)}")
    return lines, expect


def plant_commands(model: DiscreteModel, y0: float, w: np.ndarray, noise: np.ndarray,
                   dist: np.ndarray) -> list[str]:
    """The harness's closed-loop command for plant ``model`` (DiscreteModel)."""
    A, num = model.A, model.num
    head = (f"P {A.size} " + " ".join(f17(a) for a in A) + f" {num.size} "
            + " ".join(f17(b) for b in num) + f" {f17(y0)} {w.size}")
    return [head] + [f"{f17(a)} {f17(b)} {f17(c)}" for a, b, c in zip(w, noise, dist,
                                                                         strict=True)]


def plant_output(A: list[float], num: list[float], yh: list[float], uh: list[float]) -> float:
    """y(t) of the harness's plant ``A y = num u`` from the histories (newest first), with
    the same operations in the same order as the C harness (so the results agree bitwise)."""
    y = 0.0
    for j in range(1, len(num)):
        y += num[j] * uh[j - 1]
    for i in range(1, len(A)):
        y -= A[i] * yh[i - 1]
    return y


def python_closed_loop(rst: RST, i_max: float, model: DiscreteModel, y0: float,
                       w: np.ndarray, noise: np.ndarray, dist: np.ndarray,
                       y_max: float = Y_MAX_DEFAULT) -> np.ndarray:
    """The harness's closed loop in Python (same operation order), with RSTController."""
    A, num = [float(a) for a in model.A], [float(b) for b in model.num]
    yh, uh = [y0] * 64, [0.0] * 64
    ctl = RSTController(rst, u_max=i_max, y0=y0, u0=0.0, y_max=y_max)
    out = np.empty((w.size, 2))
    for t in range(w.size):
        y = plant_output(A, num, yh, uh)
        u = ctl.step(y + float(noise[t]), float(w[t]))
        yh = [y] + yh[:-1]
        uh = [u + float(dist[t])] + uh[:-1]
        out[t] = u, y
    return out


def recovery_steps(rst: RST, i_max: float, tol: float, margin: float = 1e3) -> int:
    """Stated recovery bound after a glitch: periods until the closed loop on the design model
    is back within ``tol`` (A) of the glitch-free run.

    ``ceil(ln(2 i_max margin / tol) / -ln ρ)`` with ρ the largest closed-loop pole magnitude:
    the deviation of the output is at most 2 i_max when the loop leaves saturation and then
    decays like ρ^t; ``margin`` (default 10³) covers the transient growth of a non-normal loop
    and the saturated phase of a plausible glitch (measured: docs/codegen.md).

    Parameters
    ----------
    rst : RST
        The controller (its nominal closed loop must be stable).
    i_max, tol : float
        Output limit and tolerance (A).
    margin : float
        Factor on the initial deviation.

    Returns
    -------
    int
        The number of periods.
    """
    rho = rst.max_pole_magnitude()
    if not rho < 1.0:
        raise ValueError(f"the nominal closed loop is not stable (max |z| = {rho})")
    return int(math.ceil(math.log(2.0 * i_max * margin / tol) / -math.log(rho)))


U32 = 2.0**-24  # unit roundoff of IEEE-754 binary32
F32 = np.float32


def float_error_bound(rst: RST, i_max: float, model: DiscreteModel, y0: float, w: np.ndarray,
                      noise: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
    """Reference closed loop (Python, double) and a first-order bound of the float controller's
    deviation from it, valid while the limit is inactive.

    Derivation (docs/codegen.md): the float controller is the exact one plus an equation error
    δ(t) on ``R Δu = g T w - S y`` (rounded coefficients, products and sums: ≤ γ_{k+3}·Σ|c_i x_i|
    by Higham's dot-product bound, k terms; the rounded integrator u = u(t-1) + v and increment
    a = u - u(t-1): ≤ u·Σ|T_i|·max|u| + u·Σ|Γ_i|·max|a|) and input roundings n_y, n_w (≤ u·|y|,
    u·|w|). With the plant ``A y = z^-(d+1) B u`` the error obeys
    ``e_u = A (δ - S n_y + g T n_w) / P`` (P the closed-loop polynomial), hence
    ``|e_u(t)| ≤ ||A/P||₁ max δ + ||S A/P||₁ max n_y + ||gT A/P||₁ max n_w``.
    """
    dev = rst.deviation_form()
    St, gTt, T, G = (np.asarray(dev[n], float) for n in ("St", "gTt", "T", "Gamma"))
    nt, nG, nS = T.size - 1, G.size, St.size
    kterms = 1 + St.size + gTt.size + nt + nG
    gam = (kterms + 3) * U32 / (1 - (kterms + 3) * U32)
    A, num = [float(a) for a in model.A], [float(b) for b in model.num]
    yh, uh = [y0] * 64, [0.0] * 64
    ctl = RSTController(rst, u_max=i_max, y0=y0, u0=0.0)
    out = np.empty((w.size, 2))
    dv_max = 0.0
    a_max = 0.0
    for t in range(w.size):
        y = plant_output(A, num, yh, uh)
        s = ctl.state
        sv = k.RST_HIST
        sa, sy = sv + nt, sv + nt + nG
        sw = sy + nS
        ym, wt = y + float(noise[t]), float(w[t])
        terms = (abs(dev["gT1"] * (wt - ym)) + abs(St[0] * (ym - s[k.RST_Y_PREV]))
                 + float(np.abs(St[1:]) @ np.abs(s[sy:sy + nS - 1]))
                 + abs(gTt[0] * (wt - s[k.RST_W_PREV]))
                 + float(np.abs(gTt[1:]) @ np.abs(s[sw:sw + gTt.size - 1]))
                 + float(np.abs(T[1:]) @ np.abs(s[sv:sv + nt]))
                 + float(np.abs(G) @ np.abs(s[sa:sa + nG])))
        u_prev = ctl.u
        u = ctl.step(ym, wt)
        dv_max = max(dv_max, gam * terms)
        a_max = max(a_max, abs(u - u_prev))
        yh = [y] + yh[:-1]
        uh = [u + float(dist[t])] + uh[:-1]
        out[t] = u, y
    N = w.size
    P = rst.characteristic_polynomial(model)
    l1 = lambda numer: float(np.sum(np.abs(poly.series(numer, P, N))))  # noqa: E731
    delta_max = (dv_max + U32 * float(np.sum(np.abs(T))) * float(np.max(np.abs(out[:, 0])))
                 + U32 * float(np.sum(np.abs(G))) * a_max)
    y_max = float(np.max(np.abs(out[:, 1] + np.nan_to_num(noise))))
    w_max = float(np.max(np.abs(w)))
    bound = (l1(model.A) * delta_max
             + l1(poly.mul(rst.S, model.A)) * U32 * y_max
             + l1(poly.mul(rst.reference_gain * rst.T, model.A)) * U32 * w_max)
    return out, bound


def float32_closed_loop(rst: RST, i_max: float, model: DiscreteModel, y0: float,
                        w: np.ndarray, noise: np.ndarray, dist: np.ndarray,
                        form: str = "increment", y_max: float = Y_MAX_DEFAULT) -> np.ndarray:
    """Outputs u of the harness's closed loop with a float32 controller emulated in numpy
    scalars (plant in double).

    ``increment``: the generated form (same operations in the same order as gpc.c, so it
    must agree with the compiled float code bit for bit), with the limitation network and
    the plausibility bound ``y_max`` (a sample that is not finite or beyond it is held).
    ``direct``: the textbook RST recursion R Δu = g T w - S y with the raw S coefficients
    (they cancel: S(1) = g T(1) ≈ 6e-4 while |S_i| ≈ 120), no limit: for comparison only.
    """
    dev = rst.deviation_form()
    A, num = [float(a) for a in model.A], [float(b) for b in model.num]
    yh, uh = [y0] * 64, [0.0] * 64
    out = np.empty(w.size)
    q = lambda a: [F32(x) for x in np.asarray(a, float)]  # noqa: E731
    if form == "increment":
        gT1, St, gTt = F32(dev["gT1"]), q(dev["St"]), q(dev["gTt"])
        T, G = q(np.asarray(dev["T"], float)[1:]), q(dev["Gamma"])
        vh, ah = [F32(0)] * len(T), [F32(0)] * len(G)
        dyh, dwh = [F32(0)] * (len(St) - 1), [F32(0)] * (len(gTt) - 1)
        yp = wp = F32(y0)
    else:
        R, S, gT = q(rst.R[1:]), q(rst.S), q(rst.reference_gain * rst.T)
        duh, yhc, whc = [F32(0)] * len(R), [F32(y0)] * len(S), [F32(y0)] * len(gT)
    up = F32(0)
    hi, lo = F32(i_max), -F32(i_max)
    ymax = F32(y_max)
    for t in range(w.size):
        y = plant_output(A, num, yh, uh)
        with np.errstate(over="ignore", invalid="ignore"):
            ym, wt = F32(y + float(noise[t])), F32(w[t])
        if form == "increment" and not (abs(ym) <= ymax and abs(wt) <= ymax):
            u = hi if up > hi else (lo if up < lo else up)  # held: state frozen
            yh = [y] + yh[:-1]
            uh = [float(u) + float(dist[t])] + uh[:-1]
            out[t] = float(u)
            continue
        if form == "increment":
            dy, dw = ym - yp, wt - wp
            v = gT1 * (wt - ym)
            v -= St[0] * dy
            for i in range(1, len(St)):
                v -= St[i] * dyh[i - 1]
            v += gTt[0] * dw
            for i in range(1, len(gTt)):
                v += gTt[i] * dwh[i - 1]
            for i in range(len(T)):
                v -= T[i] * vh[i]
            for i in range(len(G)):
                v -= G[i] * ah[i]
            u = up + v
            u = hi if u > hi else (lo if u < lo else u)
            vh = [v] + vh[:-1]
            ah = ([u - up] + ah[:-1]) if ah else ah
            dyh = ([dy] + dyh[:-1]) if dyh else dyh
            dwh = ([dw] + dwh[:-1]) if dwh else dwh
            yp, wp = ym, wt
        else:
            yhc = [ym] + yhc[:-1]
            whc = [wt] + whc[:-1]
            du = F32(0)
            for i in range(len(gT)):
                du += gT[i] * whc[i]
            for i in range(len(S)):
                du -= S[i] * yhc[i]
            for i in range(len(R)):
                du -= R[i] * duh[i]
            u = up + du
            duh = [du] + duh[:-1]
        up = u
        yh = [y] + yh[:-1]
        uh = [float(u) + float(dist[t])] + uh[:-1]
        out[t] = float(u)
    return out
