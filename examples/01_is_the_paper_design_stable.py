"""Question: is the paper's operating point stable on the bench, and how far from the edge?

Design the GPC of the paper (fs = 3 kHz, Np = 600, λ = 20, δ = 0.4, T = (1 - 0.97 z^-1)^2)
for the kiel2010 plant, then vary the load inertia as in Fig. 6 and find the stable range.
Run: python examples/01_is_the_paper_design_stable.py
"""

import numpy as np

import gpcdrive as g
from gpcdrive.analysis.robustness import load_ratio_sweep, stability_boundary

plant = g.TwoMassParams.kiel2010()
model = g.discretize(plant, Ts=1 / 3000, d=1)
design = g.design_gpc(model, g.GPCSettings(N_p=600, lam=20.0, delta=0.4, tau=0.97, T_order=2))

print(f"resonance {plant.resonance_hz:.2f} Hz; nominal max |z| = "
      f"{design.rst.max_pole_magnitude():.6f}")
ratios = np.linspace(0.5, 1.5, 11)
rob = load_ratio_sweep(design, plant, ratios)
for r, m in zip(ratios, rob.max_pole_magnitude, strict=True):
    print(f"  J_load ratio {r:.1f}: max |z| = {m:.6f} {'stable' if m < 1 else 'UNSTABLE'}")
lo, hi = stability_boundary(design, plant, 0.5, 1.5)
print(f"stable for J_load ratios in [{lo:.4f}, {hi:.4f}] (bisection)")
