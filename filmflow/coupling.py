"""The coupled film-elastomer model: its equations (filmflow.equations) and the scheme that
advances them by one implicit step (filmflow.fixedpoint), assembled from a configuration.

Film (paper eq 2, substrate at rest)::

    dh/dt + div( h v_e / 2 - h^3/(12 eta) grad p_f ) = 0,     p_f = 0 on the open boundary

Elastomer (quasi-static, docs/model.md section 4): ``h = g0 + D + w``, ``w = G q`` with
``g0 = r^2/(2R) - z_topo``, ``q = p_f + Pi(h)``, and the apex height D carries the load,
``integral q dA = F``. Time stepping is by backward differences (BDF2 by default,
filmflow.stepcontrol), each step posed as a backward-Euler problem from a base state
(``step(base, dt_eff)``); the nonlinear step is the sequential
fixed point of filmflow.fixedpoint (the monolithic Newton reference, filmflow.monolithic,
solves the same equations). The rigid limit (``rigid = True``) has no elastomer:
``h = D + g0`` and only D evolves.
"""


import warnings

import numpy as np
from threadpoolctl import threadpool_limits

from elastic import reference as ref
from elastic import topography as topo

from .config import ResolutionWarning  # re-exported: tests and users import it from here
from .equations import FilmEquations, mobility
from .fixedpoint import FixedPoint, RigidSecant
from .grid import FilmGrid
from .wetting import DisjoiningPressure, adhesion_from_config, packet_growth_rate


