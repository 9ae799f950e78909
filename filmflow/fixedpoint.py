"""The sequential fixed point (film, then elastomer) that solves one backward-Euler step of
filmflow.equations.FilmEquations: the production scheme.

Defect correction in the traction form. The iterate is the traction q (carrying the load)
and the apex height D; the film follows from one convolution, ``h = g0 + D + G q``, so the
residual R of paper eq 2 is exact at every iterate. Each iteration:

1. R at (q, D);
2. the increment. FiPy assembles, once per step (again when the film has moved by more than
   ``reassemble`` in log h), the film form ``P dh = -R`` (filmflow.increments.FilmIncrement:
   the elastic stiffness replaced by the local ``s(k) = a + b k^2 >= E*|k|/2``, exact at the
   thin film's crossover wavenumber, FixedPoint.film_wavenumber) and, with the
   free half-space, the traction form ``dq/(a_q dt) - div(M grad dq) = -R`` (``1/a_q`` the
   compliance of the domain's longest wave, dq = 0 on the thin cells); pyamg-preconditioned
   GMRES solves both to ``linear_tolerance`` (an increment only has to point the right way).
   Distributive increment (free half-space): on the thin cells, where the film's own rate
   dominates the elastic relaxation, the elastic traction of the film form's dh, kept on the
   thin cells; on the thick cells dq from the traction form (FixedPoint._distributive_increment).
   Otherwise (periodic operator, or the fallback) dh from the film form and ``dq = K(dh - dD)``
   at constant load by a loose conjugate-gradient solve;
3. Anderson mixing of (q, D) over the last ``anderson_depth`` iterates, the least squares
   taken in the relative change of h, restarted when the operators are reassembled after a
   stiff cell moved.

Converged when the error the change ``RMS(dh / h)`` implies, ``change / (1 - rho)`` at the
contraction rate rho of the last two changes (RATE_MAX), is below ``tolerance`` (and the
change's largest cell below ``max_norm_factor`` times that), and the residual's guard holds:
the relative mass balance ``sum(R dt) / sum(h)`` over patches of ``patch_fraction L`` (L the
domain's half-width; one cell, ``R dt / h``, up to 128^2 full cells), RMS over the patches below
``residual_factor * tolerance`` and the largest patch below ``max_norm_factor`` times that (RMS
alone let single cells sit at 12-27x the tolerance). The change is the increment, the residual
through the preconditioner: near the solution the error of h is the sum of the increments still
to come. The residual weighs an error of wavenumber k by ``1 + dt M E* k^3 / 2``, the cube of
the grid's wavenumber: held to the tolerance cell by cell it over-solved the grid-scale modes
(4x the error at 128^2, ~100x at 1024^2) and made the count grow with the grid. The balance of a
patch of fixed size keeps the long waves, where the residual is the error itself and the change
(through a local stiffness too stiff there) under-reads it, and drops the grid-scale modes the
change already measures; weighed by volume, it does not let the dry cells (h ~ h*) decide
(patch_balance). A step is given up early when its residual has grown ``diverge_factor`` times
above its best, or when its contraction rate cannot reach the tolerance within
``max_iterations`` (a stall). A stall whose best iterate met every test to ``STALL_ACCEPT``
(3) times the tolerance returns that iterate as converged, for the driver's error control to
judge (the iteration at its attainable precision, just above the tolerance, is not a reason
to shorten the step). Every linear solve is checked; a failed one rejects the step.

The rigid sphere (no elastomer, h = D + g0) is one scalar equation solved by the secant
method (RigidSecant).
"""

import math
import warnings

import numpy as np
import fipy

from .amg import AssembledSolver, LinearSolveError
from .config import ResolutionWarning
from .equations import mobility
from .increments import FILM_FORM_CELLS, MAX_GMRES, FilmIncrement, crossover_wavenumber, stiffness
from .state import StepResult


class Anderson:
    """Anderson mixing (type II) of x -> x + f over ``depth`` iterates; the least squares is
    taken on ``fw``, a weighted image of f (here the relative change of h).

    The differences of successive iterates are kept as columns of preallocated arrays, the
    oldest overwritten (the least squares does not depend on the columns' order), and the
    least squares is solved by pivoted QR: the history is not copied in every iteration, and
    QR is cheaper than the SVD on these tall, well-conditioned systems."""

    def __init__(self, depth):
        self.depth = depth
        self.last = None
        self.count = 0

    def __call__(self, x, f, fw):
        import scipy.linalg

        fw = fw.ravel()
        if self.depth == 0:
            return x + f
        if self.last is None:
            self.last = (x.copy(), f.copy(), fw.copy())
            self.dX, self.dF = np.empty((x.size, self.depth)), np.empty((f.size, self.depth))
            self.dW = np.empty((fw.size, self.depth))
            return x + f
        x0, f0, w0 = self.last
        k = self.count % self.depth
        self.dX[:, k], self.dF[:, k], self.dW[:, k] = x - x0, f - f0, fw - w0
        self.count += 1
        self.last = (x.copy(), f.copy(), fw.copy())
        m = min(self.count, self.depth)
        gamma = scipy.linalg.lstsq(self.dW[:, :m], fw, lapack_driver="gelsy", check_finite=False)[0]
        return x + f - self.dX[:, :m] @ gamma - self.dF[:, :m] @ gamma


