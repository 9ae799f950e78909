"""The film grid: a uniform square FiPy mesh of the substrate plane around the contact.

``symmetry = "none"``: the square ``[-L, L]^2`` with ``cells`` cells per side, open (p_f = 0)
on all four sides. ``symmetry = "quarter"``: ``[0, L]^2`` with ``cells/2`` cells per side,
mirror planes (zero flux) at x = 0 and y = 0, open at x = L and y = L; integrals over the
quarter are multiplied by ``weight = 4`` for the full plane.

Arrays use axis 0 = x (``a[i, j]`` at ``(x[i], y[j])``); FiPy numbers cells x-fastest, so
``to_fipy``/``from_fipy`` transpose.
"""

import numpy as np
import fipy

from elastic import validation


class FilmGrid:
    def __init__(self, half_width, cells, symmetry="none"):
        self.half_width = validation.positive("domain.half_width", half_width)
        if int(cells) != cells or cells < 4 or cells % 2:
            raise ValueError(f"domain.cells must be an even integer >= 4, got {cells!r}")
        if symmetry not in ("none", "quarter"):
            raise ValueError(f"domain.symmetry must be 'none' or 'quarter', got {symmetry!r}")
        self.cells = int(cells)
        self.symmetry = symmetry
        L = self.half_width
        self.dx = self.dy = 2 * L / self.cells
        n = self.cells if symmetry == "none" else self.cells // 2
        self.shape = (n, n)
        origin = -L if symmetry == "none" else 0.0
        self.x = origin + (np.arange(n) + 0.5) * self.dx
        self.y = self.x.copy()
        self.X, self.Y = np.meshgrid(self.x, self.y, indexing="ij")
        self.cell_area = self.dx * self.dy
        self.weight = 1.0 if symmetry == "none" else 4.0
        self.mesh = fipy.Grid2D(dx=self.dx, dy=self.dy, nx=n, ny=n) + ((origin,), (origin,))
        m = self.mesh
        self.open_faces = m.exteriorFaces if symmetry == "none" else (m.facesRight | m.facesTop)
        self.mirror_faces = None if symmetry == "none" else (m.facesLeft | m.facesBottom)
        # the mirror planes' face masks as arrays, built once: FiPy rebuilds facesLeft and
        # facesBottom on every access, and the residual reads them in every iteration
        self.faces_left = None if symmetry == "none" else np.asarray(m.facesLeft.value)
        self.faces_bottom = None if symmetry == "none" else np.asarray(m.facesBottom.value)
        # the full square the elastic operator sees
        self.full_shape = (self.cells, self.cells)
        self.full_lengths = (2 * L, 2 * L)

    def to_fipy(self, a):
        """Cell array (nx, ny) -> FiPy cell order."""
        return np.asarray(a).T.ravel()

    def from_fipy(self, v):
        """FiPy cell values -> cell array (nx, ny)."""
        n = self.shape
        return np.asarray(v).reshape(n[1], n[0]).T

    def unfold(self, a):
        """Quarter field (even about x = 0 and y = 0) -> full square; identity without symmetry."""
        if self.symmetry == "none":
            return a
        top = np.concatenate([a[::-1, :], a], axis=0)
        return np.concatenate([top[:, ::-1], top], axis=1)

    def fold(self, full):
        """Full square -> the quarter x > 0, y > 0; identity without symmetry."""
        if self.symmetry == "none":
            return full
        n = self.shape[0]
        return full[n:, n:]

    def integral(self, a):
        """Full-plane integral of a cell field: ``weight * sum(a) * dx dy``."""
        return self.weight * self.cell_area * float(np.sum(a))
