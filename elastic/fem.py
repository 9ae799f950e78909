"""3D finite-element check of the unit-cell contact problem (scikit-fem).

The body is the 1/8 unit cell of a square pillar array (docs/model.md section 6): the prism over the
triangle ``0 <= y <= x <= d/2`` (beta = (0, 0), alpha = (d/2, 0), pillar centre (d/2, d/2)),
``-H <= z <= 0``, linear elastic (E, nu), bonded (u = 0) at ``z = -H``. Its three vertical faces
``y = 0``, ``x = d/2`` and ``y = x`` are mirror planes (zero normal displacement, zero shear
traction), so the 1/8 cell is exactly the periodic layer of :class:`elastic.BondedLayer`.

Nearly incompressible solids lock with displacement elements, so the default is the mixed
(Taylor-Hood P2-P1) displacement-pressure form with ``p = lambda div u``:

    int 2 mu eps(u) : eps(v) + p div v dV = int t . v dA        for all v,
    int (div u) r - p r / lambda dV = 0                          for all r,

which stays well posed as nu -> 1/2. ``formulation="displacement"`` (pure P2) is kept to
measure locking.

Sign conventions follow the spectral operators: the normal displacement ``w = -u_z`` of the top
surface is positive into the body, a normal traction q > 0 pushes into the body. SI units.
"""

import math
import time

import numpy as np
import scipy.sparse
import scipy.sparse.linalg
import scipy.spatial

from .constants import PILLAR_RADIUS, POISSON, YOUNG
from .operators import BondedLayer


# ---------------------------------------------------------------------------------------------
# mesh


def _graded(r0, r1, size):
    """Points from r0 to r1 (both included) whose local spacing follows ``size(r)``.

    Equidistributes ``int dr / size(r)`` (so spacing ~ size where size varies slowly)."""
    if r1 <= r0:
        return np.array([r0])
    r = np.linspace(r0, r1, 4001)
    density = 1.0 / size(r)
    t = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(r))])
    n = max(1, int(math.ceil(t[-1] - 1e-9)))
    out = np.interp(np.linspace(0.0, t[-1], n + 1), t, r)
    out[0], out[-1] = r0, r1
    return out


