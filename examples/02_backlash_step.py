"""Question: what does a 2.52° clutch backlash do to the step response (paper Fig. 7)?

Simulate 40 → 50 → 40 rad/s with and without backlash, print the step metrics, save a figure.
Run: python examples/02_backlash_step.py   (writes backlash.png)
"""

from gpcdrive import config
from gpcdrive.report.analysis_plots import plot_step_responses

base = config.load(overrides=["sim.steps=[[0.02, 50.0], [1.02, 40.0]]", "sim.t_end=2.0"])
runs = {}
for gap in (0.0, 2.52):
    r = base.with_overrides({"plant.backlash_deg": gap}).simulate()
    runs[f"backlash {gap:g}°"] = r
    m = r.metrics()
    print(f"backlash {gap:4.2f}°: overshoot {m['overshoot_pct']:.2f} %, settling "
          f"{m['settling_time_s']} s, peak shaft torque {m['run_peak_shaft_torque_Nm']:.1f} Nm, "
          f"stable {m['stable']}")
plot_step_responses(runs).savefig("backlash.png", dpi=110)
