"""The flat-substrate problem in its axisymmetric form: one radius instead of the plane.

On a flat substrate with the defect at the origin, the film, the sphere and the load are
axisymmetric, and the plane problem of filmflow.coupling reduces to ``0 <= r <= L``:

    dh/dt + (1/r) d/dr [ r ( h v_e / 2 - M(h) dp_f/dr ) ] = 0,   M = h^3 / (12 eta),  p_f(L) = 0
    h = r^2 / (2R) + D + w,   w = G q,   q = p_f + Pi(h),   2 pi integral q r dr = F

with G the free half-space's ring influence (elastic.axisymmetric.AxisymmetricHalfSpace: the
Boussinesq convolution in its axisymmetric form, no periodic images) and v_e the radial velocity
of the elastomer surface (Johnson eq 3.41, factor ``1 - 2 nu``). The film is a FiPy
``CylindricalGrid1D`` of ``cells / 2`` rings of the plane grid's ``dx`` (the residual is FiPy's
finite-volume divergence with the plane code's face mobility ``M(h_face)``); the isotherm, the
defect, the Hertz start, the load balance and the step control (filmflow.stepcontrol, through
filmflow.driver) are the plane code's own.

It solves each backward-Euler step by Newton's method on the dense Jacobian of (h, D): the
elastic stiffness ``K = G^{-1}`` couples every ring to every other, so the Jacobian is dense
anyway, and with a few hundred to a few thousand rings an LU factorisation is milliseconds. That
makes the solver both an independent reference for the plane code (another elastic operator,
another nonlinear method, the same equations) and fast enough to map the unknown wetting
energetics at the paper's scale (docs/calibration.md).
"""

import math
import warnings

import fipy
import numpy as np
import scipy.linalg
import scipy.sparse
from threadpoolctl import threadpool_limits

from elastic import reference as ref
from elastic.axisymmetric import AxisymmetricHalfSpace

from .config import ResolutionWarning
from .diagnostics import COLUMNS, contact_radius, dry_threshold
from .equations import mobility, mobility_derivative
from .state import FilmState, StepResult
from .wetting import DisjoiningPressure, defect_field

# Newton keeps every ring's thickness above this fraction of its last value within one update
# (the disjoining pressure is singular at h = 0; a full update that crosses it is meaningless).
THICKNESS_FLOOR = 0.3
# Backtracking halvings of one Newton update before the step is given up.
LINE_SEARCH_HALVINGS = 6


class AxisymmetricGrid:
    """Rings ``0 <= r <= radius`` of width ``dr`` on a FiPy CylindricalGrid1D. ``r`` centres (m),
    ``areas`` ``2 pi r dr`` (m^2); ``integral(a)`` the plane integral of a ring field."""

    symmetry = "axisymmetric"

    def __init__(self, radius, rings):
        self.radius = float(radius)
        self.rings = int(rings)
        self.dr = self.radius / self.rings
        self.mesh = fipy.CylindricalGrid1D(nr=self.rings, dr=self.dr)
        self.r = np.asarray(self.mesh.cellCenters.value[0])
        self.areas = 2 * np.pi * self.r * self.dr
        self.shape = (self.rings,)
        # run.nc's coordinates: the rings along x on the single row y = 0
        self.x, self.y = self.r, np.zeros(1)
        self.open_faces = self.mesh.facesRight

    def integral(self, a):
        """``2 pi integral a r dr`` of a ring field."""
        return float(self.areas @ np.asarray(a))


