"""A self-contained HTML report: figures embedded as PNG data URIs, tables, claims, config.

Cells are written for a reader, never as Python literals: ``None`` and nan become "—",
infinity "∞", booleans "yes"/"no", numbers are rounded (:func:`fmt_number`); column keys such
as ``settling_time_s`` get a label with their unit (:data:`LABELS`). Wide tables scroll
inside their own box; every figure carries a caption that says what it shows.
"""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from typing import Any

from gpcdrive.report.png import figure_png as png_bytes  # noqa: F401 (re-export)

LABELS = {
    "overshoot_pct": "overshoot [%]",
    "settling_time_s": "2 % settling time",
    "rise_time_s": "rise time 10-90 % [s]",
    "peak_shaft_torque_Nm": "peak |shaft torque| [Nm]",
    "peak_current_A": "peak |i_sq*| [A]",
    "final_speed_error": "final speed error [rad/s]",
    "iae": "IAE [rad]",
    "stable": "stable",
    "sim_stable": "stable (poles and simulation)",
    "max_pole_magnitude": "max |z|",
    "resonant_zeta": "resonant-pair damping ζ",
    "max_pole_magnitude_over_set": "worst max |z| over the set",
    "min_damping_over_set": "least resonant-pair damping ζ over the set",
    "min_damping_all_modes_over_set": "least damping ζ of any oscillatory pair over the set",
    "S_un_peak_db": "worst S_un peak [dB (A per rad/s)]",
    "S_yn_peak_db": "worst S_yn peak [dB]",
    "verified": "re-verified",
    "worst_overshoot_pct": "worst overshoot [%]",
    "worst_settling_time_s": "worst 2 % settling time",
    "worst_peak_shaft_torque_Nm": "peak |shaft torque| [Nm]",
    "worst_peak_current_A": "peak |i_sq*| [A]",
    "worst_final_speed_error": "largest final speed error [rad/s]",
    "delta": "δ", "lam": "λ", "Np": "N_p", "Nu": "N_u",
}
"""Column labels (with units) of the metric keys used in report tables."""


def label(key: str) -> str:
    """Reader's label of a column key (the key itself if it has none).

    Examples
    --------
    >>> label("settling_time_s"), label("ratio")
    ('2 % settling time', 'ratio')
    """
    return LABELS.get(key, key)


def fmt_number(v: float, digits: int = 4) -> str:
    """A number for a reader: "—" for nan, "∞" for infinity, "0" below 1e-9 in magnitude
    (rounding noise such as 2.842e-13), six digits near 1 (pole magnitudes: 0.99902 vs
    1.00006), else ``digits`` significant digits without an exponent between 1e-3 and 1e6.

    Examples
    --------
    >>> fmt_number(2.842e-13), fmt_number(0.9990214), fmt_number(1234.5678), fmt_number(1e-5)
    ('0', '0.999021', '1235', '1e-5')
    """
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if abs(v) < 1e-9:
        return "0"
    if abs(abs(v) - 1.0) < 0.01:
        return f"{v:.6g}"
    if 1e-3 <= abs(v) < 1e6:
        return f"{v:.{digits}g}" if abs(v) < 10 ** digits else f"{v:.0f}"
    return f"{v:.{max(digits - 2, 1)}g}".replace("e-0", "e-").replace("e+0", "e+")


def cell_text(c: Any) -> str:
    """Plain text of a table cell (see module docstring).

    Examples
    --------
    >>> [cell_text(x) for x in (None, True, float("inf"), 0.5, "a")]
    ['—', 'yes', '∞', '0.5', 'a']
    """
    if c is None:
        return "—"
    if isinstance(c, bool):
        return "yes" if c else "no"
    if isinstance(c, float):
        return fmt_number(c)
    return str(c)


@dataclass
class Table:
    """A table: header and rows of cells (see :func:`cell_text`); header keys with a
    :data:`LABELS` entry are shown by their label."""

    header: list[str]
    rows: list[list[Any]]
    caption: str = ""


