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


class LinearSolveError(RuntimeError):
    """A linear solve that did not reach its tolerance (the step that needed it is rejected)."""


class AssembledSolver:
    """A FiPy equation assembled once and solved for many right-hand sides.

    ``assemble()`` lets FiPy build the matrix of ``equation`` for ``var`` (its current
    coefficients) and builds a pyamg smoothed-aggregation hierarchy on it; ``solve(b)`` runs
    GMRES preconditioned by one V-cycle of that hierarchy to the relative tolerance ``rtol``
    in at most ``maxiter`` iterations and raises LinearSolveError if it does not get there.
    Inside a nonlinear step the operator is a preconditioner of a defect correction, so it is
    assembled once per step (or when the iterate has moved far) and reused: FiPy's assembly
    was ~60% of a loosely converged solve. Counters: ``assemblies``, ``solves``,
    ``iterations`` (total GMRES), ``last_iterations``.
    """

    def __init__(self, equation, var, rtol=1e-2, maxiter=100, **amg_options):
        from fipy.solvers.scipy import LinearGMRESSolver

        self.equation, self.var = equation, var
        self.rtol, self.maxiter = float(rtol), int(maxiter)
        self.amg_options = amg_options
        self.equation.cacheMatrix()
        self.equation.cacheRHSvector()
        # only a matrix holder for FiPy's assembly; the solve is below
        self._holder = LinearGMRESSolver()
        self.matrix = None
        self.hierarchy = None
        self.assemblies = self.solves = self.iterations = self.last_iterations = 0

    def assemble(self):
        """FiPy assembles the matrix at the current coefficients; a new AMG hierarchy on it."""
        self.equation.justResidualVector(var=self.var, solver=self._holder)
        # copy: FiPy reassembles its cached matrix in place
        self.matrix = self.equation.matrix.matrix.tocsr(copy=True)
        self.rhs = np.array(self.equation.RHSvector, dtype=float)
        self.hierarchy = _seeded(pyamg.smoothed_aggregation_solver, self.matrix, **self.amg_options)
        self._precondition = self.hierarchy.aspreconditioner(cycle="V")
        self.assemblies += 1

    def solve(self, b=None, what="the film increment"):
        """``x`` with ``|A x - b| <= rtol |b|`` (FiPy cell order; b = None: the right-hand side
        FiPy assembled); raises LinearSolveError."""
        import scipy.sparse.linalg as spla

        if self.matrix is None:
            self.assemble()
        if b is None:
            b = self.rhs
        count = [0]

        def callback(_):
            count[0] += 1

        # scipy counts maxiter in restart cycles (and stops early with maxiter = 1)
        restart = min(self.maxiter, 50)
        x, info = spla.gmres(self.matrix, b, rtol=self.rtol, atol=0.0, restart=restart,
                             maxiter=-(-self.maxiter // restart), M=self._precondition, callback=callback,
                             callback_type="pr_norm")
        self.solves += 1
        self.last_iterations = count[0]
        self.iterations += count[0]
        if info != 0 or not np.isfinite(x).all():
            bnorm = float(np.linalg.norm(b)) or 1.0
            rel = float(np.linalg.norm(self.matrix @ x - b)) / bnorm
            raise LinearSolveError(f"GMRES on {what} did not reach rtol = {self.rtol:g} in {self.maxiter} "
                                   f"iterations (relative residual {rel:.2g})")
        return x
