"""GPC design: CARIMA model, Diophantine predictor, control law and its exact RST form."""

from gpcdrive.design.gpc import GPCDesign, GPCSettings, Scaling, design_gpc, t_filter
from gpcdrive.design.rst import RST, closed_loop_polynomial

__all__ = [
    "GPCDesign",
    "GPCSettings",
    "RST",
    "Scaling",
    "closed_loop_polynomial",
    "design_gpc",
    "t_filter",
]
