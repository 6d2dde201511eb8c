"""Identification: from a measured (or simulated) drive to the two-mass model the design needs.

``excitation`` (multisine / PRBS and their amplitude), ``experiment`` (simulated closed-loop
experiments), ``dataio`` (the CSV format and its checks), ``frf`` (closed-loop-safe frequency
response with the excitation as instrument), ``model`` (eq. 3 behind ZOH + delay), ``fit``
(coherence-weighted parametric fit, 95 % intervals, validation), ``result`` (JSON, the
identified configuration, the suggested tune set). See docs/identification.md.
"""
