"""Figures and reports. The only part of gpcdrive that imports matplotlib."""
