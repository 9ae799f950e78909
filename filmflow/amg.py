"""pyamg smoothed-aggregation preconditioner for FiPy's SciPy Krylov solvers, with the
hierarchy kept across solves.

Inside a time step the film matrix changes little from one fixed-point iteration to the
next, so a hierarchy built for an earlier matrix is still a good preconditioner (the Krylov
method corrects the difference). The hierarchy is rebuilt when the last solve needed more
than ``growth`` times the Krylov iterations of the first solve after the last build (plus
``slack``), or after ``max_reuse`` uses.
"""

import numpy as np
import pyamg
from fipy.solvers.scipy.preconditioners.scipyPreconditioner import ScipyPreconditioner


# Seed of numpy's legacy global generator while a hierarchy is built (see _seeded).
AMG_SEED = 20201


def _seeded(build, *args, **kwargs):
    """``build(*args, **kwargs)`` with numpy's legacy global random state seeded, then restored.

    pyamg estimates the spectral radius for its smoothed prolongation by Arnoldi/Lanczos from a
    ``np.random.rand`` start vector, so an unseeded build gives a slightly different hierarchy
    in every process and runs were not reproducible (same initial state, different last bits
    after one step, then different accepted steps). Seeding makes them reproducible; restoring
    the state leaves the caller's random numbers alone.
    """
    state = np.random.get_state()
    np.random.seed(AMG_SEED)
    try:
        return build(*args, **kwargs)
    finally:
        np.random.set_state(state)


class ReusedAMGPreconditioner(ScipyPreconditioner):
    def __init__(self, growth=1.5, slack=5, max_reuse=200, **amg_options):
        self.growth = growth
        self.slack = slack
        self.max_reuse = max_reuse
        self.amg_options = amg_options
        self.hierarchy = None
        self.builds = 0
        self.uses = 0
        self._since_build = 0
        self._baseline = None
        self.last_iterations = 0

    def invalidate(self):
        """Force a rebuild at the next solve (e.g. after a large change of time step)."""
        self.hierarchy = None

    def _applyToMatrix(self, matrix):
        if self._since_build == 1:
            self._baseline = self.last_iterations
        stale = (self.hierarchy is None or self._since_build >= self.max_reuse
                 or (self._baseline is not None
                     and self.last_iterations > self.growth * self._baseline + self.slack)
                 or self.hierarchy.levels[0].A.shape != matrix.shape)
        if stale:
            # copy: FiPy reassembles its matrix in place, which would corrupt the finest level
            self.hierarchy = _seeded(pyamg.smoothed_aggregation_solver, matrix.tocsr(copy=True), **self.amg_options)
            self.builds += 1
            self._since_build = 0
            self._baseline = None
        self._since_build += 1
        self.uses += 1
        return self.hierarchy.aspreconditioner(cycle="V"), matrix