@dataclass
class Claim:
    """One statement of the paper and whether gpcdrive reproduces it."""

    source: str  # e.g. "Sec. IV-A, Fig. 6"
    statement: str  # the paper's claim
    verdict: str  # "reproduced", "not reproduced", "partly reproduced"
    evidence: str  # the numbers
    assumptions: str = ""


@dataclass
class Section:
    """A report section with text, figures (name → PNG bytes, with a caption each in
    ``captions``) and tables."""

    title: str
    text: str = ""
    figures: dict[str, bytes] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    captions: dict[str, str] = field(default_factory=dict)


def _table(t: Table) -> str:
    head = "".join(f"<th>{html.escape(label(h))}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(cell_text(c))}</td>" for c in r)
                   + "</tr>" for r in t.rows)
    cap = f"<caption>{html.escape(t.caption)}</caption>" if t.caption else ""
    return (f"<div class='scroll'><table>{cap}<thead><tr>{head}</tr></thead>"
            f"<tbody>{body}</tbody></table></div>")


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
.scroll{max-width:100%;overflow-x:auto;margin:1em 0}
table{border-collapse:collapse;font-size:.92em}
td,th{border:1px solid #bbb;padding:.3em .6em;text-align:left;vertical-align:top}
th{background:#f0f0f0}caption{caption-side:top;text-align:left;font-style:italic;padding:.3em 0}
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
figcaption{font-size:.92em;color:#333;max-width:900px}
.v-reproduced{background:#e5f5e0}.v-not{background:#fde0dd}.v-partly{background:#fff7d6}
pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:.85em}
"""


def render(title: str, intro: str, claims: list[Claim], sections: list[Section],
           config_toml: str, meta: dict[str, str]) -> str:
    """The whole report as one HTML string (no external resources).

    Parameters
    ----------
    title, intro : str
        Page title; introduction (HTML allowed).
    claims : list of Claim
        The claims table.
    sections : list of Section
        Text, tables and captioned figures of each part.
    config_toml : str
        The configuration used (shown verbatim).
    meta : dict
        Version, date, wall time … (one line under the title).

    Returns
    -------
    str
        The HTML document.

    Examples
    --------
    >>> page = render("t", "", [], [Section("s", tables=[Table(["a"], [[None]])])], "", {})
    >>> "<td>—</td>" in page and "None" not in page
    True
    """
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
           f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{html.escape(title)}</h1>",
           "<p>" + " · ".join(f"{html.escape(k)}: {html.escape(v)}" for k, v in meta.items())
           + "</p>", f"<p>{intro}</p>", "<h2>Claims of the paper, one by one</h2>",
           "<div class='scroll'><table><thead><tr><th>source</th><th>paper says</th>"
           "<th>verdict</th><th>gpcdrive measured</th><th>assumptions</th></tr></thead><tbody>"]
    for c in claims:
        cls = ("v-reproduced" if c.verdict.startswith("reproduced") else
               "v-not" if c.verdict.startswith("not") else "v-partly")
        out.append(f"<tr class='{cls}'><td>{html.escape(c.source)}</td>"
                   f"<td>{html.escape(c.statement)}</td><td><b>{html.escape(c.verdict)}</b></td>"
                   f"<td>{html.escape(c.evidence)}</td><td>{html.escape(c.assumptions)}</td></tr>")
    out.append("</tbody></table></div>")
    for s in sections:
        out.append(f"<h2>{html.escape(s.title)}</h2>")
        if s.text:
            out.append(f"<p>{s.text}</p>")
        for t in s.tables:
            out.append(_table(t))
        for name, png in s.figures.items():
            b64 = base64.b64encode(png).decode("ascii")
            cap = s.captions.get(name) or s.title
            out.append(f"<figure><img alt='{html.escape(cap)}' "
                       f"src='data:image/png;base64,{b64}'>"
                       f"<figcaption>{html.escape(cap)} <small>({html.escape(name)})</small>"
                       f"</figcaption></figure>")
    out.append("<h2>Configuration used</h2><pre>" + html.escape(config_toml) + "</pre>")
    out.append("</body></html>")
    return "\n".join(out)