class CoupledFilm:
    """The coupled model on a FilmGrid; ``step(state, dt, guess=None)`` advances it.

    Parameters (SI): ``young`` E (Pa), ``poisson``, ``sphere_radius`` R (m), ``viscosity``
    eta (Pa s), ``force`` F (N), ``topography`` z_topo on the grid (m), ``operator``
    "free" | "periodic", ``rigid`` (no elastomer deformation), ``surface_velocity`` (keep
    the tangential elastomer velocity term), ``tolerance`` (fixed point: RMS over cells of
    ``R dt / h`` and of ``dh / h``), ``max_iterations``, ``anderson_depth``,
    ``linear_tolerance`` (relative, of the film increment's GMRES), ``disjoining`` (a
    filmflow.wetting.DisjoiningPressure, or None for a fully wetting liquid), ``start``
    "hertz" | "undeformed" with ``initial_gap`` (m), as ``time.start`` (None: "undeformed" for
    a rigid sphere, else "hertz"; :meth:`initial_state`). ``config`` is set by
    :meth:`from_config` (the driver reads ``time`` and ``output`` from it).
    ``equations`` (filmflow.equations.FilmEquations) holds the physics, ``scheme`` the solver.
    """

    def __init__(self, grid, young, poisson, sphere_radius, viscosity, force, topography=None,
                 operator="free", rigid=False, surface_velocity=True, tolerance=1e-6,
                 max_iterations=60, anderson_depth=20, linear_tolerance=1e-1, disjoining=None, start=None,
                 initial_gap=0.3e-6):
        if start is None:
            start = "undeformed" if rigid else "hertz"
        if start not in ("hertz", "undeformed"):
            raise ValueError(f"start must be 'hertz' or 'undeformed', got {start!r}")
        self._start = (start, float(initial_gap))
        self.config = None
        self.equations = FilmEquations(grid, young, poisson, sphere_radius, viscosity, force, topography,
                                       operator=operator, rigid=rigid, surface_velocity=surface_velocity,
                                       disjoining=disjoining)
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        if rigid:
            self.scheme = RigidSecant(self.equations, tolerance, max_iterations)
        else:
            self.scheme = FixedPoint(self.equations, tolerance, max_iterations, anderson_depth, linear_tolerance)

    @classmethod
    def from_config(cls, config):
        """The coupled model of a resolved :class:`filmflow.config.Config` (the plane problem,
        ``domain.symmetry`` "none" or "quarter"). The fixed point's tolerance is
        ``solver.tolerance``, or, when that is 0 (the default), the tenth of ``time.tolerance``
        it follows (SolverConfig.fixed_point_tolerance); ``model.tolerance`` holds the value
        used. The configuration's warnings are issued as ResolutionWarning."""
        e, liq, sub, dom, sol = config.elastomer, config.liquid, config.substrate, config.domain, config.solver
        if dom.symmetry == "axisymmetric":
            raise ValueError("domain.symmetry = 'axisymmetric' is the rings' model: "
                             "filmflow.axisymmetric.AxisymmetricFilm.from_config")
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
        model = cls(grid, e.young, e.poisson, e.radius, liq.viscosity, config.load.force, topography=z,
                    operator=e.operator, rigid=e.rigid, tolerance=sol.fixed_point_tolerance(config.time),
                    max_iterations=sol.max_iterations, anderson_depth=sol.anderson_depth,
                    linear_tolerance=sol.linear_tolerance, disjoining=disjoining, start=config.time.start,
                    initial_gap=config.time.initial_gap)
        model.config = config
        return model

    # the equations' attributes, read by the driver, the diagnostics and the tests
    grid = property(lambda self: self.equations.grid)
    topography = property(lambda self: self.equations.topography)
    g0 = property(lambda self: self.equations.g0)
    force = property(lambda self: self.equations.force)
    rigid = property(lambda self: self.equations.rigid)
    disjoining = property(lambda self: self.equations.disjoining)
    contact_modulus = property(lambda self: self.equations.contact_modulus)
    sphere_radius = property(lambda self: self.equations.sphere_radius)
    operator = property(lambda self: self.equations.operator)
    operator_name = property(lambda self: self.equations.operator_name)
    surface_velocity = property(lambda self: self.equations.surface_velocity)
    viscosity = property(lambda self: self.equations.viscosity)
    young = property(lambda self: self.equations.young)
    poisson = property(lambda self: self.equations.poisson)

    @property
    def linear_iterations(self):
        """GMRES iterations of the film increment solves since construction (0 for the rigid
        sphere, whose flow solves are not counted): filmflow.compare reports them."""
        return 0 if self.rigid else self.scheme.linear_iterations

    def elastic_response(self, h):
        """Traction q (Pa), displacement w (m) and apex height D (m) for film thickness h."""
        return self.equations.elastic_response(h)

    def tangential_displacement(self, q):
        """In-plane elastomer displacement (ux, uy) on the grid from the traction q."""
        return self.equations.tangential_displacement(q)

    def state_from_thickness(self, h, time):
        """The full state implied by a film thickness field (all other fields follow from h)."""
        if self.rigid:
            raise ValueError("a rigid sphere's state is set by its apex height, not a film field")
        q, w, apex = self.elastic_response(h)
        return self.equations.state(time, h.copy(), q, w, apex)

    # ---------------------------------------------------------------- initial states
    def undeformed_state(self, initial_gap):
        """The sphere's apex ``initial_gap`` (m) above the substrate's highest point, the load
        carried by the squeeze pressure of that gap: ``p_f = F phi / Phi`` (the rigid-sphere
        flow, filmflow.fixedpoint.RigidSecant) and, if deformable, ``h = g0 + D + G p_f``.

        A consistent start: the film pressure of an undeformed sphere approaching at the
        rate the load sets (prescribing the undeformed h instead would make the elastomer
        carry the load as a flat punch, with its edge singularity at the domain boundary)."""
        e = self.equations
        apex = initial_gap + float(e.topography.max())
        rigid = self.scheme if self.rigid else RigidSecant(e)
        Phi, phi = rigid.flow(apex)
        start = rigid.state(apex, self.force / Phi, 0.0, phi)
        if self.rigid:
            return start
        pi, _ = e.disjoining_pressure(start.h)
        q = start.p + pi
        h, w = e.thickness(q, apex)
        return e.state(0.0, h, q, w, apex)

    def hertz_state(self, film_thickness):
        """Hertzian start: the elastomer already flattened by the load F (Hertz theory) over a
        film of uniform thickness ``film_thickness`` (m) above the substrate's top level."""
        if self.rigid:
            raise ValueError("time.start = 'hertz' needs a deformable elastomer (elastomer.rigid = false)")
        r = np.hypot(self.grid.X, self.grid.Y)
        gap = ref.hertz_gap(r, self.force, self.sphere_radius, self.contact_modulus)
        h = film_thickness + float(self.topography.max()) + np.maximum(gap, 0.0) - self.topography
        return self.state_from_thickness(h, 0.0)

    def initial_state(self):
        """The configured start: ``start = "hertz"`` (:meth:`hertz_state`) or ``"undeformed"``
        (:meth:`undeformed_state`), of ``initial_gap``."""
        start, gap = self._start
        return self.hertz_state(gap) if start == "hertz" else self.undeformed_state(gap)

    def fastest_growth(self, state):
        """The growth rate (1/s) of the film's fastest spinodal wave packet in ``state``
        (:func:`filmflow.wetting.packet_growth_rate`: the dispersion relation of a flat film
        averaged over the packet's size, modes up to the grid's pi/dx, each cell its own
        adhesion energy); 0 without wetting. The driver keeps ``sigma dt_eff <=
        time.spinodal_limit`` with it."""
        e = self.equations
        if e.disjoining is None or e.rigid:
            return 0.0
        _, dpi = e.disjoining_pressure(state.h)
        return packet_growth_rate(dpi, mobility(state.h, e.viscosity), e.contact_modulus, e.grid.dx)

    # ---------------------------------------------------------------- the step
    def step(self, state, dt, guess=None):
        """Solve one backward-Euler problem of ``dt`` (s) from ``state`` (a BDF2 step's base
        state and dt_eff: filmflow.stepcontrol.StepController.problem); ``guess`` (a FilmState,
        e.g. the step controller's predictor) starts the iteration. A pure function of its
        arguments: no solver state is carried from one step to the next."""
        # one BLAS thread: the step's vector operations are too small to share out, and idle
        # OpenBLAS threads spin-wait, taking the cores the solve needs on a shared machine
        with threadpool_limits(limits=1, user_api="blas"):
            return self.scheme.step(state, dt, guess)


def build_model(config):
    """``CoupledFilm.from_config(config)`` (the name scripts and the docs use)."""
    return CoupledFilm.from_config(config)
