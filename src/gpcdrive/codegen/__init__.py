"""Code generation: the designed controller as plain C for the drive's processor."""

from gpcdrive.codegen.c import CCode, design_info, generate_c, generate_from_config

__all__ = ["CCode", "design_info", "generate_c", "generate_from_config"]
