"""Question: why do λ and δ hardly change the controller with SI signals?

δ and λ multiply squared signals. With y in rad/s and u in A and Np = 600, δ·Σg² is about
350 while λ = 20, so K ≈ g/Σg² whatever λ and δ are. In per-unit they matter.
Run: python examples/03_weights_and_units.py
"""

import numpy as np

import gpcdrive as g

model = g.discretize(g.TwoMassParams.kiel2010(), Ts=1 / 3000, d=1)
for name, scaling in (("SI", g.Scaling()), ("per-unit", g.Scaling.per_unit(151.8, 8.0))):
    for lam, delta in ((20.0, 0.4), (10.0, 5.0)):
        d = g.design_gpc(model, g.GPCSettings(N_p=600, lam=lam, delta=delta, scaling=scaling),
                         warn_unstable=False)
        sum_g2 = float(np.sum(d.g[d.N1 - 1:d.N2] ** 2)) * scaling.gain ** 2
        print(f"{name:9s} λ={lam:5.1f} δ={delta:4.1f}: δ·Σg² = {delta * sum_g2:9.3g}, "
              f"ΣK = {d.reference_gain:.4f} A/(rad/s), max |z| = "
              f"{d.rst.max_pole_magnitude():.6f}")