def _cell_triangulation(half, radius, size):
    """Triangulation of the 1/8 cell ``0 <= y <= x <= half`` graded towards the punch edge.

    Points lie on arcs centred on the pillar centre P = (half, half) (one arc is the punch edge
    ``|r - P| = radius``, so the disc is meshed exactly by straight-edged triangles to within
    its chords), on the edge ``y = 0`` and at the corners; scipy's Delaunay joins them (the cell
    is convex). ``size(rho)`` is the target spacing at distance rho from P.
    """
    tiny = 1e-9 * half
    radii = np.concatenate([
        _graded(0.0, radius, size)[:-1],
        _graded(radius, half, size)[:-1],
        _graded(half, half * math.sqrt(2.0), size),
    ])
    pts = []
    for rho in radii:
        if rho < tiny:
            pts.append((half, half))
            continue
        # the angle theta from the direction P -> alpha (-y) towards P -> beta; the arc leaves
        # the cell through y = 0 once rho > half
        t0 = math.acos(min(1.0, half / rho)) if rho > half else 0.0
        t1 = math.pi / 4
        n = max(1, int(math.ceil(rho * (t1 - t0) / size(rho) - 1e-9)))
        theta = np.linspace(t0, t1, n + 1)
        x = half - rho * np.sin(theta)
        y = half - rho * np.cos(theta)
        for xi, yi in zip(x, y):
            h = size(rho)
            # arc points crowding the edge y = 0 are replaced by points on the edge itself
            if yi > 0.5 * h or yi < tiny and abs(rho - half) < tiny:
                pts.append((xi, max(yi, 0.0)))
    # the edge y = 0, from alpha (x = half) to beta (x = 0), spaced by the local size
    def edge_size(s):
        return size(np.hypot(s, half))
    s = _graded(0.0, half, edge_size)
    pts.extend((half - si, 0.0) for si in s)
    pts = np.array(pts)
    # merge duplicates (corners appear on two families)
    key = np.round(pts / (1e-7 * half)).astype(np.int64)
    _, keep = np.unique(key, axis=0, return_index=True)
    pts = pts[np.sort(keep)]
    tri = scipy.spatial.Delaunay(pts).simplices
    a = pts[tri]
    area = 0.5 * ((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
                  - (a[:, 2, 0] - a[:, 0, 0]) * (a[:, 1, 1] - a[:, 0, 1]))
    tri = tri[np.abs(area) > 1e-12 * half**2]
    return pts, tri


def cell_mesh(period=17e-6, radius=PILLAR_RADIUS, thickness=17e-6, mesh_size=None, edge_size=None,
              grading=None, depth_growth=4.0):
    """Tetrahedral mesh of the 1/8 unit cell prism, graded towards the punch edge.

    The target element size (m) at distance ``s`` from the punch edge circle (in the plane and
    in depth) is ``min(mesh_size, edge_size + grading * s)``; below the surface the layers may
    grow to ``depth_growth * mesh_size`` (the field there is the smooth decay of the cell's
    Fourier modes plus the uniform-strain mode, linear in z). Defaults: ``mesh_size = d/8``,
    ``edge_size = mesh_size/8``, ``grading = mesh_size/radius``, so halving ``mesh_size``
    halves the whole size function.

    Triangles of the cell are extruded into prisms, each split into 3 tetrahedra by the global
    vertex order (conforming across prisms). alpha, beta and the pillar centre are vertices of
    the top surface ``z = 0``. Returns a ``skfem.MeshTet``.
    """
    import skfem

    half = period / 2
    if not 0 < radius < half:
        raise ValueError("need 0 < radius < period/2")
    h = period / 8 if mesh_size is None else float(mesh_size)
    he = h / 8 if edge_size is None else float(edge_size)
    g = h / radius if grading is None else float(grading)

    def size(rho):
        return np.minimum(h, he + g * np.abs(rho - radius))

    p2, tri = _cell_triangulation(half, radius, size)
    z = -_graded(0.0, thickness, lambda s: np.minimum(depth_growth * h, he + g * s))
    nv, nz = len(p2), len(z)
    p = np.ascontiguousarray(np.vstack([np.tile(p2[:, 0], nz), np.tile(p2[:, 1], nz), np.repeat(z, nv)]))
    tri = np.sort(tri, axis=1)
    a, b, c = tri.T
    tets = []
    for k in range(nz - 1):
        lo, hi = k * nv, (k + 1) * nv
        tets.append(np.stack([a + lo, b + lo, c + lo, c + hi], axis=1))
        tets.append(np.stack([a + lo, b + lo, b + hi, c + hi], axis=1))
        tets.append(np.stack([a + lo, a + hi, b + hi, c + hi], axis=1))
    t = np.ascontiguousarray(np.concatenate(tets).T)
    return skfem.MeshTet(p, t)


# ---------------------------------------------------------------------------------------------
# finite-element layer


class CellLayer:
    """The assembled 1/8-cell layer: stiffness, symmetry constraints, top-surface loads.

    ``formulation``: ``"mixed"`` (Taylor-Hood P2-P1, locking free) or ``"displacement"``
    (P2 only: at nu = 0.499 it is ~3% too stiff at d/8, see the tests). ``solver``:
    ``"direct"`` (SuperLU), ``"iterative"`` (MINRES, or CG for ``"displacement"``, with
    smoothed-aggregation AMG to ``rtol``) or ``"auto"`` (direct below 15000 unknowns).

    Constraints: u = 0 at z = -H; mirror planes u_y = 0 on y = 0, u_x = 0 on x = d/2 and
    u_x = u_y on y = x (one tangential unknown per diagonal-face dof, eliminated through
    u = T a + g). Build once per mesh and material, then call :meth:`solve`.
    """

    def __init__(self, mesh, period, young, poisson, formulation="mixed", solver="auto",
                 rtol=1e-10, maxiter=2000):
        import skfem
        from skfem.helpers import ddot, div, sym_grad, trace

        self.mesh, self.period = mesh, float(period)
        self.young, self.poisson = float(young), float(poisson)
        self.formulation = formulation
        self.solver, self.rtol, self.maxiter = solver, rtol, maxiter
        lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
        mu = young / (2 * (1 + poisson))
        self._lam, self._mu = lam, mu
        self.ubasis = ub = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()))

        @skfem.BilinearForm
        def shear(u, v, w):
            return 2 * mu * ddot(sym_grad(u), sym_grad(v))

        A = skfem.asm(shear, ub)
        if formulation == "mixed":
            pb = ub.with_element(skfem.ElementTetP1())

            @skfem.BilinearForm
            def coupling(u, r, w):
                return div(u) * r

            @skfem.BilinearForm
            def mass(p, r, w):
                return p * r

            B = skfem.asm(coupling, ub, pb)
            C = skfem.asm(mass, pb)
            self._mass_diag = np.asarray(C.sum(axis=1)).ravel()
            K = scipy.sparse.bmat([[A, B.T], [B, -C / lam]], format="csr")
            self.npressure = pb.N
        elif formulation == "displacement":
            @skfem.BilinearForm
            def dilatation(u, v, w):
                return lam * trace(sym_grad(u)) * trace(sym_grad(v))

            K = (A + skfem.asm(dilatation, ub)).tocsr()
            self.npressure = 0
        else:
            raise ValueError(f"unknown formulation {formulation!r}")
        self.K = K
        self.N = K.shape[0]
        self.dofs = self.N

        x = ub.doflocs
        half = self.period / 2
        tol = 1e-8 * self.period
        comp = ub.split_indices()
        self.component = np.empty(ub.N, dtype=int)
        for k in range(3):
            self.component[comp[k]] = k
        self.doflocs = x
        on_y0 = np.abs(x[1]) < tol
        on_xh = np.abs(x[0] - half) < tol
        on_diag = np.abs(x[0] - x[1]) < tol
        bottom = np.abs(x[2] + (mesh.p[2].max() - mesh.p[2].min())) < tol
        self.top = np.abs(x[2]) < tol
        cx, cy, cz = (self.component == k for k in range(3))
        fixed = bottom.copy()
        fixed |= on_y0 & cy                       # mirror y = 0: u_y = 0
        fixed |= on_xh & cx                       # mirror x = d/2: u_x = 0
        # mirror y = x: u_x = u_y; where it meets another mirror plane both vanish
        fixed |= on_diag & (on_y0 | on_xh) & (cx | cy)
        self._fixed = fixed
        # a diagonal-face node keeps one in-plane unknown a, u_x = u_y = a / sqrt 2
        diag_free = on_diag & ~fixed & (cx | cy)
        self._diag_x = np.flatnonzero(diag_free & cx)
        # match each u_x dof with the u_y dof at the same location
        ydofs = np.flatnonzero(diag_free & cy)
        kx = np.lexsort(x[:, self._diag_x][::-1])
        ky = np.lexsort(x[:, ydofs][::-1])
        self._diag_x = self._diag_x[kx]
        self._diag_y = ydofs[ky]
        assert np.allclose(x[:, self._diag_x], x[:, self._diag_y], atol=tol)

    def top_traction_load(self, traction):
        """Load vector of a normal traction ``traction(x, y)`` (Pa, pushing into the body) on the
        top surface z = 0: ``f = -int q v_z dA``."""
        import skfem

        top = self.mesh.facets_satisfying(lambda x: np.abs(x[2]) < 1e-8 * self.period)
        fb = skfem.FacetBasis(self.mesh, self.ubasis.elem, facets=top)

        @skfem.LinearForm
        def load(v, w):
            return -traction(w.x[0], w.x[1]) * v[2]

        f = np.zeros(self.N)
        f[:self.ubasis.N] = skfem.asm(load, fb)
        return f

    def solve(self, load=None, prescribed_w=None):
        """Solve the layer: ``load`` a load vector (from :meth:`top_traction_load`) and/or
        ``prescribed_w`` a pair (mask of top-surface dofs, w) imposing ``u_z = -w`` there.

        Returns the full solution vector (displacement dofs first, then pressure)."""
        N = self.N
        nu_dofs = self.ubasis.N
        g = np.zeros(N)
        fixed = np.zeros(N, dtype=bool)
        fixed[:nu_dofs] = self._fixed
        if prescribed_w is not None:
            mask, w = prescribed_w
            m = np.zeros(N, dtype=bool)
            m[:nu_dofs] = mask & (self.component == 2) & self.top
            g[m] = -w
            fixed |= m
        # u = T a + g: free dofs map to themselves, except the diagonal-face pairs
        free = ~fixed
        free[self._diag_y] = False
        cols = np.cumsum(free) - 1
        rows = np.flatnonzero(free)
        data = np.ones(rows.size)
        s = 1 / math.sqrt(2)
        data[np.isin(rows, self._diag_x)] = s
        extra_rows = self._diag_y
        extra_cols = cols[self._diag_x]
        T = scipy.sparse.csr_matrix(
            (np.concatenate([data, np.full(extra_rows.size, s)]),
             (np.concatenate([rows, extra_rows]), np.concatenate([cols[rows], extra_cols]))),
            shape=(N, int(free.sum())))
        f = np.zeros(N) if load is None else np.asarray(load, dtype=float)
        Kr = (T.T @ self.K @ T).tocsr()
        rhs = T.T @ (f - self.K @ g)
        # symmetric diagonal scaling: displacement and pressure unknowns differ by ~1e12 in SI
        # units; unscaled, SuperLU returns a small residual but a wrong displacement, and
        # MINRES's stopping tests fail. After it both diagonal blocks are O(1).
        nu_ = Kr.shape[0] - self.npressure
        d = Kr.diagonal().copy()
        if self.npressure:
            d[nu_:] = (1.0 / self._mu + 1.0 / self._lam) * self._mass_diag
        sc = 1.0 / np.sqrt(np.abs(d))
        Sc = scipy.sparse.diags(sc)
        Ks = (Sc @ Kr @ Sc).tocsr()
        solver = self.solver
        if solver == "auto":
            solver = "direct" if Kr.shape[0] < 15000 else "iterative"
        if solver == "direct":
            y = scipy.sparse.linalg.spsolve(Ks.tocsc(), sc * rhs)
            self.last_iterations = 0
        else:
            y = self._iterative(Ks, sc * rhs, T, sc, nu_)
        a = sc * y
        self.last_residual = float(np.linalg.norm(Kr @ a - rhs) / np.linalg.norm(rhs))
        return T @ a + g

    def _iterative(self, Ks, rhs, T, sc, nu_):
        """MINRES with the block-diagonal preconditioner diag(AMG(A), S) of the (scaled)
        saddle-point system; S = (1/mu + 1/lambda) diag(M_p) approximates the pressure Schur
        complement ``C / lambda + B A^-1 B^T`` uniformly in lambda. Pure displacement: CG with
        AMG. pyamg smoothed aggregation, rigid-body modes as near-null space."""
        import pyamg

        n = Ks.shape[0]
        A = Ks[:nu_, :nu_].tocsr()
        modes = self._rigid_modes(T)[:nu_] / sc[:nu_, None]
        ml = pyamg.smoothed_aggregation_solver(A, B=modes, max_coarse=500)
        self.last_amg = ml
        amg = ml.aspreconditioner(cycle="V")

        def prec(v):
            out = v.copy()          # the scaled pressure block of S is the identity
            out[:nu_] = amg @ v[:nu_]
            return out

        M = scipy.sparse.linalg.LinearOperator((n, n), matvec=prec, dtype=float)
        count = [0]

        def callback(_):
            count[0] += 1

        method = scipy.sparse.linalg.minres if self.npressure else scipy.sparse.linalg.cg
        y, info = method(Ks, rhs, M=M, rtol=self.rtol, maxiter=self.maxiter, callback=callback)
        self.last_iterations = count[0]
        if info != 0:
            raise RuntimeError(f"CellLayer: iterative solver did not converge ({count[0]} its)")
        return y

    def _rigid_modes(self, T):
        """Near-null space for AMG: the 3 translations and 3 rotations, mapped to the reduced
        unknowns (least squares through T; exact for the dofs T leaves alone)."""
        ub = self.ubasis
        x = ub.doflocs
        B = np.zeros((self.N, 6))
        for k in range(3):
            B[:ub.N, k] = self.component == k
        c = self.component
        X, Y, Z = x
        # rotations about z, x, y: (-y, x, 0), (0, -z, y), (z, 0, -x)
        B[:ub.N, 3] = np.where(c == 0, -Y, np.where(c == 1, X, 0.0))
        B[:ub.N, 4] = np.where(c == 1, -Z, np.where(c == 2, Y, 0.0))
        B[:ub.N, 5] = np.where(c == 0, Z, np.where(c == 2, -X, 0.0))
        Tu = T.tocsc()
        colnorm = np.asarray(Tu.multiply(Tu).sum(axis=0)).ravel()
        return (Tu.T @ B) / colnorm[:, None]

    def top_w(self, u, points):
        """Normal displacement ``w = -u_z`` (m) at top-surface vertices nearest to ``points``
        (sequence of (x, y))."""
        p = self.mesh.p
        out = []
        for x, y in points:
            i = np.argmin((p[0] - x) ** 2 + (p[1] - y) ** 2 + p[2] ** 2)
            out.append(-u[self.ubasis.nodal_dofs[2, i]])
        return np.array(out)

    def reaction_z(self, u, mask):
        """Total z force (N) that the constraint on the top dofs ``mask`` exerts on the body."""
        r = self.K @ u
        m = np.zeros(self.N, dtype=bool)
        m[:self.ubasis.N] = mask & (self.component == 2) & self.top
        return float(r[m].sum())


