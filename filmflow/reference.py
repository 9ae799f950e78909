"""Analytic reference solutions of thin-film squeeze flows (SI units), used by the tests.

Lubrication (Reynolds) theory; the liquid is Newtonian with viscosity ``eta`` (Pa s).
"""

import numpy as np


def taylor_force(viscosity, sphere_radius, gap, gap_rate):
    """Force on a rigid sphere approaching a plane (Taylor): ``F = 6 pi eta R^2 (-dh/dt) / h`` (N)."""
    return 6 * np.pi * viscosity * sphere_radius**2 * (-gap_rate) / gap


def taylor_gap(time, initial_gap, viscosity, sphere_radius, force):
    """Central gap of a rigid sphere under constant ``force``: ``h = h0 exp(-F t / (6 pi eta R^2))`` (m)."""
    return initial_gap * np.exp(-force * np.asarray(time) / (6 * np.pi * viscosity * sphere_radius**2))


def taylor_pressure(r, viscosity, sphere_radius, gap, gap_rate):
    """Film pressure under the approaching sphere, ``p = 3 eta R (-dh/dt) / (h + r^2/2R)^2`` (Pa)."""
    return 3 * viscosity * sphere_radius * (-gap_rate) / (gap + np.asarray(r) ** 2 / (2 * sphere_radius)) ** 2

