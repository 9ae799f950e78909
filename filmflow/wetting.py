"""Partial wetting: the disjoining pressure of MODEL.md section 3 (SI units).

``Pi(h) = B [(h*/h)^n - (h*/h)^m]`` with ``n > m > 1`` and
``B = (n - 1)(m - 1) W / ((n - m) h*)``, so that ``integral_{h*}^inf Pi dh = -W``: the energy
per area gained when the film dewets to the precursor thickness h* (the "dry" state, where
Pi = 0). Pi enters the film pressure ``p_f = q - Pi(h)`` and the traction on the elastomer
``q = p_f + Pi``.
"""

import math
from dataclasses import dataclass

import numpy as np

from elastic import _checks


def spreading_energy(contact_angle, surface_tension):
    """``W = gamma_L (1 - cos theta)`` (J/m^2) for ``contact_angle`` theta in degrees, (0, 180)."""
    if not 0 < contact_angle < 180:
        raise ValueError(f"contact_angle must lie in (0, 180) degrees, got {contact_angle!r}")
    return _checks.positive("surface_tension", surface_tension) * (1 - math.cos(math.radians(contact_angle)))


@dataclass(frozen=True)
class DisjoiningPressure:
    """``Pi(h)`` (Pa) for spreading energy ``W`` (J/m^2), precursor ``h*`` (m), exponents n > m > 1."""

    adhesion_energy: float
    precursor: float
    n: float = 3.0
    m: float = 2.0

    def __post_init__(self):
        _checks.positive("adhesion_energy", self.adhesion_energy)
        _checks.positive("precursor", self.precursor)
        if not self.n > self.m > 1:
            raise ValueError(f"exponents (n, m) = ({self.n!r}, {self.m!r}) not allowed: need n > m > 1")

    @classmethod
    def from_config(cls, wetting):
        """From a ``[wetting]`` section (:class:`filmflow.config.WettingConfig`)."""
        n, m = wetting.exponents
        return cls(wetting.spreading_energy, wetting.precursor, float(n), float(m))

    @property
    def amplitude(self):
        """``B = (n - 1)(m - 1) W / ((n - m) h*)`` (Pa)."""
        n, m = self.n, self.m
        return (n - 1) * (m - 1) * self.adhesion_energy / ((n - m) * self.precursor)

    def pressure(self, h):
        """``Pi(h)`` (Pa): repulsive (> 0) below h*, attractive (< 0) above."""
        s = self.precursor / np.asarray(h, dtype=float)
        return self.amplitude * (s**self.n - s**self.m)

    def derivative(self, h):
        """``dPi/dh = (B / h) [m (h*/h)^m - n (h*/h)^n]`` (Pa/m)."""
        h = np.asarray(h, dtype=float)
        s = self.precursor / h
        return self.amplitude / h * (self.m * s**self.m - self.n * s**self.n)

    @property
    def spinodal_thickness(self):
        """Thickness where ``dPi/dh = 0``, ``h* (n/m)^(1/(n-m))`` (m): thicker films have
        ``dPi/dh > 0`` and are unstable to long waves (see :meth:`growth_rate`)."""
        return self.precursor * (self.n / self.m) ** (1 / (self.n - self.m))

    def growth_rate(self, k, thickness, viscosity, contact_modulus):
        """Linear growth rate (1/s) of a mode of wavenumber k (rad/m) on a flat film of
        ``thickness`` h0 under the elastic half-space:
        ``sigma = -(h0^3 / (12 eta)) k^2 (E* k / 2 - Pi'(h0))``; growth for ``k < 2 Pi'(h0) / E*``."""
        k = np.asarray(k, dtype=float)
        mobility = thickness**3 / (12 * viscosity)
        return -mobility * k**2 * (contact_modulus * k / 2 - self.derivative(thickness))
