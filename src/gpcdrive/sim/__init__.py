"""Closed-loop simulation: numba kernels (``kernels``, ``mechanics``) and the scenario API."""
