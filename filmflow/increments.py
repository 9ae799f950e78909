"""The film-form increment: the local, FiPy-assembled approximation of one step's Jacobian
and its AMG-preconditioned solve. Numerics only (filmflow.equations holds the equations); the
fixed point (filmflow.fixedpoint) solves with it for its defect correction, the Newton
reference (filmflow.monolithic) applies its V-cycle as a preconditioner.

The film form replaces the elastic stiffness of a thickness mode of wavenumber k, ``E*|k|/2``,
by the local ``s(k) = a + b k^2 = (E*/4)(k0 + k^2/k0)``: exact at ``k0``, stiffer elsewhere by
``(k0/k + k/k0)/2``, so that no elastic mode is under-corrected, and local, so that FiPy can
assemble it and pyamg precondition it. Pi' enters as ``c = max(a - Pi', C_FLOOR a)``.
"""

import fipy
import numpy as np

from .amg import AssembledSolver

# Smallest local stiffness of the increment operator, as a fraction of a = E* k0 / 4.
C_FLOOR = 0.1

# Where the film form alone (no distributive increment) is made exact: k0 = pi / (FILM_FORM_CELLS dx),
# near the grid scale, as the elastic term's rate grows as k^3 and the grid's shortest waves
# are the stiffest it must correct (the counts against other values: docs/numerics.md section 6).
FILM_FORM_CELLS = 2.0

# GMRES iterations of one film-form solve before it is a failure (LinearSolveError).
MAX_GMRES = 200


def stiffness(contact_modulus, k0):
    """(a, b) of the local stiffness ``s(k) = a + b k^2 = (E*/4)(k0 + k^2/k0) >= E*|k|/2``,
    equal at the wavenumber ``k0`` (1/m): Pa/m and Pa m."""
    return contact_modulus * k0 / 4, contact_modulus / (4 * k0)


def crossover_wavenumber(mobility, dt, contact_modulus):
    """The wavenumber ``k_c = (2 / (dt M E*))^(1/3)`` (1/m) at which a film of mobility ``M``
    (filmflow.equations.mobility) relaxes elastically within the step, ``dt M E* k_c^3 / 2 = 1``:
    shorter waves are set by the elastic term, longer ones by the film's own rate ``dh/dt``."""
    return (2.0 / (dt * mobility * contact_modulus)) ** (1.0 / 3.0)


def local_stiffness(dpi, a, shape):
    """The coefficient ``c = max(a - Pi'(h), C_FLOOR a)`` (Pa/m) of the increment operator on a
    cell field of ``shape`` (``a`` from :func:`stiffness`).

    ``a - Pi'`` follows the film's own stiffness where Pi is repulsive (pillar tops, dry
    spots). Where the attractive Pi' exceeds a the film is unstable at the grid scale and
    ``a - Pi'`` would make the increment operator indefinite, which GMRES cannot solve. The
    floor keeps it positive; the fixed point carries the rest, and the step size control
    shortens steps whose growth it cannot follow.
    """
    return np.maximum(a - np.broadcast_to(dpi, shape), C_FLOOR * a)


def increment_equation(equations, dh, c, rhs, inv_dt, b):
    """The FiPy increment operator of ``equations`` (a FilmEquations), a local approximation
    of the step's Jacobian::

        dh/dt + div(dh u) - div(M c grad dh) + div(M grad(b lap dh)) = -rhs,   u = -M'(h) grad p_f

    with ``c - b lap`` (``s(k) = a + b k^2 >= E*|k|/2``) in place of the elastic stiffness
    minus Pi' (c from local_stiffness, b from stiffness), and the mobility's own derivative
    as a convection (upwind) by ``u``: in a thin contact it dominates the long waves (``3 |grad p_f| / h``
    against E* k^2 / 2: ~300x at k = 1/a for a 0.1 um film under 145 kPa), and leaving it
    out made longer steps diverge. M and u are taken at the thickness and pressure set by
    ``equations.set_thickness`` and ``set_pressure``. dh, c, rhs: CellVariables; inv_dt a Variable."""
    M = equations.face_mobility
    return (fipy.ImplicitSourceTerm(coeff=inv_dt, var=dh)
            == fipy.DiffusionTerm(coeff=M * c.faceValue, var=dh)
            - fipy.DiffusionTerm(coeff=(M, b), var=dh)
            - fipy.UpwindConvectionTerm(coeff=equations.mobility_velocity(), var=dh)
            - rhs)


class FilmIncrement:
    """The film form ``P dh = -r`` of a FilmEquations ``equations``, dh = 0 on the open boundary.

    :meth:`assemble` builds P at an iterate (FiPy's matrix and a pyamg hierarchy with energy-
    smoothed prolongation: on this fourth-order operator the default Jacobi-smoothed one's
    GMRES count grows with the grid, benchmarks/bench_amg.py); :meth:`solve` runs GMRES to
    ``linear_tolerance``; :meth:`precondition` applies one V-cycle (a fixed linear operator).
    ``linear`` is the AssembledSolver (its counters: iterations, assemblies)."""

    def __init__(self, equations, linear_tolerance=1e-1, maxiter=MAX_GMRES):
        self.equations = equations
        mesh = equations.grid.mesh
        self.volumes = np.asarray(mesh.cellVolumes)
        # the right-hand side -V r is set directly in the solve
        self._dh = fipy.CellVariable(mesh=mesh, name="dh")
        self._dh.constrain(0.0, equations.grid.open_faces)
        self._c = fipy.CellVariable(mesh=mesh, value=1.0)
        self._inv_dt = fipy.Variable(1.0)
        zero = fipy.CellVariable(mesh=mesh, value=0.0)
        self._b = 0.0  # the local stiffness's b of the assembled operator (set by assemble)
        self.linear = AssembledSolver(lambda: increment_equation(equations, self._dh, self._c, zero, self._inv_dt,
                                                                 self._b),
                                      self._dh, rtol=linear_tolerance, maxiter=maxiter, smooth="energy")

    def assemble(self, h, dpi, dt, p, k0):
        """Assemble P at thickness h, Pi'(h) ``dpi``, step ``dt`` and film pressure p, its local
        stiffness exact at ``k0`` (1/m). Leaves ``equations`` set to h and p."""
        e, g = self.equations, self.equations.grid
        e.set_thickness(h)
        e.set_pressure(p)
        a, self._b = stiffness(e.contact_modulus, k0)
        self._c.setValue(g.to_fipy(local_stiffness(dpi, a, g.shape)))
        self._inv_dt.setValue(1.0 / dt)
        self.linear.assemble()

    def solve(self, r):
        """The increment dh (cell array), ``P dh = -r``, at the last assembled P; raises
        filmflow.amg.LinearSolveError if GMRES misses its tolerance."""
        g = self.equations.grid
        return g.from_fipy(self.linear.solve(-self.volumes * g.to_fipy(r)))

    def precondition(self, rhs):
        """One V-cycle of the AMG hierarchy on ``rhs`` (cell array): ``~ P^-1 rhs``, a fixed
        linear operator, as the preconditioner of a non-flexible GMRES must be."""
        g = self.equations.grid
        return g.from_fipy(self.linear.preconditioner @ (self.volumes * g.to_fipy(rhs)))