def _face_matrices(grid):
    """(P, Gr, Dv) as sparse matrices, from the FiPy mesh's own measures: ring values -> face
    values (arithmetic, as FiPy's ``faceValue``; the open face takes its ring's), ring values ->
    face gradients (p = 0 on the open face, half a ring beyond the last centre; the axis face
    carries no flux), face fluxes -> ring divergence ``sum_f +-A_f flux_f / V`` with the
    CylindricalGrid1D's face areas ``A_f = r_f`` and volumes ``V = r dr`` (per radian)."""
    n, dr = grid.rings, grid.dr
    faces = np.asarray(grid.mesh.faceCenters.value[0])
    volumes = np.asarray(grid.mesh.cellVolumes)
    P = np.zeros((n + 1, n))
    Gr = np.zeros((n + 1, n))
    i = np.arange(1, n)
    P[i, i - 1] = P[i, i] = 0.5
    Gr[i, i - 1], Gr[i, i] = -1.0 / dr, 1.0 / dr
    P[n, n - 1] = 1.0
    Gr[n, n - 1] = -2.0 / dr
    P[0, 0] = 1.0  # unused: the axis face has no area
    Dv = np.zeros((n, n + 1))
    Dv[np.arange(n), np.arange(n)] = -faces[:-1] / volumes
    Dv[np.arange(n), np.arange(1, n + 1)] = faces[1:] / volumes
    return tuple(scipy.sparse.csr_array(a) for a in (P, Gr, Dv))