# ---------------------------------------------------------------------------------------------
# case 1: rigid flat punch on the pillar top


def _punch_summary(delta, w_alpha, w_beta):
    return {"delta": float(delta), "protrusion_alpha": float(delta - w_alpha),
            "protrusion_beta": float(delta - w_beta)}


def fem_flat_punch_cell(period=17e-6, radius=PILLAR_RADIUS, thickness=17e-6, young=YOUNG,
                        poisson=POISSON, pressure=1e5, mesh_size=None, edge_size=None,
                        grading=None, formulation="mixed", solver="auto"):
    """Case 1 on the 3D 1/8 cell: frictionless rigid flat punch of ``radius`` (m) on the pillar
    top, mean normal traction ``pressure`` (Pa) over the cell, the rest of the top free.

    Solved once for ``w = 1`` on the disc (u_z = -1, shear free), then scaled by linearity so
    that the punch force over the 1/8-cell area ``d^2/8`` equals ``pressure``. Returns a dict:
    ``delta`` (m, the punch indentation), ``protrusion_alpha = delta - w(alpha)`` and
    ``protrusion_beta = delta - w(beta)`` (m), ``force`` (N, per full cell), ``mesh_size``,
    ``dofs``, ``vertices``, ``iterations``, ``wall_time`` (s).
    """
    start = time.perf_counter()
    mesh = cell_mesh(period, radius, thickness, mesh_size=mesh_size, edge_size=edge_size,
                     grading=grading)
    layer = CellLayer(mesh, period, young, poisson, formulation=formulation, solver=solver)
    half = period / 2
    x = layer.doflocs
    disc = np.hypot(x[0] - half, x[1] - half) <= radius * (1 + 1e-9)
    u = layer.solve(prescribed_w=(disc, 1.0))
    # the body pushes back on the punch: reaction on the body is along -z
    force8 = -layer.reaction_z(u, disc)
    scale = pressure * period**2 / 8 / force8
    w_beta, w_alpha = scale * layer.top_w(u, [(0.0, 0.0), (half, 0.0)])
    out = _punch_summary(scale, w_alpha, w_beta)
    out.update(force=float(pressure * period**2),
               mesh_size=float(period / 8 if mesh_size is None else mesh_size),
               dofs=int(layer.N), vertices=int(mesh.p.shape[1]),
               iterations=int(layer.last_iterations),
               wall_time=time.perf_counter() - start)
    return out


