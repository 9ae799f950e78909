"""One implicit time step of the coupled film-elastomer system.

Film (paper eq 2, substrate at rest)::

    dh/dt + div( h v_e / 2 - h^3/(12 eta) grad p_f ) = 0,     p_f = 0 on the open boundary

Elastomer (quasi-static, MODEL.md section 4): the film thickness fixes the elastomer surface,
``w = h - g0 - D`` with ``g0 = r^2/(2R) - z_topo``, and the traction on it is
``q = K w`` (K the stiffness, the inverse of the surface compliance of ``elastic``);
``p_f = q - Pi(h)``; the apex height D is the unknown that carries the load,
``integral q dA = F``.

Time stepping is backward Euler in h. The nonlinear step is a sequential fixed point
(film, then elastomer), written as a defect correction: with the residual
``R(h) = (h - h_n)/dt - div(M grad p_f(h)) + div(h v_e/2)`` of the current iterate, FiPy
solves the increment

    dh/dt - div(M c grad dh) + div(M grad(b lap dh)) = -R(h_j)

where ``c - b lap`` (``c = max(a - Pi', a/10)``, ``s(k) = a + b k^2 >= E*|k|/2``) is a local
approximation of the elastic stiffness: it carries the stiff local part of the coupling
inside the film solve, and the nonlocal remainder is iterated, accelerated by Anderson
mixing. At convergence the increment vanishes and the exact discrete equations hold.
The rigid limit (``rigid = True``) has no elastomer: ``h = D + g0`` and only D evolves.
"""


import warnings

import numpy as np
import fipy
from threadpoolctl import threadpool_limits
from fipy.solvers.scipy import LinearGMRESSolver

import elastic
from elastic import topography as topo

from .amg import ReusedAMGPreconditioner
from .grid import FilmGrid
from .state import FilmState, StepResult
from .wetting import DisjoiningPressure, adhesion_from_config


# Smallest local stiffness of the increment operator, as a fraction of a = E* k0 / 4.
C_FLOOR = 0.1


class ResolutionWarning(UserWarning):
    """A configuration the grid resolves poorly (see :meth:`filmflow.config.Config.warnings`)."""


def mobility(h, viscosity):
    """Film mobility ``M = h^3 / (12 eta)`` (m^3 / (Pa s))."""
    return h**3 / (12.0 * viscosity)


class Anderson:
    """Anderson mixing (type II) of a fixed-point map x -> x + f(x) over ``depth`` iterates."""

    def __init__(self, depth):
        self.depth = depth
        self.xs, self.fs = [], []

    def __call__(self, x, f):
        shape = x.shape
        x, f = x.ravel(), f.ravel()
        self.xs.append(x.copy())
        self.fs.append(f.copy())
        if len(self.xs) > self.depth + 1:
            self.xs.pop(0)
            self.fs.pop(0)
        if len(self.xs) < 2:
            return (x + f).reshape(shape)
        dX = np.stack([a - b for a, b in zip(self.xs[1:], self.xs[:-1])], axis=1)
        dF = np.stack([a - b for a, b in zip(self.fs[1:], self.fs[:-1])], axis=1)
        gamma, *_ = np.linalg.lstsq(dF, f, rcond=None)
        return (x + f - (dX + dF) @ gamma).reshape(shape)


