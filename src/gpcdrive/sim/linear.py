"""The linear part of a simulated loop, for the stability verdict of every run.

A simulation combines a plant, a speed controller and a scenario. Its *linear part* is:

* the controller as an RST object — a GPC design's exact RST form, an RST as given, or a PI
  controller's unsaturated law with its feedback filters (``PIController.rst``);
* the plant's linear two-mass model (``TwoMassParams``; backlash, Coulomb and viscous friction
  left out), ZOH-discretised at the controller's ``Ts`` with the scenario's dead time and —
  for ``current_loop = "first_order"`` — the first-order current lag of
  ``current_bandwidth_hz`` (:func:`~gpcdrive.plant.discrete.discretize_with_current_lag`).
  The induction-machine drive passes its mechanics with the machine's k_T and a scenario
  with ``current_loop = "first_order"`` at the drive's ``current_bandwidth_hz``: its closed
  PI current loops are approximated by a first-order lag of their designed bandwidth after
  the scenario's dead time (flux taken constant at Ψ_R*). Checked against 20 s FOC runs: it
  agrees with the simulation at N_p = 200 (converges; the pure dead-time model says
  max |z| = 1.000056) and at J_load ratio 0.6 (converges at N_p = 600, diverges at
  N_p = 200), where the dead-time model alone was wrong twice.

Also left out everywhere: the current limit (the loop is judged unsaturated), encoder
quantisation and measurement noise. The closed-loop poles are the roots of
``P = R ΔA + z^-(d+1) B S`` (:meth:`gpcdrive.design.rst.RST.poles`).

:func:`linear_max_pole_magnitude` computes the figure of a controller's first plant with numpy
(:func:`linear_loop`, :func:`_max_pole_magnitude`) and of every further plant with the numba
kernel :mod:`gpcdrive.sim.linear_kernel` (imported on first use), the same number bit for bit
at a tenth of the cost (a Monte-Carlo draws a new plant per scenario).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

from gpcdrive import poly
from gpcdrive.control.pi import PIController
from gpcdrive.design.gpc import GPCDesign
from gpcdrive.design.rst import RST
from gpcdrive.errors import ParameterError
from gpcdrive.plant.discrete import DiscreteModel, discretize, discretize_with_current_lag
from gpcdrive.plant.two_mass import TwoMassParams

__all__ = ["controller_rst", "linear_loop", "linear_max_pole_magnitude"]

LINEAR_CACHE_SIZE = 1024
"""Linear verdicts remembered per process: a batch over nonlinear or sensor parameters
(backlash, friction, noise, seeds, limits) runs the same linear loop many times."""
_linear_cache: OrderedDict[tuple, tuple[Any, float]] = OrderedDict()
_linear_lock = threading.Lock()


def controller_rst(controller: GPCDesign | RST | PIController, model: DiscreteModel) -> RST:
    """The unsaturated law of a speed controller as an RST object (for ``model``'s Ts)."""
    if isinstance(controller, GPCDesign):
        return controller.rst
    if isinstance(controller, RST):
        return controller
    if isinstance(controller, PIController):
        return controller.rst(model)
    raise ParameterError("controller", type(controller).__name__,
                         "a GPCDesign, RST or PIController")


def _controller_Ts(controller: GPCDesign | RST | PIController) -> float:
    if isinstance(controller, GPCDesign):
        return controller.rst.Ts
    return float(controller.Ts)


def linear_loop(params: TwoMassParams, controller: GPCDesign | RST | PIController,
                scenario: Any, current_loop: str | None = None) -> tuple[RST, DiscreteModel]:
    """``(controller as RST, linear plant model)`` of a simulated loop (see module docstring).

    Parameters
    ----------
    params : TwoMassParams
        The linear part of the simulated plant (the real one, not the design model).
    controller : GPCDesign, RST or PIController
        The speed controller that runs; its sampling time is the run's.
    scenario : Scenario
        Gives ``dead_time``, ``current_loop`` and ``current_bandwidth_hz``.
    current_loop : {"deadtime", "first_order"}, optional
        Overrides ``scenario.current_loop`` (the FOC drive passes ``"deadtime"``).

    Returns
    -------
    (RST, DiscreteModel)
        ``rst.max_pole_magnitude(model)`` is the linear stability figure of the run.

    Examples
    --------
    >>> from gpcdrive.design.gpc import GPCSettings, design_gpc
    >>> from gpcdrive.sim.scenario import Scenario
    >>> p = TwoMassParams.kiel2010()
    >>> d = design_gpc(discretize(p, 1 / 3000, 1), GPCSettings(N_p=200), warn_unstable=False)
    >>> rst, model = linear_loop(p, d, Scenario())
    >>> round(rst.max_pole_magnitude(model), 6)
    1.000056
    """
    Ts = _controller_Ts(controller)
    d = int(scenario.dead_time)
    mode = current_loop or scenario.current_loop
    if mode == "first_order":
        tau = 1.0 / (2.0 * math.pi * float(scenario.current_bandwidth_hz))
        model = discretize_with_current_lag(params, Ts, d, tau)
    else:
        model = discretize(params, Ts, d)
    return controller_rst(controller, model), model


_R_DELTA_CACHE_SIZE = 256
_r_delta: OrderedDict[int, tuple[RST, np.ndarray, np.ndarray]] = OrderedDict()
_ONE = np.array([1.0])


def _max_pole_magnitude(rst: RST, model: DiscreteModel) -> float:
    """``rst.max_pole_magnitude(model)``, the same operations on the same numbers (bit for
    bit: ``tests/sim/test_linear_fast.py``) without their per-call overhead: ``R·Δ`` of
    :func:`~gpcdrive.design.rst.closed_loop_polynomial` is computed once per RST object and
    the products and the zero-padded sum are done on the float arrays directly (a Monte-Carlo
    checks every drawn plant against one controller)."""
    rst.model.check_timebase(model.Ts)
    with _linear_lock:
        hit = _r_delta.get(id(rst))
    if hit is None or hit[0] is not rst:  # not cached, or a recycled id
        R = poly.as_poly(rst.R)
        hit = (rst, np.convolve(np.convolve(_ONE, R), poly.DELTA), poly.as_poly(rst.S))
        with _linear_lock:
            _r_delta[id(rst)] = hit
            while len(_r_delta) > _R_DELTA_CACHE_SIZE:
                _r_delta.popitem(last=False)
    _, r_delta, S = hit
    # poly.add(poly.mul(R, DELTA, A), poly.mul(num, S)), spelled out
    p = np.convolve(r_delta, model.A)
    q = np.convolve(np.convolve(_ONE, model.num), S)
    n = max(p.size, q.size)
    P = np.pad(p, (0, n - p.size)) + np.pad(q, (0, n - q.size))
    return float(np.max(np.abs(poly.roots_z(P))))


_loop_polys: OrderedDict[int, tuple[Any, np.ndarray, np.ndarray]] = OrderedDict()
_lk: Any = None


def _kernel() -> Any:
    """:mod:`gpcdrive.sim.linear_kernel`, imported on first use (numba is heavy)."""
    global _lk
    if _lk is None:
        from gpcdrive.sim import linear_kernel  # noqa: PLC0415  (numba: lazy)

        _lk = linear_kernel
    return _lk


def _numpy_figure(params: TwoMassParams, controller: GPCDesign | RST | PIController,
                  scenario: Any, current_loop: str | None) -> float:
    """The figure by the numpy path (:func:`linear_loop`, :func:`_max_pole_magnitude`); it
    remembers the controller's ``R·Δ`` and ``S`` for :func:`_compiled_figure`."""
    rst, model = linear_loop(params, controller, scenario, current_loop)
    mag = _max_pole_magnitude(rst, model)
    with _linear_lock:
        hit = _r_delta.get(id(rst))
        if hit is not None and hit[0] is rst:
            _loop_polys[id(controller)] = (controller, hit[1], hit[2])
            while len(_loop_polys) > _R_DELTA_CACHE_SIZE:
                _loop_polys.popitem(last=False)
    return mag


def _compiled_figure(params: TwoMassParams, controller: GPCDesign | RST | PIController,
                     scenario: Any, current_loop: str | None) -> float:
    """The figure of :func:`_numpy_figure`, bit for bit, by the numba kernel
    (:func:`gpcdrive.sim.linear_kernel.max_pole_magnitude`, ~15 µs instead of ~270 µs per
    new plant).

    The controller's ``R·Δ`` and ``S`` come from its first numpy-path figure: a GPC design's
    or an RST's polynomials are fixed, a PI controller's RST (``PIController.rst``) depends on
    the model's ``Ts`` only, which is the controller's own. Anything the kernel does not
    accept (a bad dead time or current-lag time constant, a plant that fails the checks of
    :func:`~gpcdrive.plant.discrete.check_sampling`, non-finite numbers) goes to the numpy
    path, which raises the same errors as before.
    """
    with _linear_lock:
        polys = _loop_polys.get(id(controller))
    if polys is None or polys[0] is not controller:  # not seen, or a recycled id
        return _numpy_figure(params, controller, scenario, current_loop)
    mode = current_loop or scenario.current_loop
    tau = 0.0
    if mode == "first_order":
        tau = 1.0 / (2.0 * math.pi * float(scenario.current_bandwidth_hz))
        if not (0.0 < tau < math.inf):  # the numpy path raises the error
            return _numpy_figure(params, controller, scenario, current_loop)
    d = int(scenario.dead_time)
    mk = _kernel()
    status, mag = mk.max_pole_magnitude(
        float(params.J_drive), float(params.J_load), float(params.c_T), float(params.d_T),
        float(params.k_T), float(_controller_Ts(controller)), d, tau, polys[1], polys[2],
        mk.ABS_MODE)
    if status != 0:
        return _numpy_figure(params, controller, scenario, current_loop)
    return float(mag)


def linear_max_pole_magnitude(params: TwoMassParams,
                              controller: GPCDesign | RST | PIController, scenario: Any,
                              current_loop: str | None = None) -> float:
    """Largest closed-loop pole magnitude of :func:`linear_loop` (< 1: linearly stable).

    The first figure of a controller is computed by the numpy path
    (``rst.max_pole_magnitude(model)``'s operations), every further new plant by the numba
    kernel :mod:`gpcdrive.sim.linear_kernel` — the same number, bit for bit
    (``tests/sim/test_linear_kernel.py``), ~15 µs instead of ~270 µs
    (``benchmarks/bench_linear.py``).

    Examples
    --------
    >>> from gpcdrive.design.gpc import GPCSettings, design_gpc
    >>> from gpcdrive.sim.scenario import Scenario
    >>> p = TwoMassParams.kiel2010()
    >>> d = design_gpc(discretize(p, 1 / 3000, 1), GPCSettings(N_p=600))
    >>> linear_max_pole_magnitude(p, d, Scenario()) < 1
    True
    """
    mode = current_loop or scenario.current_loop
    key = (params, id(controller), int(scenario.dead_time), mode,
           float(scenario.current_bandwidth_hz) if mode == "first_order" else None)
    with _linear_lock:
        hit = _linear_cache.get(key)
    if hit is not None and hit[0] is controller:  # same object, not a recycled id
        return hit[1]
    mag = _compiled_figure(params, controller, scenario, current_loop)
    with _linear_lock:
        _linear_cache[key] = (controller, mag)
        while len(_linear_cache) > LINEAR_CACHE_SIZE:
            _linear_cache.popitem(last=False)
    return mag
