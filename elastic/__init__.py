"""Elastic surface response of a soft solid: spectral (FFT) operators, analytic
reference solutions and contact mechanics. Knows nothing about liquids. SI units."""

from .operators import BondedLayer, FreeHalfSpace, MirroredFreeHalfSpace, PeriodicHalfSpace, contact_modulus
from .unitcell import critical_forces, solve_unitcell

__all__ = ["PeriodicHalfSpace", "FreeHalfSpace", "MirroredFreeHalfSpace", "BondedLayer", "contact_modulus",
           "solve_unitcell", "critical_forces"]
