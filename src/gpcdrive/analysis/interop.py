"""python-control interoperability: ``to_control(obj)`` for the plant, the model and the RST law.

=====================  =====================================================================
object                 python-control object
=====================  =====================================================================
TwoMassParams          continuous ``TransferFunction`` k_T·G(s) (eq. 3), i_sq* (A) -> ω (rad/s)
DiscreteModel          ``TransferFunction`` z^-(d+1) B/A with ``dt = Ts`` (its ``.to_control()``)
RST / GPCDesign        two-degree-of-freedom controller, a 1×2 ``TransferFunction`` from
                       ``[w, y]`` to ``u``: ``u = gT/(RΔ) w - S/(RΔ) y``
=====================  =====================================================================

For loop analysis with python-control's negative-feedback convention use
:func:`rst_feedback` (``C = S/(RΔ)``, so ``control.feedback(G*C)`` is the loop of Fig. 4a with
the reference path removed) and :func:`rst_feedforward` (``gT/(RΔ)``); the reference-to-speed
transfer is ``F · G / (1 + G C)`` = :func:`closed_loop_reference` (built without the
uncancelled common factors a product of python-control objects would carry).
"""

from __future__ import annotations

import control
import numpy as np

from gpcdrive import poly
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import DiscreteModel
from gpcdrive.plant.two_mass import TwoMassParams


def _dtf(num: np.ndarray, den: np.ndarray, Ts: float) -> control.TransferFunction:
    """Discrete tf from polynomials in z^-1 (padded to equal length = positive powers of z)."""
    n = max(num.size, den.size)
    return control.tf(np.pad(num, (0, n - num.size)), np.pad(den, (0, n - den.size)), Ts)


def rst_feedback(rst: RST | GPCDesign) -> control.TransferFunction:
    """Feedback controller ``C = S/(RΔ)`` (A per rad/s), used with negative feedback.

    Parameters
    ----------
    rst : RST or GPCDesign
        The controller (a design's ``.rst``).

    Returns
    -------
    control.TransferFunction
        Discrete, ``dt = Ts``.
    """
    r = rst.rst if isinstance(rst, GPCDesign) else rst
    return _dtf(r.S, poly.mul(r.R, poly.DELTA), r.Ts)


def rst_feedforward(rst: RST | GPCDesign) -> control.TransferFunction:
    """Reference pre-filter ``F = g T/(RΔ)`` (A per rad/s).

    Parameters
    ----------
    rst : RST or GPCDesign
        The controller (a design's ``.rst``).

    Returns
    -------
    control.TransferFunction
        Discrete, ``dt = Ts``.
    """
    r = rst.rst if isinstance(rst, GPCDesign) else rst
    return _dtf(r.reference_gain * r.T, poly.mul(r.R, poly.DELTA), r.Ts)


def closed_loop_reference(rst: RST | GPCDesign,
                          plant: DiscreteModel | None = None) -> control.TransferFunction:
    """Reference-to-speed transfer ``F G/(1 + G C) = g T z^-(d+1) B / P`` (dimensionless).

    Built from the polynomials directly: the product of python-control objects would keep the
    common factor RΔA uncancelled (0/0 at z = 1, so e.g. its ``dcgain`` would be meaningless).

    Parameters
    ----------
    rst : RST or GPCDesign
        The controller (a design's ``.rst``).
    plant : DiscreteModel, optional
        The plant the loop is closed around (default: the design model).

    Returns
    -------
    control.TransferFunction
        Discrete, ``dt = Ts``; its ``dcgain()`` is 1 (integral action).
    """
    r = rst.rst if isinstance(rst, GPCDesign) else rst
    p = r.model if plant is None else plant
    return _dtf(r.reference_gain * poly.mul(r.T, p.num), r.characteristic_polynomial(p), r.Ts)


def to_control(obj: TwoMassParams | DiscreteModel | RST | GPCDesign) -> control.TransferFunction:
    """python-control ``TransferFunction`` of a plant, a discrete model or an RST controller.

    A :class:`TwoMassParams` gives the continuous tf (``dt = 0``); a :class:`DiscreteModel` its
    ``.to_control()`` (``dt = Ts``); an :class:`RST` or :class:`GPCDesign` the 1×2 controller
    ``[gT/(RΔ), -S/(RΔ)]`` from ``[w, y]`` to ``u`` (``dt = Ts``).

    Parameters
    ----------
    obj : TwoMassParams, DiscreteModel, RST or GPCDesign
        What to convert.

    Returns
    -------
    control.TransferFunction
        Continuous (``dt = 0``) for a plant, discrete (``dt = Ts``) otherwise.

    Examples
    --------
    >>> import gpcdrive as g
    >>> p = g.TwoMassParams.kiel2010()
    >>> m = g.discretize(p, 1 / 3000, 1)
    >>> to_control(p).dt, to_control(m).dt == 1 / 3000
    (0, True)
    """
    if isinstance(obj, TwoMassParams):
        num, den = obj.tf_coefficients()
        return control.tf(num, den, inputs="i_sq", outputs="w_drive")
    if isinstance(obj, DiscreteModel):
        return obj.to_control()
    if isinstance(obj, RST | GPCDesign):
        r = obj.rst if isinstance(obj, GPCDesign) else obj
        den = poly.mul(r.R, poly.DELTA)
        ff, fb = r.reference_gain * r.T, -r.S
        n = max(den.size, ff.size, fb.size)
        pad = [np.pad(p, (0, n - p.size)) for p in (ff, fb, den)]
        return control.tf([[pad[0], pad[1]]], [[pad[2], pad[2]]], r.Ts,
                          inputs=["w", "y"], outputs=["u"])
    raise ParameterError("obj", type(obj).__name__,
                         "a TwoMassParams, DiscreteModel, RST or GPCDesign")
