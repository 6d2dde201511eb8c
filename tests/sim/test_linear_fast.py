"""``sim.linear``'s closed-loop pole figure equals ``RST.max_pole_magnitude`` bit for bit.

The linear verdict of every run (``linear_max_pole_magnitude``) computes the characteristic
polynomial ``R ΔA + z^-(d+1) B S`` with ``R·Δ`` cached per controller (issue #15 item 2:
a Monte-Carlo checks every drawn plant against one design). The reference is the design
module's own ``RST.max_pole_magnitude``; compared by ``repr`` on drawn plants (J_load, c_T,
d_T, dead time scattered), with the dead-time and the first-order current-lag models, for a
GPC design and the PI baseline's RST.
"""

from __future__ import annotations

import numpy as np

import gpcdrive.config as cfg
from gpcdrive.plant.discrete import discretize, discretize_with_current_lag
from gpcdrive.plant.two_mass import TwoMassParams
from gpcdrive.sim.linear import _max_pole_magnitude, controller_rst


def test_fast_pole_figure_is_the_rst_figure():
    c = cfg.load()
    p0 = c.plant()
    gpc = c.design(warn_unstable=False)
    pi = c.with_overrides({"sim.controller": "pi"}).pi_controller()
    rng = np.random.default_rng(15)
    n = 0
    for _ in range(60):
        p = TwoMassParams(p0.J_drive, p0.J_load * rng.uniform(0.5, 2.0),
                          p0.c_T * rng.uniform(0.5, 1.5), p0.d_T * rng.uniform(0.0, 3.0),
                          p0.k_T)
        d = int(rng.integers(0, 4))
        for model in (discretize(p, c.Ts, d),
                      discretize_with_current_lag(p, c.Ts, d, rng.uniform(1e-4, 1e-3))):
            for ctl in (gpc, pi):
                rst = controller_rst(ctl, model)
                for _ in range(2):  # second call: R·Δ from the cache
                    assert repr(_max_pole_magnitude(rst, model)) == repr(
                        rst.max_pole_magnitude(model))
                    n += 1
    assert n == 480
