"""Closed-loop simulation: the run (``scenario.Scenario``), the drive as a plant object
(``drive.FOCDrive``), the entry point ``simulate.simulate(plant, controller, scenario)``, the
result (``result.SimulationResult``) and the numba kernels (``kernels``, ``mechanics``,
``sensors``, ``foc_kernel``). No configuration is read here (see docs/architecture.md)."""
