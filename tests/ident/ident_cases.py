"""Shared experiments of the identification tests."""

from gpcdrive import config
from gpcdrive.ident.excitation import design_excitation
from gpcdrive.ident.experiment import run_experiment

# a plant unlike the preset (resonance 49.7 Hz, antiresonance 30.8 Hz, J ratio 1.6)
UNLIKE = ["plant.J_drive=0.05", "plant.J_load=0.08", "plant.c_T=3000", "plant.d_T=0.3"]
# the benchmark's conditions: speed noise, friction, a current-loop lag not in the model
REALISTIC = ["sim.noise_std_rad_s=0.03", "plant.friction_coulomb_drive_Nm=0.4",
             "plant.friction_viscous_drive_Nms=0.005", "plant.friction_coulomb_load_Nm=0.3",
             "sim.current_loop=first_order"]


def experiment(overrides):
    """(true config, data) of a simulated closed-loop experiment."""
    c = config.load(overrides=list(overrides))
    return c, run_experiment(c, design_excitation(c))
