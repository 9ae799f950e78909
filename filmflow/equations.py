"""The discrete equations of one backward-Euler step of the coupled film-elastomer system:
the residual, the elastic response and the flux's derivative (docs/model.md sections 2-4;
the local approximation of the Jacobian that preconditions the schemes is filmflow.increments).
The schemes that solve them (filmflow.fixedpoint, the sequential production scheme, and filmflow.monolithic,
the Newton reference) are written over this one class, as PETSc's SNES separates the
residual from the solver.

Film (paper eq 2, substrate at rest), on the cells of a FilmGrid::

    R = (h - h_n)/dt - div(M(h) grad p_f) + div(h v_e / 2),   M = h^3 / (12 eta),   p_f = 0 on the open boundary

Elastomer (quasi-static): the elastomer surface is ``w = h - g0 - D`` with
``g0 = r^2/(2R) - z_topo`` and D the apex height; the traction on it is ``q = K w`` (K the
stiffness of the elastic operator) and ``p_f = q - Pi(h)``; the load fixes D,
``integral q dA = F``. Two equivalent parametrisations of the same state:

- thickness form: given h, q = K(h - g0 - D) needs a traction solve (conjugate gradients on
  the compliance G for the free half-space);
- traction form: given q (with the load) and D, ``h = g0 + D + G q`` is one convolution.

The schemes iterate in the traction form: the residual is then exact to round-off (no
traction solve inside it), which removes the residual noise floor of the thickness form.
"""

import numpy as np
import fipy

import elastic


def mobility(h, viscosity):
    """Film mobility ``M = h^3 / (12 eta)`` (m^3 / (Pa s))."""
    return h**3 / (12.0 * viscosity)


def mobility_derivative(h, viscosity):
    """``dM/dh = 3 h^2 / (12 eta)`` (m^2 / (Pa s))."""
    return 3.0 * h**2 / (12.0 * viscosity)