# The fixed point's tuning. The four a user sets are SolverConfig's keys (tolerance,
# max_iterations, anderson_depth, linear_tolerance); the rest are FixedPoint's defaults, here
# with the reason for each (the runs that chose them: docs/numerics.md sections 2 and 6).

# Relative tolerance of the traction increments' conjugate gradients: an increment only has to
# point the right way, the iteration corrects the rest.
TRACTION_TOLERANCE = 1e-3
# Largest |log(h / h_assembled)| before the increment operators are reassembled: they only
# precondition, so one assembly (the dearest part of a loose solve) serves until the film moves.
REASSEMBLE = 0.3
# The largest cell's change, and the largest patch's residual, may be this multiple of their
# RMS tolerance: the tests are RMS, this keeps a single cell from being far off.
MAX_NORM_FACTOR = 100.0
# The residual guard's tolerance as a multiple of the change's: the residual weighs an error
# of wavenumber k by 1 + dt M E* k^3 / 2, so it reads a converged iterate's error larger.
RESIDUAL_FACTOR = 10.0
# The guard's patch, as a fraction of the half-width L: fixed in length, so that the guard
# does not tighten with the grid (one cell up to 128^2 full cells).
PATCH_FRACTION = 1 / 64
# A residual this many times its best is divergence: the step is given up (then retried shorter).
DIVERGE_FACTOR = 1e3
# An update whose residual grew this many times over the last one overshot (the increment is a
# local model of the Jacobian): it is taken back to BACKTRACK_FRACTION of the way, at most
# MAX_BACKTRACKS times a step.
BACKTRACK_GROWTH = 10.0
BACKTRACK_FRACTION = 0.25
MAX_BACKTRACKS = 4
# The thin/thick split of the distributive increment is judged at the wavelength
# max(THIN_CELLS dx, THIN_FRACTION L): a fixed length, so that the split does not change with
# the grid, short enough that a dewetting contact's thin film counts as thin (assemble).
THIN_CELLS = 4.0
THIN_FRACTION = 1 / 8
# The traction form's compliance is taken at k_q = pi / (TRACTION_FRACTION L), the domain's
# longest wave: never below the half-space's, so no elastic mode is over-corrected.
TRACTION_FRACTION = 1.0
# In the distributive increment the film form's k0 follows the thin film's crossover, kept
# within pi / (n dx) for n in [DISTRIBUTIVE_CELLS, DISTRIBUTIVE_CELLS_MAX]: finer over-stiffens
# the waves near the crossover, coarser outgrows the AMG preconditioner (film_wavenumber).
DISTRIBUTIVE_CELLS = 4.0
DISTRIBUTIVE_CELLS_MAX = 6.0
# The stall test: the contraction rate over the last STALL_WINDOW iterations must reach the
# tolerance within the iterations left, with STALL_MARGIN to spare (a noisy rate is not a stall).
STALL_WINDOW = 6
STALL_MARGIN = 1.5

# the traction form's penalty factor on the thin cells (dq = 0 there)
PENALTY = 1e6

# A thin cell whose film is stiffer than STIFF_OVER_ELASTIC times the increment's elastic local
# stiffness, -Pi' > STIFF_OVER_ELASTIC a (a film on a loaded pillar top, a dry cell), is held at
# the film form's dh by a traction on those cells (FixedPoint._distributive_increment). Left to
# follow the thick film's traction, on the paper-scale 20 um array the pillar-top films (40 nm,
# -Pi' = 70 a) were thinned by 60-93% in one increment and the squeeze's steps stalled.
STIFF_OVER_ELASTIC = 10.0

# The change (the increment not yet taken) under-reads the error of the iterate it is
# computed at by the increments still to come, a geometric series at the contraction rate
# rho: error ~ change / (1 - rho) (the stopping test of Hairer and Wanner's simplified Newton
# iteration). Measured against Newton from the same states (filmflow.compare, local), the plain
# change test left each step's difference at 1.04x (median) to 2.2x the two solvers' summed
# tolerances (both 1e-4) on pillar dewetting, 0.52x (median) with this test. rho is the ratio of
# the last two changes (FIRST_RATE at a step's first iteration: a step carries no state to the
# next, so a resumed run repeats an uninterrupted one), capped at RATE_MAX, beyond which the
# estimate means nothing.
FIRST_RATE = 0.5
RATE_MAX = 0.9

