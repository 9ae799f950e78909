"""pyamg smoothed-aggregation preconditioner for FiPy's SciPy Krylov solvers, with the
hierarchy kept across solves.

Inside a time step the film matrix changes little from one fixed-point iteration to the
next, so a hierarchy built for an earlier matrix is still a good preconditioner (the Krylov
method corrects the difference). The hierarchy is rebuilt when the last solve needed more
than ``rebuild_iterations`` Krylov iterations, or after ``max_reuse`` uses.
"""

import pyamg
from fipy.solvers.scipy.preconditioners.scipyPreconditioner import ScipyPreconditioner


class ReusedAMGPreconditioner(ScipyPreconditioner):
    def __init__(self, rebuild_iterations=30, max_reuse=50, **amg_options):
        self.rebuild_iterations = rebuild_iterations
        self.max_reuse = max_reuse
        self.amg_options = amg_options
        self.hierarchy = None
        self.builds = 0
        self.uses = 0
        self._since_build = 0
        self.last_iterations = 0

    def invalidate(self):
        """Force a rebuild at the next solve (e.g. after a large change of time step)."""
        self.hierarchy = None

    def _applyToMatrix(self, matrix):
        stale = (self.hierarchy is None or self._since_build >= self.max_reuse
                 or self.last_iterations > self.rebuild_iterations
                 or self.hierarchy.levels[0].A.shape != matrix.shape)
        if stale:
            # copy: FiPy reassembles its matrix in place, which would corrupt the finest level
            self.hierarchy = pyamg.smoothed_aggregation_solver(matrix.tocsr(copy=True), **self.amg_options)
            self.builds += 1
            self._since_build = 0
        self._since_build += 1
        self.uses += 1
        return self.hierarchy.aspreconditioner(cycle="V"), matrix
