"""C99 code generation of the RST runtime with the limitation network (eq. 11).

The generated controller is the increment (deviation) form of
:meth:`gpcdrive.design.rst.RST.deviation_form`, statement for statement the recursion of the
numba kernels :func:`gpcdrive.control.kernels.rst_compute` / ``rst_update`` / ``rst_step``::

    v(t) = gT1·(w - y) - Σ S̃_i Δy(t-i) + Σ gT̃_i Δw(t-i) - Σ_{i>=1} T_i v(t-i)
           - Σ_{i>=1} Γ̄_{i-1} a(t-i)
    u(t) = clip(u(t-1) + v(t), u_lo, u_hi),   a(t) = u(t) - u(t-1)   (the *clipped* increment)

Same coefficient meaning, same order of the floating-point operations (so the double variant
reproduces the Python kernel to the last bit on IEEE-754 hardware without FMA contraction),
same fault behaviour (non-finite y or w, or |y|, |w| beyond the plausibility bound
``<PREFIX>_Y_MAX_RAD_S``: state frozen, output held at clip(u(t-1)), sticky fault flag and a
fault counter; the applied output clamped to the limits before it enters the state) and the
same bumpless start.

The output is plain C99: one header and one source, fixed-size arrays in a struct, the
coefficients ``static const``, no dynamic memory and no libc (``<stdint.h>`` only, a
freestanding header; the finiteness test reads the IEEE-754 exponent bits, so it does not rely
on ``isfinite``). It must not be compiled with ``-ffast-math`` (reassociation changes the
recursion; the source refuses to compile when ``__FAST_MATH__`` is defined).

Usage::

    code = generate_c(design, prefix="gpc", real="double", i_max_A=8.0, w_max_rad_s=607.2)
    (out / code.header_name).write_text(code.header)
    (out / code.source_name).write_text(code.source)
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from string import Template

import numpy as np

from gpcdrive import __version__
from gpcdrive.control.limits import I_MAX, check_i_max
from gpcdrive.control.rst import Y_MAX_DEFAULT, check_y_max, state_bound
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.two_mass import TwoMassParams

REALS = ("double", "float")
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}\Z")
_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while".split()
)


@dataclass(frozen=True)
class CCode:
    """Generated C text: ``header`` (``<prefix>.h``) and ``source`` (``<prefix>.c``)."""

    prefix: str
    real: str
    header: str
    source: str

    @property
    def header_name(self) -> str:
        """File name of the header."""
        return f"{self.prefix}.h"

    @property
    def source_name(self) -> str:
        """File name of the source."""
        return f"{self.prefix}.c"

    def files(self) -> dict[str, str]:
        """``{file name: text}`` of both files."""
        return {self.header_name: self.header, self.source_name: self.source}


def check_prefix(prefix: object) -> str:
    """A valid C identifier prefix (letter first, letters/digits/_, at most 31 chars).

    Parameters
    ----------
    prefix : object
        The prefix as given (``--prefix``).

    Returns
    -------
    str
        The prefix; else :class:`ParameterError`.
    """
    if not isinstance(prefix, str) or not _IDENT.match(prefix) or prefix in _C_KEYWORDS:
        raise ParameterError("--prefix", prefix,
                             "a C identifier: a letter, then up to 30 letters, digits or '_'")
    return prefix


def check_real(real: object) -> str:
    """``double`` or ``float``.

    Parameters
    ----------
    real : object
        The working precision as given.

    Returns
    -------
    str
        ``"double"`` or ``"float"``; else :class:`ParameterError`.
    """
    if real not in REALS:
        raise ParameterError("--float", real, "one of 'double', 'float'")
    return str(real)


def _literal(x: float, real: str) -> str:
    """Exact C literal of x in the target precision (shortest round-trip repr)."""
    if real == "float":
        v = float(np.float32(x))
        if not math.isfinite(v):
            raise ParameterError("coefficient", x, "a number representable in float")
        s = repr(v)
        return s + ("f" if ("." in s or "e" in s) else ".0f")
    v = float(x)
    s = repr(v)
    return s if ("." in s or "e" in s) else s + ".0"


def _array(name: str, values: np.ndarray, real: str, P: str) -> str:
    vals = ", ".join(_literal(v, real) for v in values)
    return f"static const {P}_real_t {name}[{values.size}] = {{{vals}}};"


def _comment(info: Mapping[str, str]) -> str:
    w = max((len(k) for k in info), default=0)
    lines = []
    for k, v in info.items():
        text = str(v).replace("*/", "* /")
        lines.append(f" *   {k.ljust(w)}  {text}")
    return "\n".join(lines)


@dataclass(frozen=True)
class _Sizes:
    nt: int  # past v terms: deg T
    nG: int  # past a terms: len Gamma
    nS: int  # len S~ (S~_0 multiplies Δy(t); nS - 1 past Δy)
    nW: int  # len gT~ (gT~_0 multiplies Δw(t); nW - 1 past Δw)


def _push(arr: str, n: int, value: str, unroll: bool = False) -> list[str]:
    """Statements shifting history ``arr`` (length n) and storing ``value`` at [0]."""
    if n == 0:
        return []
    out = []
    if n > 1 and unroll:
        out += [f"    {arr}[{i}] = {arr}[{i - 1}];" for i in range(n - 1, 0, -1)]
    elif n > 1:
        out.append(f"    for (i = {n - 1}; i > 0; --i) {{ {arr}[i] = {arr}[i - 1]; }}")
    out.append(f"    {arr}[0] = {value};")
    return out


def _loop(var: str, op: str, coef: str, hist: str, lo: int, hi: int, off: int,
          unroll: bool) -> list[str]:
    """``var op= coef[i] * hist[i - off]`` for i in [lo, hi): a loop, or unrolled statements
    (the same operations in the same order)."""
    if hi <= lo:
        return []
    if unroll:
        return [f"    {var} {op}= {coef}[{i}] * {hist}[{i - off}];" for i in range(lo, hi)]
    idx = "i - 1" if off == 1 else "i"
    return [f"    for (i = {lo}; i < {hi}; ++i) {{ {var} {op}= {coef}[i] * {hist}[{idx}]; }}"]


def _compute_body(z: _Sizes, P: str, unroll: bool = False) -> str:
    L = [
        f"    const {P}_real_t dy = y - s->y_prev;",
        f"    const {P}_real_t dw = w - s->w_prev;",
        f"    {P}_real_t v = {P}_gT1 * (w - y);",
    ]
    uses_i = (z.nS > 1 or z.nW > 1 or z.nt > 0 or z.nG > 0) and not unroll
    if uses_i:
        L.insert(0, "    int i;")
    L.append(f"    v -= {P}_St[0] * dy;")
    L += _loop("v", "-", f"{P}_St", "s->dy_hist", 1, z.nS, 1, unroll)
    L.append(f"    v += {P}_gTt[0] * dw;")
    L += _loop("v", "+", f"{P}_gTt", "s->dw_hist", 1, z.nW, 1, unroll)
    L += _loop("v", "-", f"{P}_T", "s->v_hist", 0, z.nt, 0, unroll)
    L += _loop("v", "-", f"{P}_Gamma", "s->a_hist", 0, z.nG, 0, unroll)
    return "\n".join(L)


def _update_body(z: _Sizes, P: str, unroll: bool = False) -> str:
    L: list[str] = []
    if max(z.nt, z.nG, z.nS - 1, z.nW - 1) > 1 and not unroll:
        L.append("    int i;")
    L += _push("s->v_hist", z.nt, "s->v_pend", unroll)
    L += _push("s->a_hist", z.nG, "a", unroll)
    L += _push("s->dy_hist", z.nS - 1, "s->y_pend - s->y_prev", unroll)
    L += _push("s->dw_hist", z.nW - 1, "s->w_pend - s->w_prev", unroll)
    return "\n".join(L)


_HEADER = Template("""\
/* ${P}.h: GPC speed controller in RST increment form with the a-posteriori limitation
 * network, generated by gpcdrive ${version} (`gpcdrive codegen`). Do not edit: regenerate.
 *
 * Design:
${info}
 *
 * Arithmetic: ${real}. Units: y, w in rad/s, u (i_sq*) in A, one call per period Ts.
 * C99, no dynamic memory, no libc. Do NOT compile with -ffast-math (or -Ofast): the recursion
 * relies on IEEE-754 evaluation order and the fault test on non-finite values.
 */
