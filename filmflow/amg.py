"""The film's linear solves: a FiPy-assembled matrix, a pyamg smoothed-aggregation hierarchy
built on it, GMRES preconditioned by its V-cycle, every solve checked (AssembledSolver).

Setup and solve are separate, as in pyamg itself: the hierarchy is built once per assembly
and reused for every right-hand side until the next assembly. The build is seeded (see
_seeded) so that runs are bitwise reproducible between processes.
"""

import numpy as np
import pyamg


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


def _as_csr(hierarchy):
    """``hierarchy`` with its coarse levels' operators and transfers (A, P, R) as CSR.

    pyamg's aggregation leaves them BSR, here with 1x1 blocks (one near-nullspace vector), and
    its Gauss-Seidel on a BSR matrix runs the block kernel: on the first coarse level it cost
    6-7x the CSR sweep of the same matrix, more than the finest level's sweep. The CSR kernel
    does the same arithmetic (the V-cycle agrees to round-off) at a third less per V-cycle."""
    for level in hierarchy.levels:
        for name in ("A", "P", "R"):
            m = getattr(level, name, None)
            if m is not None and m.format == "bsr" and m.blocksize == (1, 1):
                setattr(level, name, m.tocsr())
    return hierarchy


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
    costs more than a loosely converged solve. ``preconditioner``: one V-cycle of the hierarchy
    (a scipy LinearOperator). Counters: ``assemblies``, ``solves``, ``iterations`` (total
    GMRES), ``last_iterations``.
    """

    def __init__(self, equation, var, rtol=1e-2, maxiter=100, **amg_options):
        from fipy.solvers.scipy import LinearGMRESSolver

        # equation: a FiPy term, or a callable returning a new one at every assembly (FiPy
        # terms keep state between assemblies: with a fourth-order term, the rows of the cells
        # at a constrained boundary depended on the term's earlier assemblies, 15 entries of
        # 64 at 5e-7, so a step depended on the model's history and a resumed run drifted)
        self._make = equation if callable(equation) and not hasattr(equation, "cacheMatrix") else None
        self.equation, self.var = (None if self._make else equation), var
        self.rtol, self.maxiter = float(rtol), int(maxiter)
        self.amg_options = amg_options
        # only a matrix holder for FiPy's assembly; the solve is below
        self._holder = LinearGMRESSolver()
        self.matrix = None
        self.hierarchy = None
        self.assemblies = self.solves = self.iterations = self.last_iterations = 0

    def assemble(self):
        """FiPy assembles the matrix at the current coefficients; a new AMG hierarchy on it."""
        if self._make is not None:
            self.equation = self._make()
        self.equation.cacheMatrix()
        self.equation.cacheRHSvector()
        self.equation.justResidualVector(var=self.var, solver=self._holder)
        # copy: FiPy reassembles its cached matrix in place. Canonical (sorted) indices: FiPy's film
        # form comes unsorted, and pyamg's aggregation setup then sorts it again and again inside
        # scipy's bsr sum_duplicates, which dominated the setup at the paper's scale; sorted once
        # here it costs a small fraction of the setup
        self.matrix = self.equation.matrix.matrix.tocsr(copy=True)
        self.matrix.sum_duplicates()
        self.rhs = np.array(self.equation.RHSvector, dtype=float)
        self.hierarchy = _as_csr(_seeded(pyamg.smoothed_aggregation_solver, self.matrix, **self.amg_options))
        self.preconditioner = self.hierarchy.aspreconditioner(cycle="V")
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
                             maxiter=-(-self.maxiter // restart), M=self.preconditioner, callback=callback,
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
