"""A self-contained HTML report: figures embedded as PNG data URIs, tables, claims, config."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from typing import Any

from gpcdrive.report.png import figure_png as png_bytes  # noqa: F401 (re-export)


@dataclass
class Table:
    """A table: header and rows of cells (numbers are formatted with 4 significant digits)."""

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
    """A report section with text, figures (name → PNG bytes) and tables."""

    title: str
    text: str = ""
    figures: dict[str, bytes] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)


def _cell(c: Any) -> str:
    if isinstance(c, bool):
        return "yes" if c else "no"
    if isinstance(c, float):
        # pole magnitudes near the unit circle need more digits to tell 0.99902 from 1.00006
        return f"{c:.6g}" if abs(abs(c) - 1.0) < 0.01 else f"{c:.4g}"
    return html.escape(str(c))


def _table(t: Table) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in r) + "</tr>" for r in t.rows)
    cap = f"<caption>{html.escape(t.caption)}</caption>" if t.caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:1em 0;font-size:.92em}
td,th{border:1px solid #bbb;padding:.3em .6em;text-align:left;vertical-align:top}
th{background:#f0f0f0}caption{caption-side:top;text-align:left;font-style:italic;padding:.3em 0}
img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
.v-reproduced{background:#e5f5e0}.v-not{background:#fde0dd}.v-partly{background:#fff7d6}
pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:.85em}
"""


def render(title: str, intro: str, claims: list[Claim], sections: list[Section],
           config_toml: str, meta: dict[str, str]) -> str:
    """The whole report as one HTML string (no external resources)."""
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
           f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{html.escape(title)}</h1>",
           "<p>" + " · ".join(f"{html.escape(k)}: {html.escape(v)}" for k, v in meta.items())
           + "</p>", f"<p>{intro}</p>", "<h2>Claims of the paper, one by one</h2>",
           "<table><thead><tr><th>source</th><th>paper says</th><th>verdict</th>"
           "<th>gpcdrive measured</th><th>assumptions</th></tr></thead><tbody>"]
    for c in claims:
        cls = ("v-reproduced" if c.verdict.startswith("reproduced") else
               "v-not" if c.verdict.startswith("not") else "v-partly")
        out.append(f"<tr class='{cls}'><td>{html.escape(c.source)}</td>"
                   f"<td>{html.escape(c.statement)}</td><td><b>{html.escape(c.verdict)}</b></td>"
                   f"<td>{html.escape(c.evidence)}</td><td>{html.escape(c.assumptions)}</td></tr>")
    out.append("</tbody></table>")
    for s in sections:
        out.append(f"<h2>{html.escape(s.title)}</h2>")
        if s.text:
            out.append(f"<p>{s.text}</p>")
        for t in s.tables:
            out.append(_table(t))
        for name, png in s.figures.items():
            b64 = base64.b64encode(png).decode("ascii")
            out.append(f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{b64}'>"
                       f"<figcaption>{html.escape(name)}</figcaption></figure>")
    out.append("<h2>Configuration used</h2><pre>" + html.escape(config_toml) + "</pre>")
    out.append("</body></html>")
    return "\n".join(out)
