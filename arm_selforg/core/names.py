"""The names of the model's choices, as plain data (no numba): what the parameters allow and
the compiled code reads by index."""
from __future__ import annotations

INTEGRATORS = ('euler', 'rk4')
"""Time stepping schemes (parameter ``integrator``); code = index."""

MOTIONS = ('M-PV', 'M-CV', 'fixed')
"""Object motions (parameter ``target_motion``): polar or Cartesian velocity draws, or resting
objects, section "Moving objects"; code = index."""
M_PV, M_CV, FIXED = range(len(MOTIONS))

CRITERIA = ('eq9', 'hysteresis', 'gap')
"""The following criteria of the metrics (parameter ``criterion``, docs/CHOICES.md)."""

ARM_KINDS = ('planar', 'chain')
"""The arm kinds (parameter ``arm``): the paper's planar arm, or a serial chain from a URDF
(:mod:`.arms`)."""