class AxisymmetricFilm:
    """The coupled film and elastomer on rings (see the module docstring); SI parameters as
    filmflow.coupling.CoupledFilm. ``disjoining``: a DisjoiningPressure on the rings or None.
    ``tolerance``: Newton stops when the RMS of ``dh / h`` and of ``R dt / h`` and the load
    error are below it; ``max_iterations`` per step; ``start`` "hertz" or "undeformed" with
    ``initial_gap`` (m), as ``time.start``; ``dry_threshold`` (m) the thickness below which a
    ring counts as dry (filmflow.diagnostics.dry_threshold; 0: never). ``config`` is set by
    :meth:`from_config` (the driver reads ``time`` and ``output`` from it)."""

    def __init__(self, grid, young, poisson, sphere_radius, viscosity, force, disjoining=None,
                 surface_velocity=True, tolerance=1e-6, max_iterations=30, start="hertz", initial_gap=0.3e-6,
                 dry_threshold=0.0):
        self.grid = grid
        self.elastic = AxisymmetricHalfSpace(grid.rings, grid.radius, young, poisson)
        self.contact_modulus = self.elastic.contact_modulus
        self.sphere_radius, self.viscosity, self.force = sphere_radius, viscosity, force
        self.disjoining = disjoining
        self.surface_velocity = surface_velocity and poisson < 0.5
        self.tolerance, self.max_iterations = tolerance, max_iterations
        self.topography = np.zeros(grid.shape)
        self.g0 = grid.r**2 / (2 * sphere_radius)
        self.K = self.elastic.stiffness()
        self.k_apex = self.K.sum(axis=1)  # dq/dD = -K 1
        self.P, self.Gr, self.Dv = _face_matrices(grid)
        # the radial velocity's response to h and to D, per unit dt
        self._radial_h = self.elastic.radial @ self.K
        self._radial_apex = self.elastic.radial @ self.k_apex
        self.config = None
        if start not in ("hertz", "undeformed"):
            raise ValueError(f"start must be 'hertz' or 'undeformed', got {start!r}")
        self._start = (start, float(initial_gap))
        self._dry = float(dry_threshold)
        # FiPy's own div(M(h_face) grad p), p = 0 on the open edge: what the matrices reproduce
        self._p = fipy.CellVariable(mesh=grid.mesh)
        self._p.constrain(0.0, grid.open_faces)
        self._h = fipy.CellVariable(mesh=grid.mesh)
        self._fipy_div = (mobility(self._h.faceValue, viscosity) * self._p.faceGrad).divergence

    @classmethod
    def from_config(cls, config):
        """The model of a Config with ``domain.symmetry = "axisymmetric"``: ``cells / 2`` rings of
        the plane grid's dx over ``0 <= r <= domain.half_width``."""
        if config.domain.symmetry != "axisymmetric":
            raise ValueError(f"AxisymmetricFilm needs domain.symmetry = 'axisymmetric', got "
                             f"{config.domain.symmetry!r}")
        for message in config.warnings():
            warnings.warn(message, ResolutionWarning, stacklevel=2)
        e, d = config.elastomer, config.domain
        grid = AxisymmetricGrid(d.half_width, d.cells // 2)
        disjoining = None
        if config.wetting.enabled:
            w, df = config.wetting, config.defect
            energy = w.spreading_energy
            if df.enabled:
                energy = defect_field(grid.r, np.zeros_like(grid.r), energy, df.spreading_energy(w.surface_tension),
                                      df.radius, df.edge_width)
            n, m = w.exponents
            disjoining = DisjoiningPressure(energy, w.precursor, float(n), float(m))
        model = cls(grid, e.young, e.poisson, e.radius, config.liquid.viscosity, config.load.force, disjoining,
                    tolerance=config.solver.fixed_point_tolerance(config.time),
                    max_iterations=config.solver.max_iterations, start=config.time.start,
                    initial_gap=config.time.initial_gap, dry_threshold=dry_threshold(config))
        model.config = config
        return model

    # ---------------------------------------------------------------- physics
    def disjoining_pressure(self, h):
        """``Pi(h)``, ``Pi'(h)`` (Pa, Pa/m); zero for a fully wetting liquid."""
        if self.disjoining is None:
            return np.zeros_like(h), np.zeros_like(h)
        return self.disjoining.pressure(h), self.disjoining.derivative(h)

    def elastic_response(self, h):
        """(q, w, D) for film thickness h: ``q = K (h - g0 - D)`` with D from the load."""
        a = self.grid.areas
        qa = self.K @ (h - self.g0)
        apex = (a @ qa - self.force) / (a @ self.k_apex)
        q = qa - apex * self.k_apex
        return q, h - self.g0 - apex, float(apex)

    def state(self, time, h, apex):
        """The FilmState of (h, D)."""
        w = h - self.g0 - apex
        q = self.K @ w
        pi, _ = self.disjoining_pressure(h)
        return FilmState(time, h, q - pi, w, q, float(apex))

    def state_from_thickness(self, h, time):
        """The state of a thickness profile, its apex from the load balance."""
        _, _, apex = self.elastic_response(h)
        return self.state(time, h.copy(), apex)

    def hertz_state(self, film_thickness):
        """The Hertz contact under the load over a uniform film ``film_thickness`` (m), as
        filmflow.coupling.CoupledFilm.hertz_state."""
        gap = ref.hertz_gap(self.grid.r, self.force, self.sphere_radius, self.contact_modulus)
        return self.state_from_thickness(film_thickness + np.maximum(gap, 0.0), 0.0)

    def undeformed_state(self, initial_gap):
        """The sphere's apex ``initial_gap`` (m) above the substrate, the load carried by the
        rigid sphere's squeeze pressure of that gap, ``p = F phi / integral phi dA`` with
        ``phi(r) = integral_r^L s / (D + s^2/2R)^3 ds`` (Reynolds for ``h = D + r^2/2R``,
        p(L) = 0), and the elastomer's displacement under it: as the plane code's start."""
        r, dr = self.grid.r, self.grid.dr
        rigid = initial_gap + self.g0
        f = r / rigid**3
        phi = np.cumsum(f[::-1])[::-1] * dr - 0.5 * f * dr  # from each centre to the open edge
        p = self.force * phi / (self.grid.areas @ phi)
        pi, _ = self.disjoining_pressure(rigid)
        q = p + pi
        return self.state(0.0, self.g0 + initial_gap + self.elastic.displacement(q), initial_gap)

    def initial_state(self):
        """The configured start: ``time.start = "hertz"`` or ``"undeformed"``."""
        start, gap = self._start
        return self.hertz_state(gap) if start == "hertz" else self.undeformed_state(gap)

    def _radial_velocity(self, q, q_base, dt):
        return self.elastic.radial_displacement(q - q_base) / dt

    def pressure_divergence(self, h, p):
        """``(1/r) d/dr (r M(h) dp/dr)`` (m/s) on the rings, by the face matrices."""
        return self.Dv @ (mobility(self.P @ h, self.viscosity) * (self.Gr @ p))

    def fipy_pressure_divergence(self, h, p):
        """The same divergence evaluated by FiPy on the CylindricalGrid1D (a check: at 640
        rings one evaluation takes ~36 ms against ~0.1 ms for the matrices)."""
        self._h.setValue(h)
        self._p.setValue(p)
        return np.asarray(self._fipy_div.value)

    def residual(self, h, apex, base, dt):
        """(R, load error, outflow rate): R (m/s) of paper eq 2 on the rings (FiPy's divergence),
        ``(2 pi integral q r dr - F) / F``, and the volume flux (m^3/s) through the open edge."""
        w = h - self.g0 - apex
        q = self.K @ w
        pi, _ = self.disjoining_pressure(h)
        p = q - pi
        r = (h - base.h) / dt - self.pressure_divergence(h, p)
        edge = 2 * np.pi * self.grid.radius
        out = -edge * mobility(h[-1], self.viscosity) * (self.Gr @ p)[-1]  # the open face's flux
        if self.surface_velocity:
            v = self._radial_velocity(q, base.q, dt)
            hv = 0.5 * (self.P @ h) * (self.P @ v)
            r = r + self.Dv @ hv
            out += edge * hv[-1]
        return r, (self.grid.areas @ q - self.force) / self.force, out

    def jacobian(self, h, apex, base, dt):
        """The dense Jacobian of (R, load error) with respect to (h, D)."""
        n = self.grid.rings
        q = self.K @ (h - self.g0 - apex)
        pi, dpi = self.disjoining_pressure(h)
        p = q - pi
        hf = self.P @ h
        Mf, dMf = mobility(hf, self.viscosity), mobility_derivative(hf, self.viscosity)
        grad_p = self.Gr @ p
        flux_op = self.Dv @ scipy.sparse.diags_array(Mf) @ self.Gr  # div(M grad .), tridiagonal
        J = np.zeros((n + 1, n + 1))
        J[:n, :n] = -(flux_op @ self.K)
        J[:n, :n] += (flux_op @ scipy.sparse.diags_array(dpi)).toarray()
        J[:n, :n] -= (self.Dv @ scipy.sparse.diags_array(grad_p * dMf) @ self.P).toarray()
        J[np.arange(n), np.arange(n)] += 1.0 / dt
        J[:n, n] = flux_op @ self.k_apex
        if self.surface_velocity:
            v = self._radial_velocity(q, base.q, dt)
            vf = self.P @ v
            half_div = self.Dv @ scipy.sparse.diags_array(0.5 * hf)
            J[:n, :n] += (self.Dv @ scipy.sparse.diags_array(0.5 * vf) @ self.P).toarray()
            J[:n, :n] += half_div @ (self.P @ self._radial_h) / dt
            J[:n, n] -= half_div @ (self.P @ self._radial_apex) / dt
        a = self.grid.areas
        J[n, :n] = (a @ self.K) / self.force
        J[n, n] = -(a @ self.k_apex) / self.force
        return J

    # ---------------------------------------------------------------- the step
    def _norms(self, h, r, load, dt):
        return max(float(np.sqrt(np.mean((r * dt / h) ** 2))), abs(load))

    def step(self, base, dt, guess=None):
        """One backward-Euler problem of ``dt`` (s) from ``base`` by damped Newton (a
        StepResult; ``iterations`` Newton iterations, ``outflow`` m^3)."""
        # one BLAS thread: the dense LU of 640 rings took 25 ms on one thread and 95 ms on two
        # with the other core busy (measured)
        with threadpool_limits(limits=1, user_api="blas"):
            return self._newton(base, dt, guess)

    def _newton(self, base, dt, guess):
        start = base if guess is None else guess
        h, apex = start.h.copy(), float(start.apex)
        n = self.grid.rings
        r, load, out = self.residual(h, apex, base, dt)
        norm = self._norms(h, r, load, dt)
        history = []
        for it in range(1, self.max_iterations + 1):
            J = self.jacobian(h, apex, base, dt)
            # the film rows in units of dh/h (the load row is already relative): the scaling
            # only conditions the LU, the Newton update is the same
            rs = dt / h
            Js = J * np.concatenate([rs, [1.0]])[:, None]
            try:
                delta = scipy.linalg.solve(Js, -np.concatenate([r * rs, [load]]), check_finite=False)
            except (scipy.linalg.LinAlgError, ValueError) as err:
                return StepResult(self.state(base.time + dt, h, apex), dt, False, it, norm, history=history,
                                  message=f"Newton's linear solve failed: {err}")
            dh, dD = delta[:n], float(delta[n])
            # keep h positive: no ring loses more than 1 - THICKNESS_FLOOR of itself
            shrink = np.min(np.where(dh < 0, (1 - THICKNESS_FLOOR) * h / np.maximum(-dh, 1e-300), np.inf))
            alpha = min(1.0, float(shrink))
            for _ in range(LINE_SEARCH_HALVINGS + 1):
                h_try, apex_try = h + alpha * dh, apex + alpha * dD
                r_try, load_try, out_try = self.residual(h_try, apex_try, base, dt)
                norm_try = self._norms(h_try, r_try, load_try, dt)
                if np.isfinite(norm_try) and (norm_try < norm or norm_try < self.tolerance):
                    break
                alpha *= 0.5
            else:
                return StepResult(self.state(base.time + dt, h, apex), dt, False, it, norm, history=history,
                                  message=f"Newton's line search failed at iteration {it} (residual {norm:.3g})")
            change = float(np.sqrt(np.mean((alpha * dh / h) ** 2)))
            h, apex, r, load, out, norm = h_try, apex_try, r_try, load_try, out_try, norm_try
            history.append(norm)
            if norm < self.tolerance and change < self.tolerance:
                return StepResult(self.state(base.time + dt, h, apex), dt, True, it, norm, outflow=out * dt,
                                  history=history)
        return StepResult(self.state(base.time + dt, h, apex), dt, False, self.max_iterations, norm,
                          history=history, stalled=True,
                          message=f"no convergence in {self.max_iterations} Newton iterations (residual {norm:.3g})")

    # ---------------------------------------------------------------- diagnostics
    def spot_radius(self, h):
        """Radius (m) of the dry spot grown from the axis: the first crossing of h up through
        the dry threshold (the spinodal thickness), 0 when the axis is wet."""
        t, r = self._dry, self.grid.r
        if not (t > 0 and h[0] < t):
            return 0.0
        wet = np.flatnonzero(h >= t)
        if wet.size == 0:
            return float(r[-1])
        k = int(wet[0])
        return float(r[k - 1] + (r[k] - r[k - 1]) * (t - h[k - 1]) / (h[k] - h[k - 1]))

    def diagnostics(self, state, result=None, outflow_total=0.0):
        """The diagnostics row (filmflow.diagnostics.COLUMNS; the spot is round, so
        ``r_cl_axis = r_cl_diagonal``; the contact radius as the plane code's, on the one row
        of rings)."""
        g, h = self.grid, state.h
        r_spot = self.spot_radius(h)
        dry = h < self._dry
        spot = np.zeros_like(dry)
        if r_spot > 0:
            first_wet = np.flatnonzero(~dry)
            spot[: first_wet[0] if first_wet.size else len(dry)] = True
        row = dict(
            time=float(state.time), dt=float(result.dt) if result is not None else 0.0,
            apex_position=float(state.apex), load=g.integral(state.q), h_center=float(h[0]),
            h_min=float(np.min(h)), p_center=float(state.p[0]), contact_radius=contact_radius(g, state.q[:, None]),
            A_dry=g.integral(dry), A_spot=g.integral(spot), r_cl_axis=r_spot, r_cl_diagonal=r_spot,
            fixed_point_iterations=int(result.iterations) if result is not None else 0,
            fixed_point_residual=float(result.residual) if result is not None else 0.0,
            volume=g.integral(h), outflow_total=float(outflow_total))
        assert tuple(row) == COLUMNS
        return row
