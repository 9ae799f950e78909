"""Elastic surface response of a soft solid: spectral (FFT) operators, analytic
reference solutions and contact mechanics. Knows nothing about liquids. SI units."""

from .operators import BondedLayer, FreeHalfSpace, PeriodicHalfSpace, contact_modulus

__all__ = ["PeriodicHalfSpace", "FreeHalfSpace", "BondedLayer", "contact_modulus"]
