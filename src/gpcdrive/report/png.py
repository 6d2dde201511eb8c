"""PNG encoding of matplotlib figures (one encoder for every report and command)."""

from __future__ import annotations

import io

from matplotlib.figure import Figure


def figure_png(fig: Figure, dpi: int = 120) -> bytes:
    """The figure as PNG bytes (for atomic writes and embedding)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()
