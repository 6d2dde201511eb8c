"""The metrics of many closed-loop runs without their signals: a batch's rows.

A sweep or Monte-Carlo task needs each run's metrics, not its time series.
:func:`objects_metrics` takes runs as objects (plant, controller, scenario) and
:func:`batch_metrics` as configurations; both give exactly
``simulate(...).metrics()`` of every run, computed in three passes over a group of runs — set
every run up (packing, the linear verdict), run each kernel into this thread's scratch signal
array keeping only its raw figures (:func:`gpcdrive.analysis.metrics.raw_stats`), then build
the metric dicts (:func:`gpcdrive.analysis.metrics.metrics_from_stats`). No
:class:`~gpcdrive.sim.result.SimulationResult` is built and no run's signals are kept; the
Python passes run back to back instead of between kernel runs (``docs/scale-out.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from gpcdrive.cost import check_simulation

if TYPE_CHECKING:
    from gpcdrive.config import Config

__all__ = ["batch_metrics", "objects_metrics"]


def batch_metrics(runs: Sequence[tuple[Config, Any]]) -> list[dict[str, Any]]:
    """``[c.simulate(d).metrics() for c, d in runs]``, the same dicts, computed the way a batch
    needs them (:func:`objects_metrics` of each configuration's plant, controller and
    scenario; the FOC drive runs :meth:`~gpcdrive.config.Config.simulate`).

    Parameters
    ----------
    runs : sequence of (Config, GPCDesign, PIController or None)
        Each run's configuration and its GPC design (None: :meth:`Config.controller`'s
        choice), or the configuration's own PI controller object
        (``c.pi_controller()``, e.g. from a cache: :func:`gpcdrive.studies.batch.cached_pi`).

    Returns
    -------
    list of dict
        The metrics of each run, in order.

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> c = cfg.load(overrides=["sim.t_end=0.2", "sim.steps=[[0.01, 41.0]]"])
    >>> pi = c.with_overrides({"sim.controller": "pi"})
    >>> batch_metrics([(c, None), (pi, None)]) == [c.metrics(), pi.metrics()]
    True
    """
    from gpcdrive.design.gpc import GPCDesign  # noqa: PLC0415

    items: list[Any] = []
    for c, design in runs:
        if c["sim"]["drive"] == "foc":
            items.append(c.simulate(design).metrics())
            continue
        check_simulation(c)  # refuse runs beyond [limits] before any work
        # a controller object other than a design (a PI) is the run's controller itself
        ctl = (c.controller(design) if design is None or isinstance(design, GPCDesign)
               else design)
        items.append((c.mechanics(), ctl, c.scenario()))
    return objects_metrics(items)


def objects_metrics(items: Sequence[Any]) -> list[dict[str, Any]]:
    """``simulate(plant, controller, scenario).metrics()`` of every two-mass run
    ``(plant, controller, scenario)`` in ``items`` (the same dicts; an item that is already a
    metrics dict is passed through), computed the way a batch needs them: without keeping any
    run's signals, and in three passes — set up every run (packing, the linear verdict), then
    run each kernel into this thread's scratch array keeping only its raw figures
    (:func:`gpcdrive.analysis.metrics.raw_stats`), then turn the figures into the metrics
    dicts (:func:`gpcdrive.analysis.metrics.metrics_from_stats`). The Python passes run back
    to back instead of each between two kernel runs, which makes them measurably cheaper
    (``docs/scale-out.md``).

    Parameters
    ----------
    items : sequence
        ``(TwoMassParams or NonlinearTwoMass, controller, Scenario)`` or a metrics dict.

    Returns
    -------
    list of dict
        The metrics of each run, in order.

    Examples
    --------
    >>> import gpcdrive.config as cfg
    >>> c = cfg.load(overrides=["sim.t_end=0.2", "sim.steps=[[0.01, 41.0]]"])
    >>> run = (c.mechanics(), c.controller(), c.scenario())
    >>> objects_metrics([run]) == [c.simulate().metrics()]
    True
    """
    from gpcdrive.analysis.metrics import (  # noqa: PLC0415  (numba kernels)
        metrics_from_stats,
        raw_stats,
    )
    from gpcdrive.sim import kernels as sk  # noqa: PLC0415
    from gpcdrive.sim.setup import as_mechanics  # noqa: PLC0415
    from gpcdrive.sim.simulate import (  # noqa: PLC0415
        linear_max_pole_magnitude,
        pack_two_mass,
        scratch_signals,
        time_axis,
    )

    setups: list[Any] = []
    for it in items:  # pass 1: set-up
        if isinstance(it, dict):
            setups.append(it)
            continue
        plant, ctl, sc = it
        run = pack_two_mass(plant, ctl, sc)
        setups.append((run, sc,
                       linear_max_pole_magnitude(as_mechanics(plant).params, ctl, sc)))
    raw: list[Any] = []
    for su in setups:  # pass 2: the kernels, raw figures only
        if isinstance(su, dict):
            raw.append(None)
            continue
        run, sc = su[0], su[1]
        out = run.run(scratch_signals(run.n_steps))
        raw.append(raw_stats(time_axis(run.n_steps, run.Ts), out[sk.SIG_W_REF],
                             out[sk.SIG_W_DRIVE], out[sk.SIG_W_LOAD], out[sk.SIG_M_SHAFT],
                             out[sk.SIG_I_SQ_REF], sc.steps, sc.w0, sc.stable_tol_pct))
    result: list[dict[str, Any]] = []
    for su, r in zip(setups, raw, strict=True):  # pass 3: the metrics dicts
        if isinstance(su, dict):
            result.append(su)
            continue
        run, sc, mag = su
        result.append(metrics_from_stats(time_axis(run.n_steps, run.Ts), run.Ts, sc.steps,
                                         sc.w0, mag, sc.stable_tol_pct, r[0], r[1]))
    return result