#ifndef ${GUARD}
#define ${GUARD}

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef ${real} ${P}_real_t;

#define ${UP}_TS_S ${Ts}         /* sampling time (s) */
#define ${UP}_I_MAX_A ${i_max}   /* default limit |u| <= i_max set by ${P}_init (A) */
#define ${UP}_Y_MAX_RAD_S ${y_max}   /* plausibility bound: |y|, |w| beyond it are held (rad/s) */

typedef struct {
    ${P}_real_t u_prev;               /* realised output u(t-1) (A) */
    ${P}_real_t u_lo, u_hi;           /* output limits (A) */
    ${P}_real_t y_prev, w_prev;       /* y(t-1), w(t-1) (rad/s) */
    ${P}_real_t v_hist[${dv}];          /* computed increments v(t-1..) (A) */
    ${P}_real_t a_hist[${da}];          /* realised (clipped) increments a(t-1..) (A) */
    ${P}_real_t dy_hist[${dy}];         /* dy(t-1..) (rad/s) */
    ${P}_real_t dw_hist[${dw}];         /* dw(t-1..) (rad/s) */
    ${P}_real_t v_pend, y_pend, w_pend; /* pending period between compute and update */
    ${P}_real_t y_max;                /* plausibility bound on |y|, |w| (rad/s) */
    uint32_t pending;               /* 0 none, 1 computed, 2 hold (fault) */
    uint32_t fault;                 /* sticky: 1 once y, w or u was not finite */
    uint32_t fault_count;           /* periods held because of a fault (saturating) */
} ${P}_state_t;

