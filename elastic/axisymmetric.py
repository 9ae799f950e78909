"""The free elastic half-space under an axisymmetric normal traction, on rings.

The surface ``0 <= r <= L`` is cut into ``cells`` rings of width ``dr = L / cells`` with the
traction q (Pa) uniform on each ring and zero beyond ``L``. The normal displacement at the ring
centres ``r_i = (i + 1/2) dr`` is ``w = G q`` with the exact influence of a uniformly loaded
annulus ``b_- < s < b_+``, the difference of two uniformly loaded discs (Johnson, *Contact
Mechanics*, 1985, eqs 3.39-3.40)::

    w_disc(r; b) = 4 p b E(r/b) / (pi E*)                         (r <= b)
                 = 4 p r [E(b/r) - (1 - b^2/r^2) K(b/r)] / (pi E*)  (r > b)

(complete elliptic integrals of modulus r/b or b/r), ``E* = E / (1 - nu^2)``. This is the
axisymmetric form of the Boussinesq convolution ``w = (1/(pi E*)) integral q / |r - s| dA``: no
periodic images and no truncation other than the traction's own support. The radial surface
displacement (Johnson eq 3.41, carrying the factor ``1 - 2 nu``) is built the same way.
Conventions as elastic.operators: q pushes the surface into the body, w is positive in the same
direction; u_r negative = towards the axis. Dense matrices: meant for a few thousand rings.
"""

import numpy as np
import scipy.linalg

from . import validation
from .reference import boussinesq_disc_displacement, boussinesq_disc_radial_displacement, contact_modulus


class AxisymmetricHalfSpace:
    """Free half-space of Young's modulus ``young`` (Pa) and Poisson ratio ``poisson`` loaded on
    ``cells`` rings over ``0 <= r <= radius`` (m).

    ``r`` ring centres (m), ``edges`` ring edges (m), ``areas`` ring areas ``2 pi r_i dr``
    (m^2, exact for an annulus), ``compliance`` the matrix G (m/Pa), ``radial`` the matrix of
    the radial displacement (m/Pa)."""

    def __init__(self, cells, radius, young, poisson):
        if not (isinstance(cells, (int, np.integer)) and cells >= 2):
            raise ValueError(f"cells must be an integer >= 2, got {cells!r}")
        self.cells = int(cells)
        self.radius = validation.positive("radius", radius)
        self.young = validation.positive("young", young)
        self.poisson = validation.poisson_ratio(poisson)
        self.contact_modulus = contact_modulus(self.young, self.poisson)
        self.dr = self.radius / self.cells
        self.edges = self.dr * np.arange(self.cells + 1)
        self.r = 0.5 * (self.edges[1:] + self.edges[:-1])
        self.areas = 2 * np.pi * self.r * self.dr
        self.compliance = self._annulus_matrix(
            lambda r, b: boussinesq_disc_displacement(r, 1.0, b, self.contact_modulus))
        self.radial = self._annulus_matrix(
            lambda r, b: boussinesq_disc_radial_displacement(r, 1.0, b, self.young, self.poisson))
        self._lu = scipy.linalg.lu_factor(self.compliance)

    def _annulus_matrix(self, disc):
        """``M[i, j]``: the response at ring centre i to a unit traction on ring j."""
        outer = np.stack([disc(self.r, b) for b in self.edges[1:]], axis=1)
        inner = np.zeros_like(outer)
        inner[:, 1:] = outer[:, :-1]  # ring j's inner disc is ring j-1's outer one
        return outer - inner

    def _field(self, name, a):
        return validation.field(name, a, (self.cells,))

    def displacement(self, q):
        """Normal surface displacement w (m) under the ring tractions q (Pa)."""
        return self.compliance @ self._field("traction", q)

    def traction(self, w):
        """The ring tractions q (Pa) that give the normal displacement w (m): ``G^{-1} w``."""
        return scipy.linalg.lu_solve(self._lu, self._field("displacement", w))

    def stiffness(self):
        """The dense stiffness matrix ``K = G^{-1}`` (Pa/m)."""
        return scipy.linalg.lu_solve(self._lu, np.eye(self.cells))

    def radial_displacement(self, q):
        """Radial surface displacement u_r (m, negative towards the axis) under q (Pa)."""
        return self.radial @ self._field("traction", q)

    def load(self, q):
        """Total normal force ``sum_i q_i A_i`` (N)."""
        return float(self.areas @ self._field("traction", q))