# A stalled iteration (its contraction too slow to reach the tolerance in the iterations left,
# or out of iterations) whose best iterate met every test to STALL_ACCEPT times the tolerance
# is returned as converged, that iterate as the new state: the driver's error control then
# judges it like any other step. The reason: the tolerance is a tenth of the local time error a
# step may have (config.NONLINEAR_OVER_LOCAL_ERROR), so 3 x it is still a third of that budget,
# and the fixed-point error enters the error estimate (Milne's factor, at most 1/2) as at most
# a sixth of it; a step it spoils is rejected on accuracy and retried at the size accuracy
# asks for. Rejected instead, such a stall (the iteration at its attainable precision, just
# above the tolerance) halved the step, and the step after it again (as reported, a
# hand-written paper-scale case at solver.tolerance = 1e-6 stalled from dt = 5e-7 to 2e-9 s).
STALL_ACCEPT = 3.0
# Anderson's history is of one fixed-point map, x -> x + P(x)^-1 r(x). A reassembly of the
# increment operators P changes the map little where it follows the mobility, much where a
# stiff cell (-Pi' > STIFF_OVER_ELASTIC a, varying as h^-(n+1)) moved: then the history
# restarts. Mixed across such a reassembly, the old pairs held the few cells of a nucleating
# spot (collapsing onto the repulsive branch) at 3-8% changes per iteration, the iteration
# stalled and the step was retried shorter. Restarted at every reassembly, a flat-punch start
# (no wetting, operators reassembled nearly every iteration) stalled instead (docs/numerics.md
# section 2.2).
RESTART_ON_ASSEMBLY = True


def _rms(a):
    return float(np.sqrt(np.mean(a**2)))


def patch_balance(r_dt, h, p):
    """The relative mass balance of each ``p x p`` patch of cells: the volume the step's mass
    balance misses over the patch, ``sum(R dt)``, over the patch's liquid volume, ``sum(h)``
    (m/m); ``R dt / h`` cell by cell for p <= 1. Thin (dry) cells weigh by their volume: the
    mean of the cells' own ``R dt / h`` weighed a dry cell's residual by ``h_wet / h*`` and, on
    the paper-scale contact with its dry valleys, read ~400x the error of h, the balance
    13-16x."""
    if p <= 1:
        return r_dt / h
    return patch_means(r_dt, p) / patch_means(h, p)


def patch_means(a, p):
    """Means of the cell field ``a`` over patches of ``p x p`` cells (the last patch of a row or
    column narrower when p does not divide it); ``a`` itself for p <= 1."""
    if p <= 1:
        return a
    rows, cols = np.arange(0, a.shape[0], p), np.arange(0, a.shape[1], p)
    sums = np.add.reduceat(np.add.reduceat(a, rows, axis=0), cols, axis=1)
    counts = np.outer(np.diff(np.append(rows, a.shape[0])), np.diff(np.append(cols, a.shape[1])))
    return sums / counts