/* Bumpless start in steady state at speed y0 (rad/s) with output u0 (A); the limit is reset to
 * +-${UP}_I_MAX_A, u0 is clipped to it, the fault flag cleared. A non-finite y0 or u0, or
 * |y0| > ${UP}_Y_MAX_RAD_S, is replaced by 0 and the fault flag set. */
void ${P}_init(${P}_state_t *s, double y0, double u0);

/* The same with the symmetric limit |u| <= u_max (A) instead of ${UP}_I_MAX_A (u0 clipped to
 * it); a u_max that is not finite and > 0 is replaced by ${UP}_I_MAX_A and the fault flag set.
 * Equals the Python RSTController(design, u_max=u_max, y0=y0, u0=u0). */
void ${P}_reset(${P}_state_t *s, double y0, double u0, double u_max);

/* One control period: measured speed y, reference w (rad/s); returns the limited i_sq* (A).
 * Non-finite y or w, or |y| or |w| > ${UP}_Y_MAX_RAD_S: state frozen, last output held
 * (clipped to the limit), fault flag set; the next plausible sample continues normally. */
double ${P}_step(${P}_state_t *s, double y, double w);

/* Symmetric output limit |u| <= u_max (A); u_max must be finite and > 0 (else ignored). */
void ${P}_set_limit(${P}_state_t *s, double u_max);

/* Split period for an external limiter: the requested (unlimited) output, then the output
 * actually applied (clamped to the limit before it enters the state; non-finite: fault).
 * ${P}_step(s, y, w) == update(clip(compute(y, w))). */
double ${P}_compute(${P}_state_t *s, double y, double w);
void ${P}_update(${P}_state_t *s, double u_applied);

/* The same in the working precision (no conversions). */
${P}_real_t ${P}_step_real(${P}_state_t *s, ${P}_real_t y, ${P}_real_t w);

#ifdef __cplusplus
}
#endif

#endif /* ${GUARD} */
""")

_SOURCE = Template("""\
/* ${P}.c: generated by gpcdrive ${version} (`gpcdrive codegen`). Do not edit: regenerate.
 * RST increment form of the GPC (see ${P}.h), ${real} arithmetic:
 *   v(t) = gT1 (w - y) - sum St_i dy(t-i) + sum gTt_i dw(t-i) - sum T_i v(t-i)
 *          - sum Gamma_i a(t-1-i),   u(t) = clip(u(t-1) + v(t)),   a(t) = u(t) - u(t-1)
 */
#include "${P}.h"

#if defined(__FAST_MATH__)
#error "${P}.c must not be compiled with -ffast-math / -Ofast (IEEE-754 semantics required)"
#endif

/* compile-time check: the working type is the IEEE-754 format the finiteness test reads
 * (e.g. TI C2000 COFF has a 32-bit double: generate with --float float there) */
typedef char ${P}_real_is_ieee_${real}[(sizeof(${P}_real_t) == ${nbytes}) ? 1 : -1];

static const ${P}_real_t ${P}_gT1 = ${gT1};  /* g T(1) (A per rad/s) */
${arrays}

${finite_fns}

static inline ${P}_real_t ${P}_clip(${P}_real_t u, ${P}_real_t lo, ${P}_real_t hi)
{
    if (u > hi) { return hi; }
    if (u < lo) { return lo; }
    return u;
}

${plausible_fn}

