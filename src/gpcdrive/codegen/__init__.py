"""Code generation: the designed controller as plain C for the drive's processor, as an FMI 2.0
co-simulation FMU, and cross-compiled for an ARM Cortex-M4F (run in QEMU)."""

from gpcdrive.codegen.c import CCode, design_info, generate_c

__all__ = ["CCode", "design_info", "generate_c"]
