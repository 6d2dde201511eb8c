"""Question: GPC or a plain PI speed loop — which one rings less on this shaft?

Same plant, current limit and reference; PI tuned by the package default on the rigid body.
Run: python examples/04_gpc_vs_pi.py
"""

from gpcdrive import config

base = config.load(overrides=["sim.steps=[[0.02, 50.0]]", "sim.t_end=1.0"])
for ctl in ("gpc", "pi"):
    m = base.with_overrides({"sim.controller": ctl}).simulate().metrics()
    print(f"{ctl.upper():3s}: overshoot {m['overshoot_pct']:6.2f} %, settling "
          f"{m['settling_time_s']} s, peak shaft torque {m['peak_shaft_torque_Nm']:.1f} Nm, "
          f"peak i_sq* {m['peak_current_A']:.2f} A")