void ${P}_reset(${P}_state_t *s, double y0, double u0, double u_max)
{
    ${P}_state_t z = {0};
    ${P}_real_t y = (${P}_real_t)y0;
    ${P}_real_t u = (${P}_real_t)u0;
    ${P}_real_t m = (${P}_real_t)u_max;
    int bad = 0;
    if (!${P}_plausible(y, (${P}_real_t)${UP}_Y_MAX_RAD_S)) { y = 0; bad = 1; }
    if (!${P}_finite(u)) { u = 0; bad = 1; }
    if (!(${P}_finite(m) && m > 0)) { m = (${P}_real_t)${UP}_I_MAX_A; bad = 1; }
    *s = z;
    s->y_max = (${P}_real_t)${UP}_Y_MAX_RAD_S;
    s->u_lo = -m;
    s->u_hi = m;
    s->u_prev = ${P}_clip(u, s->u_lo, s->u_hi);
    s->y_prev = y;
    s->w_prev = y;
    s->fault = bad ? 1u : 0u;
}

void ${P}_init(${P}_state_t *s, double y0, double u0)
{
    ${P}_reset(s, y0, u0, ${UP}_I_MAX_A);
}

void ${P}_set_limit(${P}_state_t *s, double u_max)
{
    ${P}_real_t m = (${P}_real_t)u_max;
    if (${P}_finite(m) && m > 0) {
        s->u_lo = -m;
        s->u_hi = m;
    }
}

static inline ${P}_real_t ${P}_compute_real(${P}_state_t *s, ${P}_real_t y, ${P}_real_t w)
{
    if (!(${P}_plausible(y, s->y_max) && ${P}_plausible(w, s->y_max))) {
        s->pending = 2u;
        return s->u_prev;
    }
    {
${compute}
        if (!${P}_finite(v)) {
            s->pending = 2u;
            return s->u_prev;
        }
        s->v_pend = v;
        s->y_pend = y;
        s->w_pend = w;
        s->pending = 1u;
        return s->u_prev + v;
    }
}

static inline void ${P}_update_real(${P}_state_t *s, ${P}_real_t u_applied)
{
    const uint32_t pend = s->pending;
    ${P}_real_t u;
    s->pending = 0u;
    if (pend == 2u || !${P}_finite(u_applied)) {
        s->fault = 1u;
        if (s->fault_count < 0xFFFFFFFFu) { s->fault_count++; }
        return;
    }
    if (pend != 1u) { return; }
    u = ${P}_clip(u_applied, s->u_lo, s->u_hi);
    {
${a_line}${update}
    }
    s->y_prev = s->y_pend;
    s->w_prev = s->w_pend;
    s->u_prev = u;
}

${P}_real_t ${P}_step_real(${P}_state_t *s, ${P}_real_t y, ${P}_real_t w)
{
    const ${P}_real_t u = ${P}_clip(${P}_compute_real(s, y, w), s->u_lo, s->u_hi);
    ${P}_update_real(s, u);
    return u;
}

double ${P}_step(${P}_state_t *s, double y, double w)
{
    return (double)${P}_step_real(s, (${P}_real_t)y, (${P}_real_t)w);
}

double ${P}_compute(${P}_state_t *s, double y, double w)
{
    return (double)${P}_compute_real(s, (${P}_real_t)y, (${P}_real_t)w);
}

void ${P}_update(${P}_state_t *s, double u_applied)
{
    ${P}_update_real(s, (${P}_real_t)u_applied);
}
""")

_FINITE = {
    "double": """\
/* finite <=> exponent bits not all ones (IEEE-754 binary64); no <math.h>, immune to
 * -ffinite-math-only folding of x != x */
static int {P}_finite(double x)
{{
    union {{ double d; uint64_t b; }} c;
    c.d = x;
    return (c.b & 0x7FF0000000000000u) != 0x7FF0000000000000u;
}}""",
    "float": """\
/* finite <=> exponent bits not all ones (IEEE-754 binary32); no <math.h> */
static int {P}_finite(float x)
{{
    union {{ float f; uint32_t b; }} c;
    c.f = x;
    return (c.b & 0x7F800000u) != 0x7F800000u;
}}""",
}


_PLAUSIBLE = {
    "double": """\
/* |x| <= bound for a finite bound >= 0, false for NaN and +-inf: the IEEE-754 bit patterns of
 * non-negative numbers are ordered like the numbers, and NaN/inf lie above every finite one
 * (an integer test: one AND and one compare, immune to -ffinite-math-only folding) */