class CoupledFilm:
    """The coupled model on a :class:`FilmGrid`; ``step(state, dt)`` advances it.

    Parameters (SI): ``young`` E (Pa), ``poisson``, ``sphere_radius`` R (m), ``viscosity``
    eta (Pa s), ``force`` F (N), ``topography`` z_topo on the grid (m), ``operator``
    "free" | "periodic", ``rigid`` (no elastomer deformation), ``surface_velocity`` (keep
    the tangential elastomer velocity term), ``tolerance`` (fixed point: RMS over cells of
    ``R dt / h`` and of ``dh / h``),
    ``max_iterations``, ``anderson_depth``, ``linear_tolerance``, ``disjoining`` (a
    :class:`filmflow.wetting.DisjoiningPressure`, or None for a fully wetting liquid).
    """

    def __init__(self, grid, young, poisson, sphere_radius, viscosity, force, topography=None,
                 operator="free", rigid=False, surface_velocity=True, tolerance=1e-6,
                 max_iterations=60, anderson_depth=20, linear_tolerance=1e-10, disjoining=None):
        self.grid = grid
        self.young, self.poisson = young, poisson
        self.contact_modulus = elastic.contact_modulus(young, poisson)
        self.sphere_radius = sphere_radius
        self.viscosity = viscosity
        self.force = force
        self.rigid = rigid
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.anderson_depth = anderson_depth
        self.disjoining = disjoining
        self.topography = np.zeros(grid.shape) if topography is None else np.asarray(topography, float)
        self.g0 = (grid.X**2 + grid.Y**2) / (2 * sphere_radius) - self.topography
        self.operator_name = operator
        if not rigid:
            ops = {"free": elastic.FreeHalfSpace, "periodic": elastic.PeriodicHalfSpace}
            if operator not in ops:
                raise ValueError(f"elastomer.operator must be 'free' or 'periodic', got {operator!r}")
            self.operator = ops[operator](grid.full_shape, grid.full_lengths, young, poisson)
            self.surface_velocity = surface_velocity and poisson < 0.5
            if operator == "free":
                self._unit_traction = self.operator.traction(np.ones(grid.full_shape))
                self._unit_load = self._unit_traction.sum() * grid.cell_area
            # local stiffness s(k) = (E*/4)(k0 + k^2/k0) >= E*|k|/2 (equal at k0). k0 = pi/(2 dx),
            # half the grid's Nyquist wavenumber, measured best of pi/(8..1 dx): 21 iterations per
            # step at 64 and 128 cells, 32 at 256 (pi/(4 dx): 27, 45, > 120)
            k0 = np.pi / (2 * grid.dx)
            self.stiffness_a = self.contact_modulus * k0 / 4
            self.stiffness_b = self.contact_modulus / (4 * k0)
        self._q_guess = None
        # the thick outer film turns traction errors into large flux errors (M ~ h^3): solve
        # the free-surface traction far below the fixed-point tolerance, or the map is noisy
        self.traction_rtol = 1e-13
        self._build_fipy(linear_tolerance)

    # ---------------------------------------------------------------- FiPy pieces
    def _build_fipy(self, linear_tolerance):
        mesh = self.grid.mesh
        self.precon = ReusedAMGPreconditioner()
        self.linear_solver = LinearGMRESSolver(tolerance=linear_tolerance, iterations=400,
                                               precon=self.precon)
        # film pressure with the ambient value on the open boundary: the explicit flux
        self._p = fipy.CellVariable(mesh=mesh, name="p_f")
        self._p.constrain(0.0, self.grid.open_faces)
        self._h = fipy.CellVariable(mesh=mesh, name="h")
        self._mobility_faces = mobility(self._h.faceValue, self.viscosity)
        self._pressure_flux_div = (self._mobility_faces * self._p.faceGrad).divergence
        # increment equation (see module docstring)
        self._dh = fipy.CellVariable(mesh=mesh, name="dh")
        self._dh.constrain(0.0, self.grid.open_faces)
        self._c = fipy.CellVariable(mesh=mesh, value=1.0)
        self._rhs = fipy.CellVariable(mesh=mesh)
        self._inv_dt = fipy.Variable(1.0)
        M = self._mobility_faces
        if self.rigid:
            # rigid sphere: div(M grad phi) = 1, phi = 0 on the open boundary; p_f = (dD/dt) phi
            self._phi = fipy.CellVariable(mesh=mesh, name="phi")
            self._phi.constrain(0.0, self.grid.open_faces)
            self._rigid_eq = fipy.DiffusionTerm(coeff=M, var=self._phi) == 1.0
        else:
            b = self.stiffness_b
            self._increment_eq = (fipy.ImplicitSourceTerm(coeff=self._inv_dt, var=self._dh)
                                  == fipy.DiffusionTerm(coeff=M * self._c.faceValue, var=self._dh)
                                  - fipy.DiffusionTerm(coeff=(M, b), var=self._dh)
                                  - self._rhs)

    def _pressure_divergence(self, h, p):
        """``div(M(h) grad p)`` on the cells (p = 0 on the open boundary), FiPy discretisation."""
        self._h.setValue(self.grid.to_fipy(h))
        self._p.setValue(self.grid.to_fipy(p))
        return self.grid.from_fipy(self._pressure_flux_div.value)

    def _advection_divergence(self, h, u, u_old, dt):
        """``div(h v_e / 2)`` with ``v_e = (u - u_old)/dt`` (zero normal velocity on mirror planes)."""
        grid = self.grid
        v = fipy.CellVariable(mesh=grid.mesh, rank=1,
                              value=np.stack([grid.to_fipy((a - b) / dt) for a, b in zip(u, u_old)]))
        vf = v.faceValue.value.copy()
        if grid.mirror_faces is not None:
            vf[0, grid.mesh.facesLeft.value] = 0.0
            vf[1, grid.mesh.facesBottom.value] = 0.0
        self._h.setValue(grid.to_fipy(h))
        flux = fipy.FaceVariable(mesh=grid.mesh, rank=1, value=vf) * self._h.faceValue / 2
        return grid.from_fipy(flux.divergence.value)

    # ---------------------------------------------------------------- elastomer
    def elastic_response(self, h):
        """Traction q (Pa), displacement w (m) and apex height D (m) for film thickness h.

        ``w = h - g0 - D``, ``q = K w`` with ``integral q dA = F``: for the free half-space
        ``q = K(h - g0) - D K(1)`` and D follows from the load; for the periodic one the mean
        traction is ``F / area`` and D is the mean of ``h - g0`` (zero-mean w).
        """
        g = self.grid
        full = g.unfold(h - self.g0)
        if self.operator_name == "free":
            qa = self.operator.traction(full, x0=self._q_guess, rtol=self.traction_rtol)
            self._q_guess = qa
            apex = (qa.sum() * g.cell_area - self.force) / self._unit_load
            q = qa - apex * self._unit_traction
        else:
            mean = self.force / (g.full_lengths[0] * g.full_lengths[1])
            apex = full.mean()
            q = self.operator.traction(full, mean=mean)
        return g.fold(q), g.fold(full - apex), float(apex)

    def tangential_displacement(self, q):
        """In-plane elastomer displacement (ux, uy) on the grid from the traction q."""
        g = self.grid
        return tuple(g.fold(u) for u in self.operator.tangential_displacement(g.unfold(q)))

    def _disjoining(self, h):
        if self.disjoining is None:
            return 0.0, 0.0
        return self.disjoining.pressure(h), self.disjoining.derivative(h)

    def state_from_thickness(self, h, time):
        """The full state implied by a film thickness field (all other fields follow from h)."""
        if self.rigid:
            raise ValueError("a rigid sphere's state is set by its apex height, not a film field")
        q, w, apex = self.elastic_response(h)
        pi, _ = self._disjoining(h)
        return FilmState(time, h.copy(), q - pi, w, q, apex)

    # ---------------------------------------------------------------- initial states
    def undeformed_state(self, initial_gap):
        """Undeformed sphere with its apex ``initial_gap`` (m) above the highest point of the substrate."""
        apex = initial_gap + float(self.topography.max())
        h = apex + self.g0
        if self.rigid:
            return self._rigid_state(apex, 0.0, h, 0.0)
        return self.state_from_thickness(h, 0.0)

    def hertz_state(self, film_thickness):
        """Hertzian start: the elastomer already flattened by the load F (Hertz theory) over a
        film of uniform thickness ``film_thickness`` (m) above the substrate's top level."""
        from elastic import reference as ref

        if self.rigid:
            raise ValueError("time.start = 'hertz' needs a deformable elastomer (elastomer.rigid = false)")
        R, Es = self.sphere_radius, self.contact_modulus
        a = ref.hertz_contact_radius(self.force, R, Es)
        p0 = ref.hertz_peak_pressure(a, R, Es)
        r = np.hypot(self.grid.X, self.grid.Y)
        gap = r**2 / (2 * R) - a**2 / R + ref.hertz_displacement(r, p0, a, Es)
        h = film_thickness + float(self.topography.max()) + np.maximum(gap, 0.0) - self.topography
        return self.state_from_thickness(h, 0.0)

    # ---------------------------------------------------------------- the step
    def step(self, state, dt):
        """Advance ``state`` by one backward-Euler step of ``dt`` (s); see the module docstring."""
        # one BLAS thread: the step's vector operations are small, and OpenBLAS threads
        # spin-waiting on a shared 2-core machine made them 5x slower (measured)
        with threadpool_limits(limits=1, user_api="blas"):
            if self.rigid:
                return self._rigid_step(state, dt)
            return self._soft_step(state, dt)

    def local_stiffness(self, dpi):
        """The coefficient ``c = max(a - Pi'(h), C_FLOOR a)`` (Pa/m) of the increment operator.

        ``a - Pi'`` follows the film's own stiffness where Pi is repulsive (pillar tops, dry
        spots). Where the attractive Pi' exceeds a the film is unstable at the grid scale and
        ``a - Pi'`` would make the increment operator indefinite: GMRES then ran to its
        iteration limit in every fixed-point iteration (measured on a 33 mJ/m^2 defect). The
        floor keeps it positive; the fixed point carries the rest, and the step size control
        shortens steps whose growth it cannot follow.
        """
        return np.maximum(self.stiffness_a - np.broadcast_to(dpi, self.grid.shape), C_FLOOR * self.stiffness_a)

    def _solve_increment(self, rhs):
        """FiPy solve of ``dh/dt - div(M c grad dh) + div(M grad(b lap dh)) = -rhs``."""
        g = self.grid
        self._rhs.setValue(g.to_fipy(rhs))
        self._dh.setValue(0.0)
        self._increment_eq.solve(var=self._dh, solver=self.linear_solver)
        self.precon.last_iterations = self.linear_solver.convergence.iterations
        return g.from_fipy(self._dh.value)

    def _residual(self, h, p, h_old, u_old, dt, q):
        div_p = self._pressure_divergence(h, p)
        r = (h - h_old) / dt - div_p
        adv = 0.0
        if self.surface_velocity:
            adv = self._advection_divergence(h, self.tangential_displacement(q), u_old, dt)
            r = r + adv
        return r, div_p - adv

    def _soft_step(self, state, dt):
        g = self.grid
        h_old = state.h
        u_old = self.tangential_displacement(state.q) if self.surface_velocity else None
        self._inv_dt.setValue(1.0 / dt)
        mixer = Anderson(self.anderson_depth)
        h = h_old.copy()
        history = []
        # errors relative to the local film thickness (RMS over cells): a norm relative to the
        # mean thickness is dominated by the thick outer film and accepts a short step with the
        # film unchanged; the max norm is set by a few corner cells that converge slowest
        for it in range(1, self.max_iterations + 1):
            q, w, apex = self.elastic_response(h)
            pi, dpi = self._disjoining(h)
            p = q - pi
            r, net_div = self._residual(h, p, h_old, u_old, dt, q)
            residual = float(np.sqrt(np.mean((r * dt / h) ** 2)))
            self._c.setValue(g.to_fipy(self.local_stiffness(dpi)))
            self._h.setValue(g.to_fipy(h))
            dh = self._solve_increment(r)
            change = float(np.sqrt(np.mean((dh / h) ** 2)))
            history.append(max(residual, change))
            if not np.isfinite(history[-1]):
                return StepResult(state, dt, False, it, np.inf, history=history,
                                  message="non-finite residual")
            if residual < self.tolerance and change < self.tolerance:
                new = FilmState(state.time + dt, h, p, w, q, apex)
                outflow = -dt * g.integral(net_div)
                return StepResult(new, dt, True, it, residual, outflow=outflow, history=history)
            h_next = mixer(h, dh)
            if not (h_next > 0).all():
                # Anderson overshoot into h <= 0: restart the mixing from the plain increment,
                # shortened to at most half the way to h = 0 in every cell
                mixer = Anderson(self.anderson_depth)
                shrinking = dh < 0
                reach = np.min(h[shrinking] / -dh[shrinking]) if shrinking.any() else np.inf
                h_next = h + min(1.0, 0.5 * reach) * dh
            h = h_next
        last = FilmState(state.time + dt, h, p, w, q, apex)
        return StepResult(last, dt, False, self.max_iterations, history[-1], history=history,
                          message=f"fixed point did not converge in {self.max_iterations} iterations "
                                  f"(residual {history[-1]:.2e} > tolerance {self.tolerance:.1e})")

    # ---------------------------------------------------------------- rigid sphere
    def _rigid_flow(self, apex):
        """``Phi(D) = integral phi dA`` and phi for ``div(M(D + g0) grad phi) = 1``."""
        h = apex + self.g0
        self._h.setValue(self.grid.to_fipy(h))
        self._phi.setValue(0.0)
        self._rigid_eq.solve(var=self._phi, solver=self.linear_solver)
        phi = self.grid.from_fipy(self._phi.value)
        return self.grid.integral(phi), phi

    def _rigid_state(self, apex, rate, h, time, phi=None):
        p = np.zeros_like(h) if phi is None else rate * phi
        return FilmState(time, h, p, np.zeros_like(h), p.copy(), float(apex))

    def _rigid_step(self, state, dt):
        """Backward Euler ``D = D_n + dt F / Phi(D)`` solved by the secant method in D."""
        d_old = state.apex

        def f(d):
            Phi, phi = self._rigid_flow(d)
            return d - d_old - dt * self.force / Phi, Phi, phi

        d0 = d_old
        f0, *_ = f(d0)
        d1 = d_old * (1 - 1e-3) if d_old > 0 else 1e-9
        history = []
        for it in range(1, self.max_iterations + 1):
            f1, Phi, phi = f(d1)
            history.append(abs(f1) / abs(d_old))
            if history[-1] < self.tolerance:
                rate = self.force / Phi
                new = self._rigid_state(d1, rate, d1 + self.g0, state.time + dt, phi)
                outflow = -(self.grid.integral(new.h) - self.grid.integral(state.h))
                return StepResult(new, dt, True, it, history[-1], outflow=outflow, history=history)
            d0, d1, f0 = d1, d1 - f1 * (d1 - d0) / (f1 - f0), f1
            if not d1 + self.g0.min() > 0:
                return StepResult(state, dt, False, it, np.inf, history=history,
                                  message="the sphere reached the substrate (apex <= 0)")
        return StepResult(state, dt, False, self.max_iterations, history[-1], history=history,
                          message="rigid-sphere secant iteration did not converge")