class FilmEquations:
    """Residual and elastic response of the coupled step.

    Parameters (SI): ``grid`` a FilmGrid; ``young`` E (Pa), ``poisson`` nu, ``sphere_radius``
    R (m), ``viscosity`` eta (Pa s), ``force`` F (N), ``topography`` z_topo on the grid (m) or
    None (flat); ``operator`` "free" (isolated half-space) or "periodic"; ``rigid`` (no
    elastomer deformation: h = D + g0); ``surface_velocity`` keep the tangential elastomer
    velocity term (it carries the factor 1 - 2 nu); ``disjoining`` a
    filmflow.wetting.DisjoiningPressure or None (fully wetting).
    """

    def __init__(self, grid, young, poisson, sphere_radius, viscosity, force, topography=None,
                 operator="free", rigid=False, surface_velocity=True, disjoining=None):
        self.grid = grid
        self.young, self.poisson = young, poisson
        self.contact_modulus = elastic.contact_modulus(young, poisson)
        self.sphere_radius = sphere_radius
        self.viscosity = viscosity
        self.force = force
        self.rigid = rigid
        self.disjoining = disjoining
        self.topography = np.zeros(grid.shape) if topography is None else np.asarray(topography, float)
        self.g0 = (grid.X**2 + grid.Y**2) / (2 * sphere_radius) - self.topography
        self.operator_name = operator
        self.surface_velocity = False
        self.mirrored = False
        if not rigid:
            self._build_operator(operator)
            self.surface_velocity = surface_velocity and poisson < 0.5
        self._build_fipy()

    # ---------------------------------------------------------------- elastic operator
    def _build_operator(self, operator):
        g = self.grid
        if operator not in ("free", "periodic"):
            raise ValueError(f"elastomer.operator must be 'free' or 'periodic', got {operator!r}")
        self.mirrored = operator == "free" and g.symmetry == "quarter"
        if self.mirrored:
            # the even extension's free convolution by DCTs on the quarter itself
            self.operator = elastic.MirroredFreeHalfSpace(g.shape, (g.half_width, g.half_width),
                                                          self.young, self.poisson)
        elif operator == "free":
            self.operator = elastic.FreeHalfSpace(g.full_shape, g.full_lengths, self.young, self.poisson)
        else:
            self.operator = elastic.PeriodicHalfSpace(g.full_shape, g.full_lengths, self.young, self.poisson)
        if operator == "free":
            self.unit_traction = self._from_op(self.operator.traction(self._to_op(np.ones(g.shape)), rtol=1e-13))
            self.unit_load = g.integral(self.unit_traction)
        else:
            self.unit_traction = None
            self.mean_traction = self.force / (g.full_lengths[0] * g.full_lengths[1])

    def _to_op(self, a):
        """A quarter (or full) cell field -> the operator's grid."""
        return a if self.mirrored else self.grid.unfold(a)

    def _from_op(self, a):
        return a if self.mirrored else self.grid.fold(a)

    def compliance(self, q):
        """Surface displacement ``G q`` (m) under the traction q (Pa): one convolution.

        Free half-space: the absolute displacement of an isolated body. Periodic: zero mean."""
        return self._from_op(self.operator.displacement(self._to_op(q)))

    def traction(self, u, rtol=1e-13, x0=None):
        """The traction ``K u`` (Pa) of the surface displacement ``u`` (m): free, by conjugate
        gradients on the compliance to ``rtol`` (warm start ``x0``, Pa); periodic, with zero
        mean."""
        if self.operator_name == "free":
            return self._from_op(self.operator.traction(self._to_op(u), rtol=rtol,
                                                        x0=None if x0 is None else self._to_op(x0)))
        return self.grid.fold(self.operator.traction(self.grid.unfold(u), mean=0.0))

    def elastic_response(self, h, rtol=1e-13, x0=None):
        """Traction q (Pa), displacement w (m) and apex height D (m) for film thickness h
        (thickness form): ``w = h - g0 - D``, ``q = K w``, ``integral q dA = F``.

        Free: ``q = K(h - g0) - D K(1)`` by conjugate gradients to ``rtol`` (warm start x0);
        periodic: the mean traction is F / area and D is the mean of ``h - g0``.
        """
        g = self.grid
        u = h - self.g0
        if self.operator_name == "free":
            qa = self.traction(u, rtol, x0)
            apex = (g.integral(qa) - self.force) / self.unit_load
            q = qa - apex * self.unit_traction
        else:
            apex = float(g.unfold(u).mean())
            q = g.fold(self.operator.traction(g.unfold(u), mean=self.mean_traction))
        return q, h - self.g0 - apex, float(apex)

    def thickness(self, q, apex):
        """Film thickness h and displacement w for traction q and apex D (traction form):
        ``w = G q``, ``h = g0 + D + w``."""
        w = self.compliance(q)
        if self.operator_name == "periodic":
            w = w - float(self.grid.unfold(w).mean())
        return self.g0 + apex + w, w

    def traction_increment(self, dh, rtol, x0=None):
        """The traction and apex increments (dq, dD) that change h by dh at constant load:
        ``dq = K(dh - dD)``, ``integral dq dA = 0``. Free: conjugate gradients to ``rtol``."""
        g = self.grid
        if self.operator_name == "free":
            dqa = self.traction(dh, rtol, x0)
            dD = g.integral(dqa) / self.unit_load
            return dqa - dD * self.unit_traction, float(dD)
        return self.traction(dh), float(g.unfold(dh).mean())

    def support_unit_traction(self, support, rtol):
        """The unit traction u (Pa/m) of the cells ``support``: zero off the support, it moves
        the surface by one unit on it, ``(G u)|_S = 1`` (free half-space); the rest of the
        surface follows, ``G u``. Conjugate gradients on the restricted compliance to ``rtol``."""
        return self.support_traction(support, np.ones(support.shape), rtol, "support unit traction")

    def support_traction(self, support, w, rtol, what="support traction"):
        """The traction t (Pa), zero off the cells ``support``, that displaces the surface by
        ``w`` (m) on them: ``(G t)|_S = w|_S`` (free half-space; a flat punch for uniform w).
        Conjugate gradients on the restricted compliance ``G_SS`` (symmetric positive
        definite) to ``rtol``; raises RuntimeError if they miss it."""
        import scipy.sparse.linalg as spla

        shape, op = support.shape, self.operator
        n, mask = support.size, support.astype(float)
        precondition = getattr(op, "precondition", None)
        A = spla.LinearOperator((n, n), dtype=float, matvec=lambda v: (
            mask * self.compliance(mask * v.reshape(shape))).ravel())
        M = None
        if precondition is not None:
            M = spla.LinearOperator((n, n), dtype=float,
                                    matvec=lambda v: (mask * precondition(mask * v.reshape(shape))).ravel())
        x, info = spla.cg(A, (mask * w).ravel(), rtol=rtol, atol=0.0, maxiter=500, M=M)
        if info != 0:
            raise RuntimeError(f"{what}: conjugate gradients did not reach rtol = {rtol:g}")
        return mask * x.reshape(shape)

    def carrying_the_load(self, q, apex):
        """(q, D) moved to carry the load exactly, the film unchanged: the free half-space
        trades ``delta`` of apex height for ``-delta`` times the unit traction (``G u = 1``),
        ``delta = (integral q dA - F) / integral u dA``; the periodic one adds the uniform
        traction that makes up the difference (it moves no surface). The schemes keep the load
        of their starting iterate, and a predictor extrapolating the last states amplifies
        their round-off polynomially (measured 1e-14 -> 9e-9 of F over a 70-step run)."""
        g = self.grid
        if self.operator_name == "free":
            delta = (g.integral(q) - self.force) / self.unit_load
            return q - delta * self.unit_traction, float(apex + delta)
        return q + self.mean_traction - float(g.unfold(q).mean()), float(apex)

    def load_error(self, q):
        """``(integral q dA - F) / F``: zero when the elastomer carries the load."""
        return (self.grid.integral(q) - self.force) / self.force

    def tangential_displacement(self, q):
        """In-plane elastomer surface displacement (ux, uy) (m) under the traction q."""
        return tuple(self._from_op(u) for u in self.operator.tangential_displacement(self._to_op(q)))

    # ---------------------------------------------------------------- liquid
    def disjoining_pressure(self, h):
        """``Pi(h)`` and ``Pi'(h)`` (Pa, Pa/m); zero for a fully wetting liquid."""
        if self.disjoining is None:
            return 0.0, 0.0
        return self.disjoining.pressure(h), self.disjoining.derivative(h)

    def _build_fipy(self):
        mesh = self.grid.mesh
        self._p = fipy.CellVariable(mesh=mesh, name="p_f")
        self._p.constrain(0.0, self.grid.open_faces)
        self._h = fipy.CellVariable(mesh=mesh, name="h")
        self.face_mobility = mobility(self._h.faceValue, self.viscosity)
        self._pressure_flux_div = (self.face_mobility * self._p.faceGrad).divergence
        self._advection = None  # advection_divergence's variables, built at its first call

    def set_thickness(self, h):
        """Set the film thickness the FiPy mobility M(h) is evaluated at."""
        self._h.setValue(self.grid.to_fipy(h))

    def pressure_divergence(self, h, p):
        """``div(M(h) grad p)`` (m/s) on the cells, p = 0 on the open boundary (FiPy fluxes)."""
        self.set_thickness(h)
        self._p.setValue(self.grid.to_fipy(p))
        return self.grid.from_fipy(self._pressure_flux_div.value)

    def advection_divergence(self, h, u, u_old, dt):
        """``div(h v_e / 2)`` with ``v_e = (u - u_old)/dt`` (zero normal velocity on mirror planes)."""
        grid = self.grid
        if self._advection is None:
            # built once: FiPy's variables and the expression's tree cost more than their values
            v = fipy.CellVariable(mesh=grid.mesh, rank=1, value=0.0)
            vf = fipy.FaceVariable(mesh=grid.mesh, rank=1, value=0.0)
            self._advection = (v, v.faceValue, vf, (vf * self._h.faceValue / 2).divergence)
        v, v_faces, vf, div = self._advection
        v.setValue(np.stack([grid.to_fipy((a - b) / dt) for a, b in zip(u, u_old)]))
        faces = v_faces.value.copy()
        if grid.mirror_faces is not None:
            faces[0, grid.faces_left] = 0.0
            faces[1, grid.faces_bottom] = 0.0
        vf.setValue(faces)
        self.set_thickness(h)
        return grid.from_fipy(np.array(div.value))

    def residual(self, h, p, q, h_old, u_old, dt):
        """Paper eq 2 at the iterate: the cell residual R (m/s) and the net flux divergence
        ``div(M grad p_f) - div(h v_e/2)`` (m/s, minus the outflow per area)."""
        div_p = self.pressure_divergence(h, p)
        r = (h - h_old) / dt - div_p
        adv = 0.0
        if self.surface_velocity:
            adv = self.advection_divergence(h, self.tangential_displacement(q), u_old, dt)
            r = r + adv
        return r, div_p - adv

    # ---------------------------------------------------------------- linearisation
    def mobility_velocity(self):
        """The FiPy face velocity ``u = -M'(h) grad p_f`` at the thickness and pressure set
        (set_thickness, set_pressure): the flux's derivative in h, ``d(-M grad p_f)/dh = u``."""
        return -mobility_derivative(self._h.faceValue, self.viscosity) * self._p.faceGrad

    def set_pressure(self, p):
        """Set the film pressure p_f (Pa) that mobility_velocity is taken at."""
        self._p.setValue(self.grid.to_fipy(p))

    # ---------------------------------------------------------------- states
    def state(self, time, h, q, w, apex):
        """A FilmState from the iterate (p_f = q - Pi(h))."""
        from .state import FilmState

        pi, _ = self.disjoining_pressure(h)
        return FilmState(time, h, q - pi, w, q, float(apex))