class FixedPoint:
    """The sequential scheme over a FilmEquations ``equations``; ``step(state, dt, guess)``.

    ``tolerance`` on the relative RMS change, ``residual_factor`` times it on the relative RMS
    residual over patches of ``patch_fraction`` times the half-width (see the module docstring),
    ``max_iterations``, ``anderson_depth`` (0: plain fixed point), ``linear_tolerance`` of the
    film increment's GMRES, ``traction_tolerance`` of the traction increments' conjugate
    gradients, ``reassemble`` (largest ``|log(h/h_assembled)|`` before FiPy reassembles),
    ``distributive`` (the switched increment, free half-space only; else the film form),
    ``thin_cells`` and ``thin_fraction`` (its thin/thick transition is judged at the wavelength
    ``max(thin_cells dx, thin_fraction L)``, L the domain's half-width), ``traction_fraction``
    (the traction form's compliance ``1/a_q = 4 / (E* k_q)`` is taken at ``k_q = pi /
    (traction_fraction L)``), ``film_form_cells`` (the film form alone: its local stiffness is
    exact at ``k0 = pi / (n dx)``), ``distributive_cells`` and ``distributive_cells_max`` (in
    the distributive increment k0 follows the thin film's crossover, within ``pi / (n dx)`` for
    n between them; FixedPoint.film_wavenumber), ``stall_accept`` (a stalled iteration whose
    best iterate met every test to this factor times the tolerance is returned as converged,
    ``stalled`` set; 1 or less: never; see STALL_ACCEPT), ``restart_on_assembly`` (the
    Anderson history restarts when the operators are reassembled after a stiff cell moved;
    RESTART_ON_ASSEMBLY).
    """

    def __init__(self, equations, tolerance=1e-6, max_iterations=60, anderson_depth=20, linear_tolerance=1e-1,
                 traction_tolerance=TRACTION_TOLERANCE, reassemble=REASSEMBLE, max_norm_factor=MAX_NORM_FACTOR,
                 diverge_factor=DIVERGE_FACTOR, distributive=True, backtrack_growth=BACKTRACK_GROWTH,
                 thin_cells=THIN_CELLS, thin_fraction=THIN_FRACTION, traction_fraction=TRACTION_FRACTION,
                 film_form_cells=FILM_FORM_CELLS, distributive_cells=DISTRIBUTIVE_CELLS,
                 distributive_cells_max=DISTRIBUTIVE_CELLS_MAX, residual_factor=RESIDUAL_FACTOR,
                 patch_fraction=PATCH_FRACTION, stall_accept=STALL_ACCEPT, restart_on_assembly=RESTART_ON_ASSEMBLY):
        self.equations = equations
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.anderson_depth = int(anderson_depth)
        self.restart_on_assembly = bool(restart_on_assembly)
        self.traction_tolerance = float(traction_tolerance)
        self.reassemble = float(reassemble)
        self.max_norm_factor = float(max_norm_factor)
        self.residual_factor = float(residual_factor)
        self.stall_accept = float(stall_accept)
        # the guard's patch: patch_fraction L, in whole cells (one cell up to 128^2 full cells)
        self.patch_fraction = float(patch_fraction)
        self._patch = max(1, int(self.patch_fraction * equations.grid.half_width / equations.grid.dx + 1e-9))
        self.diverge_factor = float(diverge_factor)
        self.backtrack_growth = float(backtrack_growth)
        self.thin_cells = float(thin_cells)
        self.thin_fraction = float(thin_fraction)
        self.traction_fraction = float(traction_fraction)
        self.film_form_cells, self.distributive_cells = float(film_form_cells), float(distributive_cells)
        self.distributive_cells_max = float(distributive_cells_max)
        mesh = equations.grid.mesh
        # the film form P dh = -R
        self.film = FilmIncrement(equations, linear_tolerance)
        zero = fipy.CellVariable(mesh=mesh, value=0.0)
        self.distributive = bool(distributive) and not equations.rigid and equations.operator_name == "free"
        if self.distributive:
            # traction form, for the thick film: dq/(a_q dt) - div(M grad dq) = -R
            self._dq = fipy.CellVariable(mesh=mesh, name="dq")
            self._dq.constrain(0.0, equations.grid.open_faces)
            self._inv_adt = fipy.CellVariable(mesh=mesh, value=1.0)
            def traction_form():
                return (fipy.ImplicitSourceTerm(coeff=self._inv_adt, var=self._dq)
                        == fipy.DiffusionTerm(coeff=equations.face_mobility, var=self._dq) - zero)

            self.linear_q = AssembledSolver(traction_form, self._dq, rtol=linear_tolerance, maxiter=MAX_GMRES)
        self.last_stats = {}
        self._stiff = None

    @property
    def linear(self):
        """The film form's AssembledSolver (``film.linear``)."""
        return self.film.linear

    @property
    def linear_iterations(self):
        """GMRES iterations of every FiPy-assembled solve so far."""
        return self.linear.iterations + (self.linear_q.iterations if self.distributive else 0)

    def assemble(self, h, dpi, dt, p, distributive):
        """Assemble the increment operators at the iterate (thickness h, Pi'(h) ``dpi``, film
        pressure p) for a step ``dt``: the film form, and with ``distributive`` the thin/thick
        split and the traction form."""
        g, e = self.equations.grid, self.equations
        if distributive:
            # thin where the film's own rate dominates the elastic term, dt M E* k^3 / 2 < 1
            # (k below the crossover k_c), at the transition wavenumber k = pi / max(thin_cells
            # dx, thin_fraction L). A fixed length, not the grid scale: judged at the grid scale
            # the thin set would shrink under refinement and the scheme change with the grid.
            # Not too long (L/8): a dewetting contact's whole thin film must count as thin, or
            # the traction form, the thick film's model, is used where the elastic term sets the
            # rate and the iteration diverges or stalls (docs/numerics.md section 6 has the counts)
            k = np.pi / max(self.thin_cells * g.dx, self.thin_fraction * g.half_width)
            self._thin = self._crossover(h, dt) > k
            self._unit = None
        k0 = self.film_wavenumber(h, dt, distributive)
        self.film.assemble(h, dpi, dt, p, k0)
        if distributive:
            a, _ = stiffness(e.contact_modulus, k0)
            self._stiff = self._thin & (-np.broadcast_to(dpi, g.shape) > STIFF_OVER_ELASTIC * a)
            self._stiff_unit = None
            # the traction form's local compliance 1/a_q = 4 / (E* k_q) at the domain's longest
            # wave k_q = pi / (traction_fraction L): never below the half-space's 2 / (E* k), so
            # that no elastic mode is over-corrected. At a_q = a (k0 = pi/(2 dx)) the long waves
            # of the thick film were over-corrected by up to k0 L / (2 pi), a factor growing with
            # the grid. The thin cells, whose traction the film form sets, enter it as dq = 0 (a
            # penalty): left free, their dq shaped the thick cells' solution next to them and
            # was then dropped, and the residual sat at the thin/thick interface
            inv_adt = 4 * self.traction_fraction * g.half_width / (np.pi * e.contact_modulus * dt)
            self._inv_adt.setValue(g.to_fipy(np.where(self._thin, PENALTY * inv_adt, inv_adt)))
            self.linear_q.assemble()

    def film_wavenumber(self, h, dt, distributive):
        """The wavenumber k0 (1/m) at which the film form's local stiffness
        ``s(k) = (E*/4)(k0 + k^2/k0)`` is exact (it exceeds ``E*|k|/2`` by ``(k0/k + k/k0)/2``).

        Film form alone: ``pi / (film_form_cells dx)``. Distributive increment: the crossover
        ``k_c`` of the thinnest thin cell, the longest wave the elastic term still sets there,
        kept within ``[pi / (distributive_cells_max dx), pi / (distributive_cells dx)]``."""
        dx = self.equations.grid.dx
        if not distributive:
            # alone, the film form is made exact near the grid scale: the elastic term's rate
            # grows as k^3, so the grid's shortest waves are the stiffest it must correct
            # (the counts against other n: docs/numerics.md section 6)
            return np.pi / (self.film_form_cells * dx)
        finest = np.pi / (self.distributive_cells * dx)
        if not self._thin.any():
            return finest
        # On the thin cells the elastic term sets the rate of the waves from k_c to the grid's
        # pi/dx. Made exact at a fixed fraction of the grid's pi/dx, s over-stiffens the waves
        # near k_c by k0 / (2 k_c), a factor that doubles with every refinement; made exact at
        # k_c itself, the fourth-order term b = E*/(4 k0) outgrows what the AMG preconditioner
        # handles. Hence k_c clipped to [pi/(distributive_cells_max dx), pi/(distributive_cells
        # dx)] (docs/numerics.md section 6 has the counts)
        kc = self._crossover(float(h[self._thin].min()), dt)
        return float(np.clip(kc, np.pi / (self.distributive_cells_max * dx), finest))

    def _crossover(self, h, dt):
        e = self.equations
        return crossover_wavenumber(mobility(h, e.viscosity), dt, e.contact_modulus)

    def increment(self, r):
        """The film-form increment dh, ``P dh = -r``, at the last assembled operator."""
        return self.film.solve(r)

    def _distributive_increment(self, r):
        """The switched (distributive) increment (dh, dq, dD), in the spirit of Venner and
        Lubrecht: where the film is thin (the film's own rate dominates at the transition
        wavelength) the film form gives dh, and the elastic traction ``K(dh - dD)`` that makes
        it over the whole surface is kept on the thin cells; where the film is thick the
        traction form gives dq. The surface of the thick film then follows the contact's
        deformation, as it must, instead of being held in place by a traction the liquid there
        cannot carry (with the film form alone, that traction made a first iterate whose
        residual in the outer film was 1e3-1e4 times the starting one). The thin cells' traction
        is the whole surface's K(dh - dD) kept there, not a traction carried by the thin cells
        alone that makes dh exactly there: that is a flat-punch problem, singular at the
        support's edge, whose spike at the thin/thick interface grows sharper with the grid.
        Only where the film itself is stiff (``-Pi' > STIFF_OVER_ELASTIC a``: loaded pillar tops,
        dry cells) is dh held at the film form's there, by the traction that makes it on those
        cells (``FilmEquations.support_traction``): such a film carries its load like a punch."""
        e, g = self.equations, self.equations.grid
        thin, dh1 = self._thin, None
        if thin.any():
            dh1 = self.increment(r)
            if self._unit is None:
                self._unit = e.support_unit_traction(thin, self.traction_tolerance)
            dqa, dDt = e.traction_increment(dh1, self.traction_tolerance)
            dqt = np.where(thin, dqa, 0.0)
        else:
            # all thick: the traction form everywhere, the load kept by the body's unit traction
            dqt, dDt, self._unit = np.zeros(g.shape), 0.0, e.unit_traction
        dqh = g.from_fipy(self.linear_q.solve(-self.film.volumes * g.to_fipy(np.where(thin, 0.0, r)),
                                              what="the traction-form increment"))
        dqh = np.where(thin, 0.0, dqh)
        # the load is kept through the thin cells' unit traction
        c = (g.integral(dqh) + g.integral(dqt)) / g.integral(self._unit)
        dq = dqt + dqh - c * self._unit
        dD = dDt + c
        dh = e.compliance(dq) + dD
        stiff = self._stiff
        if dh1 is not None and stiff is not None and stiff.any():
            # the stiff cells held at the film form's dh: the traction x on them that moves
            # their surface by the difference, its load taken off through their unit traction,
            # which moves their surface and the apex alike, so leaves h there as it is
            if self._stiff_unit is None:
                self._stiff_unit = e.support_unit_traction(stiff, self.traction_tolerance)
            x = e.support_traction(stiff, np.where(stiff, dh1 - dh, 0.0), self.traction_tolerance,
                                   "the stiff cells' traction")
            c = g.integral(x) / g.integral(self._stiff_unit)
            dq = dq + x - c * self._stiff_unit
            dD = dD + c
            dh = e.compliance(dq) + dD
        return dh, dq, float(dD)

    def step(self, state, dt, guess=None):
        """One backward-Euler step of ``dt`` (s) from ``state``; ``guess`` a FilmState whose
        (q, apex) start the iteration (a predictor), else the old state's. The distributive
        increment first; if its linear solve fails, or it diverges, the film form (slower).
        A stalled distributive iteration is returned as it is: the step is retried shorter,
        unless it came within STALL_ACCEPT of the tolerance (then it is returned converged).
        No film-form retry after a stall: a stall is the step being too long, which the film
        form (the slower iteration) does not change; a shorter step does."""
        result = self._iterate(state, dt, guess, self.distributive)
        if result.converged or not self.distributive or result.stalled:
            return result
        first = result
        result = self._iterate(state, dt, guess, False)
        result.iterations += first.iterations
        result.history = first.history + result.history
        if not result.converged:
            result.message = f"distributive increment: {first.message}; film form: {result.message}"
        self.last_stats["fallback"] = True
        return result

    def _iterate(self, state, dt, guess, distributive):
        e = self.equations
        t_step = state.time + dt
        u_old = e.tangential_displacement(state.q) if e.surface_velocity else None
        start = state if guess is None else guess
        # the start moved to carry the load exactly (the increments keep the start's load)
        q, apex = e.carrying_the_load(start.q, start.apex)
        mixer = Anderson(self.anderson_depth)
        history, stats = [], {"assemblies": 0, "restarts": 0, "gmres": 0, "cg": 0, "backtracks": 0,
                              "distributive": distributive, "trace": []}
        self.last_stats = stats
        h_assembled = None
        h, w = e.thickness(q, apex)
        if guess is not None and not (h > 0).all():
            q, apex = e.carrying_the_load(state.q, state.apex)
            h, w = e.thickness(q, apex)
        if not (h > 0).all():
            # a BDF2 base state (a combination of two states) need not be a film
            return StepResult(e.state(t_step, h, q, w, apex), dt, False, 0, np.inf,
                              message="no positive film to start the iteration from (guess and base state)")

        def failed(message, it, residual, stalled=False):
            last = e.state(t_step, h, q, w, apex)
            return StepResult(last, dt, False, it, residual, history=history, message=message, stalled=stalled)

        # the best iterate that met every test to stall_accept x the tolerance (STALL_ACCEPT)
        near = None

        def stall(message, it):
            if near is None:
                return failed(message, it, history[-1], stalled=True)
            measure, h_n, q_n, w_n, apex_n, net_div_n, residual_n, largest_n, it_n = near
            stats["largest"], stats["stall_accepted"] = largest_n, it_n
            return StepResult(e.state(t_step, h_n, q_n, w_n, apex_n), dt, True, it, residual_n,
                              outflow=-dt * e.grid.integral(net_div_n), history=history, stalled=True,
                              message=f"accepted at iteration {it_n} ({measure:.2e}, within {self.stall_accept:g} x "
                                      f"the tolerance {self.tolerance:.1e}) after a stall: {message}")

        previous = None
        last_change, rate = None, FIRST_RATE
        for it in range(1, self.max_iterations + 1):
            pi, dpi = e.disjoining_pressure(h)
            p = q - pi
            r, net_div = e.residual(h, p, q, state.h, u_old, dt)
            r_dt = r * dt
            rel = r_dt / h
            residual = _rms(rel)
            # the guard: the relative mass balance of patches of a fixed size
            patched = patch_balance(r_dt, h, self._patch)
            guard, largest = _rms(patched), float(np.max(np.abs(patched)))
            if previous is not None and residual > self.backtrack_growth * previous[2] and stats["backtracks"] < MAX_BACKTRACKS:
                # the update overshot (the increment operator is a local model of the
                # Jacobian): go back three quarters of the way, restart the mixing
                stats["backtracks"] += 1
                q0, apex0 = previous[0], previous[1]
                q, apex = q0 + BACKTRACK_FRACTION * (q - q0), apex0 + BACKTRACK_FRACTION * (apex - apex0)
                h, w = e.thickness(q, apex)
                mixer = Anderson(self.anderson_depth)
                continue
            previous = (q, apex, residual)
            moved = None if h_assembled is None else np.abs(np.log(h / h_assembled))
            if moved is None or np.max(moved) > self.reassemble:
                # a stiff cell's -Pi' varies as h^-(n+1): its move invalidates the history
                restart = (self.restart_on_assembly and moved is not None and distributive and self._stiff is not None
                           and self._stiff.any() and np.max(moved[self._stiff]) > self.reassemble)
                self.assemble(h, dpi, dt, p, distributive)
                if restart:
                    mixer = Anderson(self.anderson_depth)
                    stats["restarts"] += 1
                h_assembled = h.copy()
                stats["assemblies"] += 1
            gmres_before = self.linear_iterations
            try:
                if distributive:
                    dh, dq, dD = self._distributive_increment(r)
                else:
                    dh = self.increment(r)
            except (LinearSolveError, RuntimeError) as err:
                return failed(f"iteration {it}: {err}", it, residual)
            stats["gmres"] += self.linear_iterations - gmres_before
            rel_change = dh / h
            change, largest_change = _rms(rel_change), float(np.max(np.abs(rel_change)))
            if last_change is not None and last_change > 0:
                rate = min(change / last_change, RATE_MAX)
            last_change = change
            # the error of this iterate, estimated from its change (RATE_MAX)
            error = change / (1.0 - rate)
            stats["trace"].append((residual, guard, largest, change, largest_change))
            history.append(max(guard / self.residual_factor, change))
            if not np.isfinite(history[-1]):
                return failed(f"non-finite residual at iteration {it}", it, np.inf)
            tol_r = self.residual_factor * self.tolerance
            if (error < self.tolerance and largest_change < self.max_norm_factor * self.tolerance
                    and guard < tol_r and largest < self.max_norm_factor * tol_r):
                new = e.state(t_step, h, q, w, apex)
                outflow = -dt * e.grid.integral(net_div)
                stats["largest"] = largest
                return StepResult(new, dt, True, it, residual, outflow=outflow, history=history)
            loose, tol_l = self.stall_accept * self.tolerance, self.stall_accept * tol_r
            if (self.stall_accept > 1 and error < loose and largest_change < self.max_norm_factor * loose
                    and guard < tol_l and largest < self.max_norm_factor * tol_l
                    and (near is None or history[-1] < near[0])):
                near = (history[-1], h, q, w, apex, net_div, residual, largest, it)
            if history[-1] > max(self.diverge_factor * min(history), 10.0):
                return failed(f"the fixed point diverged: residual {history[-1]:.2e} at iteration {it}, "
                              f"more than {self.diverge_factor:g} x its best {min(history):.2e}", it, history[-1])
            doomed = self._doomed(history)
            if doomed:
                return stall(doomed, it)
            if not distributive:
                try:
                    dq, dD = e.traction_increment(dh, self.traction_tolerance)
                except RuntimeError as err:
                    return failed(f"iteration {it}: {err}", it, residual)
            stats["cg"] += getattr(e.operator, "last_iterations", 0)
            x = np.append(q.ravel(), apex)
            f = np.append(dq.ravel(), dD)
            x_next = mixer(x, f, rel_change)
            q_next, apex_next = x_next[:-1].reshape(q.shape), float(x_next[-1])
            h_next, w_next = e.thickness(q_next, apex_next)
            if not (h_next > 0).all():
                # Anderson overshoot into h <= 0: restart the mixing from the plain increment,
                # shortened to at most half the way to h = 0 in every cell
                mixer = Anderson(self.anderson_depth)
                shrinking = dh < 0
                reach = float(np.min(h[shrinking] / -dh[shrinking])) if shrinking.any() else np.inf
                lam = min(1.0, 0.5 * reach)
                q_next, apex_next = q + lam * dq, apex + lam * dD
                h_next, w_next = e.thickness(q_next, apex_next)
                if not (h_next > 0).all():
                    return failed(f"iteration {it}: the film closed (h <= 0) even on a shortened increment",
                                  it, history[-1])
            q, apex, h, w = q_next, apex_next, h_next, w_next
        return stall(f"fixed point did not converge in {self.max_iterations} iterations "
                     f"(residual {history[-1]:.2e} > tolerance {self.tolerance:.1e})", self.max_iterations)

    def _doomed(self, history, window=STALL_WINDOW, margin=STALL_MARGIN):
        """Why the step cannot converge in its remaining iterations, or "" (rate over ``window``)."""
        n = len(history)
        if n < 2 * window:
            return ""
        rate = (history[-1] / history[-1 - window]) ** (1.0 / window)
        if rate < 1.0:
            needed = math.log(self.tolerance / history[-1]) / math.log(rate)
            if needed <= margin * (self.max_iterations - n):
                return ""
        return (f"the fixed point stalls (contraction {rate:.3f} per iteration over the last {window}, "
                f"residual {history[-1]:.2e}); stopped after {n} of {self.max_iterations} iterations")