def spectral_flat_punch_cell(period=17e-6, radius=PILLAR_RADIUS, thickness=17e-6, young=YOUNG,
                             poisson=POISSON, pressure=1e5, cells=512, rtol=1e-10):
    """The same case-1 punch on the full periodic cell, spectral: :class:`BondedLayer` on an
    ``cells`` x ``cells`` grid of sample points ``x_i = i d / n`` (beta at index (0, 0), alpha at
    (n/2, 0), the pillar centre at (n/2, n/2)).

    Solves ``(G q)_i = 1`` for the traction q supported on the disc samples
    ``|r_i - P| < radius`` (conjugate gradients on the compliance restricted to the disc, SPD),
    then scales to ``mean(q) = pressure``. Independent of :mod:`elastic.contact`; a reference
    for this module's tests. Returns the dict of :func:`fem_flat_punch_cell`'s three lengths
    plus ``cells`` and ``iterations``.
    """
    n = int(cells)
    if n % 2:
        raise ValueError("cells must be even (alpha and the pillar centre are grid points)")
    if poisson >= 0.5:
        raise ValueError("the k = 0 mode of an incompressible layer carries no displacement: "
                         "use poisson < 1/2")
    op = BondedLayer((n, n), (period, period), young, poisson, thickness=thickness)
    xs = np.arange(n) * period / n
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    disc = np.hypot(X - period / 2, Y - period / 2) < radius
    m = int(disc.sum())
    buf = np.zeros((n, n))

    def matvec(v):
        buf[disc] = v
        return op.displacement(buf)[disc]

    A = scipy.sparse.linalg.LinearOperator((m, m), matvec=matvec, dtype=float)
    count = [0]

    def callback(_):
        count[0] += 1

    q, info = scipy.sparse.linalg.cg(A, np.ones(m), rtol=rtol, atol=0.0, maxiter=5000,
                                     callback=callback)
    if info != 0:
        raise RuntimeError("spectral_flat_punch_cell: conjugate gradients did not converge")
    buf[:] = 0.0
    buf[disc] = q
    scale = pressure / buf.mean()
    w = op.displacement(buf * scale)
    out = _punch_summary(scale, w[n // 2, 0], w[0, 0])
    out.update(cells=n, iterations=count[0])
    return out


def fem_check(period=17e-6, thickness=None, pressure=1e5, radius=PILLAR_RADIUS, young=YOUNG,
              poisson=POISSON, mesh_size=None, cells=1024, formulation="mixed", solver="auto"):
    """Case 1 (tall pillars, flat punch) of the unit cell: 3D finite elements against the
    spectral bonded layer of the same ``thickness`` H (m, default H = d_p).

    The spectral side is :func:`elastic.solve_unitcell` (``height=inf``, ``contact="hard"``,
    ``thickness=H``, ``cells``; :func:`spectral_flat_punch_cell` is an independent check of it
    in the tests). ``mesh_size`` (m, default d/12) is the coarse FEM
    element size (see :func:`cell_mesh`).

    Returns a dict: ``spectral`` and ``fem`` (each ``delta``, ``protrusion_alpha``,
    ``protrusion_beta`` in m), ``rel_error`` (fem/spectral - 1 for each), ``spectral_solver``,
    ``cells``, ``mesh_size``, ``dofs``, ``wall_time`` (s, FEM), ``spectral_wall_time`` (s).
    """
    from .unitcell import solve_unitcell  # here: unitcell imports nothing of fem, fem stays optional

    keys = ("delta", "protrusion_alpha", "protrusion_beta")
    thickness = period if thickness is None else float(thickness)
    h = period / 12 if mesh_size is None else float(mesh_size)
    start = time.perf_counter()
    res = solve_unitcell(period=period, radius=radius, height=math.inf, young=young, poisson=poisson,
                         pressure=pressure, contact="hard", thickness=thickness, cells=cells)
    spectral = {k: float(getattr(res, k)) for k in keys}
    spectral_time = time.perf_counter() - start
    f = fem_flat_punch_cell(period, radius, thickness, young, poisson, pressure, mesh_size=h,
                            formulation=formulation, solver=solver)
    return {
        "spectral": spectral,
        "fem": {k: f[k] for k in keys},
        "rel_error": {k: f[k] / spectral[k] - 1.0 for k in keys},
        "spectral_solver": "elastic.solve_unitcell",
        "cells": int(cells),
        "thickness": float(thickness),
        "mesh_size": h,
        "dofs": f["dofs"],
        "wall_time": f["wall_time"],
        "spectral_wall_time": spectral_time,
    }