static inline int {P}_plausible(double x, double bound)
{{
    union {{ double d; uint64_t b; }} cx, cb;
    cx.d = x;
    cb.d = bound;
    return (cx.b & 0x7FFFFFFFFFFFFFFFu) <= cb.b;
}}""",
    "float": """\
/* |x| <= bound for a finite bound >= 0, false for NaN and +-inf (IEEE-754 binary32 bit
 * patterns of non-negative numbers are ordered like the numbers; NaN/inf lie above) */
static inline int {P}_plausible(float x, float bound)
{{
    union {{ float f; uint32_t b; }} cx, cb;
    cx.f = x;
    cb.f = bound;
    return (cx.b & 0x7FFFFFFFu) <= cb.b;
}}""",
}


def _sizes(dev: Mapping[str, np.ndarray | float]) -> _Sizes:
    T = np.asarray(dev["T"], float)
    return _Sizes(nt=T.size - 1, nG=np.asarray(dev["Gamma"]).size,
                  nS=np.asarray(dev["St"]).size, nW=np.asarray(dev["gTt"]).size)


def generate_c(design: GPCDesign | RST, *, prefix: str = "gpc", real: str = "double",
               i_max_A: float = I_MAX.default, w_max_rad_s: float = Y_MAX_DEFAULT,
               plant: TwoMassParams | None = None, info: Mapping[str, str] | None = None,
               version: str = __version__, unroll: bool = False) -> CCode:
    """C99 header and source of a designed controller in increment form with the limitation
    network and the input plausibility bound.

    Parameters
    ----------
    design : GPCDesign or RST
        The designed controller (coefficients from :meth:`RST.deviation_form`).
    prefix : str
        Identifier prefix of every public name and of the file names (``gpc`` → ``gpc.h``).
    real : {"double", "float"}
        Working precision of state and coefficients (the API takes and returns double).
    i_max_A : float
        Default symmetric output limit set by ``<prefix>_init`` (A).
    w_max_rad_s : float
        Plausibility bound on |y| and |w| (rad/s): samples beyond it are held like a
        non-finite sample (must keep the worst-case state far below overflow).
    plant : TwoMassParams, optional
        The plant the design was made for; recorded in the comment header.
    info : mapping, optional
        ``{name: text}`` lines of the comment header (default: :func:`design_info`).
    version : str
        Generator version recorded in the comment header.
    unroll : bool
        Straight-line code (no loops) with the same operations in the same order: the same
        results bit for bit; used for the Cortex-M4 build.

    Returns
    -------
    CCode
        Header and source text.

    Examples
    --------
    >>> import gpcdrive as g
    >>> d = g.design_gpc(g.discretize(g.TwoMassParams.kiel2010(), 1 / 3000, 1),
    ...                  g.GPCSettings(N_p=150))
    >>> code = generate_c(d, prefix="spd", real="float")
    >>> sorted(code.files()), "typedef float spd_real_t;" in code.header
    (['spd.c', 'spd.h'], True)
    """
    P = check_prefix(prefix)
    real = check_real(real)
    i_max = check_i_max(i_max_A)
    rst = design.rst if isinstance(design, GPCDesign) else design
    dev = rst.deviation_form()
    for name in ("gT1", "gTt", "St", "T", "Gamma"):
        if not np.all(np.isfinite(np.asarray(dev[name], float))):
            raise ParameterError(f"rst.{name}", "non-finite", "finite coefficients")
    y_max = check_y_max(w_max_rad_s, state_bound(rst, 1.0, 0.0))
    if real == "float":
        y_max = float(np.float32(y_max))
    z = _sizes(dev)
    arrays = [
        _array(f"{P}_St", np.asarray(dev["St"], float), real, P)
        + "      /* S = S(1) + (1 - z^-1) St */",
        _array(f"{P}_gTt", np.asarray(dev["gTt"], float), real, P)
        + "     /* g T = g T(1) + (1 - z^-1) gTt */",
    ]
    if z.nt > 0:
        arrays.append(_array(f"{P}_T", np.asarray(dev["T"], float)[1:], real, P)
                      + "       /* T_1..T_nt */")
    if z.nG > 0:
        arrays.append(_array(f"{P}_Gamma", np.asarray(dev["Gamma"], float), real, P)
                      + "   /* R = T + z^-1 Gamma */")
    UP = P.upper()
    if info is None:
        info = design_info(design, plant, i_max, y_max)
    info_lines = dict(info)
    info_lines.setdefault("Ts", f"{rst.Ts!r} s (fs = {1.0 / rst.Ts:.10g} Hz)")
    info_lines["R"] = "[" + ", ".join(f"{c:.17g}" for c in rst.R) + "]"
    info_lines["S"] = "[" + ", ".join(f"{c:.17g}" for c in rst.S) + "]"
    info_lines["T"] = "[" + ", ".join(f"{c:.17g}" for c in rst.T) + "]"
    info_lines["g = sum K"] = f"{rst.reference_gain:.17g} A/(rad/s)"
    subs = dict(
        P=P, UP=UP, GUARD=f"{UP}_H_", real=real, version=version or "unknown",
        info=_comment(info_lines), Ts=repr(float(rst.Ts)), i_max=_literal(i_max, "double"),
        y_max=_literal(y_max, "double"),
        dv=max(z.nt, 1), da=max(z.nG, 1), dy=max(z.nS - 1, 1), dw=max(z.nW - 1, 1),
        gT1=_literal(float(dev["gT1"]), real), arrays="\n".join(arrays),
        finite_fns=_FINITE[real].format(P=P), nbytes=8 if real == "double" else 4,
        plausible_fn=_PLAUSIBLE[real].format(P=P),
        a_line=f"        const {P}_real_t a = u - s->u_prev;\n" if z.nG > 0 else "",
        compute=_indent(_compute_body(z, P, unroll), 4),
        update=_indent(_update_body(z, P, unroll), 4),
    )
    return CCode(prefix=P, real=real, header=_HEADER.substitute(subs),
                 source=_SOURCE.substitute(subs))


def _indent(text: str, n: int) -> str:
    pad = " " * n
    return "\n".join(pad + line if line else line for line in text.splitlines())


def _short(v: object, n: int = 6) -> str:
    """repr of a value; long lists abbreviated (first values and the count)."""
    if isinstance(v, list | tuple) and len(v) > n:
        return "[" + ", ".join(repr(x) for x in v[:n]) + f", ... ({len(v)} values)]"
    return repr(v)


def design_info(design: GPCDesign | RST, plant: TwoMassParams | None = None,
                i_max_A: float | None = None,
                w_max_rad_s: float | None = None) -> dict[str, str]:
    """The comment-header lines recording a design (plant, model, fs, Np, weights, limits).

    Parameters
    ----------
    design : GPCDesign or RST
        The design (an RST records only its model and sampling).
    plant : TwoMassParams, optional
        The physical plant the design was made for.
    i_max_A, w_max_rad_s : float, optional
        Output limit (A) and plausibility bound (rad/s) to record.

    Returns
    -------
    dict
        ``{name: text}``, in header order.
    """
    rst = design.rst if isinstance(design, GPCDesign) else design
    model = rst.model
    out: dict[str, str] = {}
    if plant is not None:
        p = plant
        out["plant"] = (f"two-mass: J_drive = {p.J_drive!r} kg m^2, J_load = {p.J_load!r} "
                        f"kg m^2, c_T = {p.c_T!r} Nm/rad, d_T = {p.d_T!r} Nm s/rad, k_T = "
                        f"{p.k_T!r} Nm/A (resonance {p.resonance_hz:.4g} Hz)")
    out["model"] = (f"ZOH, dead time d = {model.d}; A = "
                    + "[" + ", ".join(f"{a:.17g}" for a in model.A) + "], B = "
                    + "[" + ", ".join(f"{b:.17g}" for b in model.B) + "]")
    out["fs"] = f"{1.0 / model.Ts!r} Hz"
    if isinstance(design, GPCDesign):
        s = design.settings
        sc = s.scaling
        out["Np, Nu"] = f"{s.N_p}, {s.N_u} (N1 = {design.N1}, N2 = {design.N2})"
        out["lambda"] = _short(s.lam)
        out["delta"] = _short(s.delta)
        out["scaling"] = ("si" if (sc.y_base, sc.u_base) == (1.0, 1.0)
                          else f"pu (speed base {sc.y_base!r} rad/s, current base "
                               f"{sc.u_base!r} A)")
        out["T filter"] = (f"tau = {s.tau!r}, order {s.T_order}" if s.T is None
                           else f"explicit {_short(s.T)}")
    if i_max_A is not None:
        out["i_max"] = f"{float(i_max_A)!r} A"
    if w_max_rad_s is not None:
        out["w_max"] = f"{float(w_max_rad_s)!r} rad/s (plausibility bound on |y|, |w|)"
    return out