class RigidSecant:
    """Backward Euler for a rigid sphere, ``D = D_n + dt F / Phi(D)`` with
    ``Phi(D) = integral phi dA`` and ``div(M(D + g0) grad phi) = 1``, by the secant method.

    The apex must stay above the substrate's highest point; a contact zone sqrt(2 R D)
    narrower than ``min_cells`` cells is under-resolved (a ResolutionWarning, once)."""

    def __init__(self, equations, tolerance=1e-6, max_iterations=60, linear_tolerance=1e-10, min_cells=4):
        self.equations = equations
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.min_cells = min_cells
        g = equations.grid
        self._phi = fipy.CellVariable(mesh=g.mesh, name="phi")
        self._phi.constrain(0.0, g.open_faces)
        self.linear = AssembledSolver(lambda: fipy.DiffusionTerm(coeff=equations.face_mobility, var=self._phi) == 1.0,
                                      self._phi, rtol=linear_tolerance, maxiter=400)
        self.ceiling = float(equations.topography.max())
        self._warned = False
        self.last_stats = {}

    def flow(self, apex):
        """``Phi(D)`` (m^4/(Pa s)) and phi for the film ``h = D + g0``."""
        e, g = self.equations, self.equations.grid
        e.set_thickness(apex + e.g0)
        self.linear.assemble()
        phi = g.from_fipy(self.linear.solve(what="the rigid-sphere flow potential"))
        return g.integral(phi), phi

    def state(self, apex, rate, time, phi=None):
        """The rigid state at apex D and approach rate dD/dt: ``p_f = (dD/dt) phi``."""
        from .state import FilmState

        h = apex + self.equations.g0
        p = np.zeros_like(h) if phi is None else rate * phi
        return FilmState(time, h, p, np.zeros_like(h), p.copy(), float(apex))

    def _check_resolution(self, apex):
        e = self.equations
        zone = math.sqrt(2 * e.sphere_radius * max(apex - self.ceiling, 0.0))
        if not self._warned and zone < self.min_cells * e.grid.dx:
            self._warned = True
            warnings.warn(f"the rigid sphere's contact zone sqrt(2 R D) = {zone:.3g} m spans fewer than "
                          f"{self.min_cells} cells (dx = {e.grid.dx:.3g} m): the squeeze is under-resolved",
                          ResolutionWarning, stacklevel=4)

    def step(self, state, dt, guess=None):
        """One step of ``dt`` (s) from ``state``; ``guess`` (a FilmState) supplies the second
        secant point (the first if the base apex of a BDF2 step lies below the substrate top)."""
        d_old = state.apex
        force = self.equations.force

        def f(d):
            Phi, phi = self.flow(d)
            return d - d_old - dt * force / Phi, Phi, phi

        history = []

        def failed(message, it, residual):
            return StepResult(state, dt, False, it, residual, history=history, message=message)

        try:
            d0 = d_old
            if not d0 > self.ceiling:
                if guess is None or not guess.apex > self.ceiling:
                    return failed(f"the step's base apex {d0:.3g} m lies below the substrate top "
                                  f"{self.ceiling:.3g} m and no guess above it was given", 0, np.inf)
                d0 = guess.apex
            f0, *_ = f(d0)
            # second secant point: the predictor, else explicit Euler, kept above the substrate
            d1 = guess.apex if guess is not None and guess.apex != d0 else d0 - f0
            if not d1 > self.ceiling:
                d1 = self.ceiling + 0.5 * (d0 - self.ceiling)
        except LinearSolveError as err:
            return failed(str(err), 0, np.inf)
        for it in range(1, self.max_iterations + 1):
            if not d1 > self.ceiling:
                return failed(f"the sphere reached the substrate (apex {d1:.3g} m <= substrate top "
                              f"{self.ceiling:.3g} m)", it, np.inf)
            try:
                f1, Phi, phi = f(d1)
            except LinearSolveError as err:
                return failed(str(err), it, np.inf)
            history.append(abs(f1) / abs(d_old))
            if history[-1] < self.tolerance:
                self._check_resolution(d1)
                new = self.state(d1, force / Phi, state.time + dt, phi)
                outflow = -(self.equations.grid.integral(new.h) - self.equations.grid.integral(state.h))
                return StepResult(new, dt, True, it, history[-1], outflow=outflow, history=history)
            d0, d1, f0 = d1, d1 - f1 * (d1 - d0) / (f1 - f0), f1
        return failed("rigid-sphere secant iteration did not converge", self.max_iterations, history[-1])
