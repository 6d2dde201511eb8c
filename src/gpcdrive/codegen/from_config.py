"""The code generators' object arguments built from a configuration (CLI and app share them)."""

from __future__ import annotations

from typing import Any

from gpcdrive.codegen.c import design_info
from gpcdrive.config import Config


def w_max_rad_s(c: Config) -> float:
    """``control.w_max_rad_s``, default 4 × ``plant.speed_rated_rad_s`` (rad/s): the bound
    the simulations use too (:meth:`gpcdrive.config.Config.w_max_rad_s`)."""
    return c.w_max_rad_s()


def codegen_args(c: Config) -> dict[str, Any]:
    """The object arguments of the code generators for configuration ``c``: ``design``,
    ``plant``, ``i_max_A``, ``w_max_rad_s`` and the comment-header ``info``.

    Examples
    --------
    >>> from gpcdrive import config
    >>> sorted(codegen_args(config.load()))
    ['design', 'i_max_A', 'info', 'plant', 'w_max_rad_s']
    """
    d, plant, i_max, w_max = c.design(), c.plant(), float(c["control"]["i_max"]), w_max_rad_s(c)
    info = design_info(d, plant, i_max, w_max)
    g = c["gpc"]
    info["scaling"] = g["scaling"]
    if g["T"] is None:
        info["T filter"] = f"tau = {g['tau']!r}, order {g['T_order']}"
    return {"design": d, "plant": plant, "i_max_A": i_max, "w_max_rad_s": w_max, "info": info}