def build_model(config):
    """The coupled model for a resolved :class:`filmflow.config.Config`."""
    e, liq, sub, dom, sol = config.elastomer, config.liquid, config.substrate, config.domain, config.solver
    grid = FilmGrid(dom.half_width, dom.cells, dom.symmetry)
    z = None
    if np.isfinite(sub.period):
        centres, radii, heights = topo.jittered_square_array(
            sub.period, sub.rows, sub.pillar_radius, sub.pillar_height, sub.jitter_position,
            sub.jitter_radius, sub.jitter_height, sub.seed)
        z = topo.pillar_array(grid.x, grid.y, centres, radii, heights, sub.edge_width)
    for message in config.warnings():
        warnings.warn(message, ResolutionWarning, stacklevel=2)
    disjoining = None
    if config.wetting.enabled:
        n, m = config.wetting.exponents
        energy = adhesion_from_config(grid.X, grid.Y, config.wetting, config.defect, sub.seed)
        disjoining = DisjoiningPressure(energy, config.wetting.precursor, float(n), float(m))
    if disjoining is not None and e.rigid:
        raise ValueError("wetting.enabled = true needs a deformable elastomer (elastomer.rigid = false)")
    model = CoupledFilm(grid, e.young, e.poisson, e.radius, liq.viscosity, config.load.force, topography=z,
                        operator=e.operator, rigid=e.rigid, tolerance=sol.tolerance,
                        max_iterations=sol.max_iterations, anderson_depth=sol.anderson_depth,
                        linear_tolerance=sol.linear_tolerance, disjoining=disjoining)
    model.config = config
    t = config.time

    def initial_state():
        if t.start == "hertz":
            return model.hertz_state(t.initial_gap)
        return model.undeformed_state(t.initial_gap)

    model.initial_state = initial_state
    return model
