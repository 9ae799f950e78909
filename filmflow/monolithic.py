"""Monolithic reference solver: Newton-Krylov on the whole backward-Euler step.

The discrete equations are those of :class:`filmflow.coupling.CoupledFilm` (same grid, FiPy
flux discretisation, elastic operator, Pi and surface-velocity term). Unknowns: the film
thickness h on every cell (m) and the apex height D (m). Free half-space::

    R(h, D) = (h - h_n)/dt - div(M(h) grad p_f) + div(h v_e / 2) = 0     (every cell, m/s)
    L(h, D) = (integral q dA - F) / F = 0                                  (load, 1)

with ``q = K(h - g0) - D K(1)``, ``p_f = q - Pi(h)``, ``M = h^3/(12 eta)`` on the faces,
``v_e = (u(q) - u_n)/dt``. For the periodic operator K(1) = 0 and the mean traction is
``F / area`` by construction; D is the mean of ``h - g0`` and its row is
``L = (D - mean(h - g0)) / l`` (l the RMS film thickness).

Free operator: Newton iterates on the traction form's unknowns (q, D), the film
``h = g0 + D + G q`` by one convolution, so that the residual is a smooth function of the
unknowns to round-off; the Newton direction is solved for (dh, dD) and taken as
``dq = K dh - dD K(1)`` (a traction solve on the increment only). Through a traction solve of
h itself, the solve's error times the thick outer film's mobility was a residual floor.

Newton step: solve ``J (dh, dD) = -(R, L)`` by GMRES (scipy) with the exact Jacobian-vector
product ::

    J_h dh = dh/dt - div(M'(h) dh grad p_f) - div(M grad dp) + div(dh v_e/2) + div(h u(dq) / (2 dt))
    dq = K dh - dD K(1),    dp = dq - Pi'(h) dh,    J_L = integral(dq) / F

(K applied matrix-free by FFT; the free traction by conjugate gradients), right-
preconditioned by the block factorisation of ``[[A, j], [l^T, d]]``: A the FiPy local-
stiffness film operator, ``dh/dt - div(M c grad dh) + div(M grad(b lap dh))`` with
``c = increments.local_stiffness(Pi', a)`` (filmflow.increments.FilmIncrement, the fixed
point's film form, applied as one AMG V-cycle);
``j = dR/dD``, ``l^T v = integral(K(1) v) / F`` (K symmetric), ``d = dL/dD`` and the scalar
Schur complement ``d - l^T A^-1 j``. Forcing
terms: Eisenstat-Walker (choice 2); a backtracking line search on the residual norm that
keeps h > 0. Converged when ``RMS(R dt / h) < tolerance`` and ``|L| < tolerance``: ``R dt / h``
weighs an error of h of wavenumber k by ``1 + dt M E* k^3 / 2 >= 1``, so the test bounds the
RMS relative error of h by the tolerance, the norm the fixed point's change measures (with no
floor in the residual it is attainable to ~1e-12).

The rigid sphere (no elastomer, h = D + g0) is one scalar equation
``D - D_n - dt F / Phi(D) = 0``; it is solved by Newton with ``Phi'(D)`` from a forward
difference (CoupledFilm uses the secant method on the same equation).
"""

import time as _time

import fipy
import numpy as np
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from .equations import mobility_derivative
from .increments import FILM_FORM_CELLS, FilmIncrement
from .state import FilmState, StepResult


class MonolithicFilm:
    """Newton-Krylov reference for a :class:`~filmflow.coupling.CoupledFilm` ``model``.

    ``tolerance`` (default: the model's) on ``RMS(R dt/h)`` and on the relative load error;
    ``max_iterations`` Newton iterations; ``krylov_max`` GMRES iterations per Newton step;
    ``forcing`` None for Eisenstat-Walker, else a fixed relative GMRES tolerance;
    ``jvp_rtol`` relative tolerance of the traction solves inside the Jacobian product.
    ``step(state, dt)`` returns a :class:`~filmflow.state.StepResult`; per-step statistics
    (Newton history, GMRES iterations, preconditioner Krylov iterations) are in ``last_stats``.
    """

    def __init__(self, model, tolerance=None, max_iterations=20, krylov_max=200, forcing=None,
                 jvp_rtol=1e-11, line_search_steps=10, traction_rtol=1e-13):
        self.model = model
        self.tolerance = model.tolerance if tolerance is None else float(tolerance)
        self.max_iterations = int(max_iterations)
        self.krylov_max = int(krylov_max)
        self.forcing = forcing
        self.jvp_rtol = jvp_rtol
        self.traction_rtol = traction_rtol
        self.line_search_steps = line_search_steps
        self.last_stats = {}
        self._q_guess = None
        g = model.grid
        if not model.rigid:
            # d/dh of the face mobility, on the same faces and face interpolation as CoupledFilm
            mesh = g.mesh
            self._hv = fipy.CellVariable(mesh=mesh)
            self._dhv = fipy.CellVariable(mesh=mesh)
            self._pv = fipy.CellVariable(mesh=mesh)
            self._pv.constrain(0.0, g.open_faces)
            dmob = mobility_derivative(self._hv.faceValue, model.viscosity) * self._dhv.faceValue
            self._dmob_div = (dmob * self._pv.faceGrad).divergence
            self.equations = model.equations
            # the fixed point's film form, at the wavenumber it takes alone (increments.FILM_FORM_CELLS)
            self._film = FilmIncrement(model.equations)
            self._film_k0 = np.pi / (FILM_FORM_CELLS * g.dx)
            if model.operator_name == "free":
                self._k1 = model.equations.unit_traction

    # the attributes filmflow.driver.run and the diagnostics read
    @property
    def grid(self):
        return self.model.grid

    @property
    def topography(self):
        return self.model.topography

    @property
    def config(self):
        return self.model.config

    def initial_state(self):
        return self.model.initial_state()

    # ---------------------------------------------------------------- discrete equations
    def _fields(self, h, apex):
        """Periodic operator: q, p_f, w, Pi'(h) for the unknowns (h, D) (q by FFT, exact)."""
        m, e = self.model, self.equations
        q = e.traction(h - m.g0, None) + e.mean_traction
        pi, dpi = e.disjoining_pressure(h)
        return q, q - pi, h - m.g0 - apex, dpi

    def _load_row(self, h, apex, q):
        m, g = self.model, self.model.grid
        if m.operator_name == "free":
            return (g.integral(q) - m.force) / m.force
        return (apex - float(g.unfold(h - m.g0).mean())) / self._length

    def _evaluate(self, h, apex, ctx):
        """The residual at the unknowns (h, D); free: at the film the traction of h makes (its
        conjugate-gradient solve, then :meth:`_evaluate_traction`)."""
        if self.model.operator_name == "free":
            qa = self.equations.traction(h - self.model.g0, self.traction_rtol, self._q_guess)
            self._q_guess = qa
            return self._evaluate_traction(qa - apex * self._k1, apex, ctx)
        q, p, w, dpi = self._fields(h, apex)
        return self._pack(h, h, apex, q, p, w, dpi, ctx)

    def _evaluate_traction(self, q, apex, ctx):
        """Free operator: the residual at the traction form's unknowns (q, D), the film
        ``h = g0 + D + G q`` by one convolution. A smooth function of (q, D) to round-off; of h
        through a traction solve it is not (the solve's error, ~4e-13 of max|q| at rtol 1e-13,
        times the mobility of the thick outer film, was a floor of RMS(R dt/h) ~ 1e-8 at
        dt = 3e-4 s on the 128^2 squeeze, growing with dt, that stopped Newton's line search)."""
        w = self.equations.compliance(q)
        hc = self.model.g0 + apex + w
        pi, dpi = self.equations.disjoining_pressure(hc)
        return self._pack(hc, hc, apex, q, q - pi, w, dpi, ctx)

    def _pack(self, h, hc, apex, q, p, w, dpi, ctx):
        if not np.all(hc > 0):
            nan = float("nan")
            return {"h": h, "hc": hc, "apex": apex, "q": q, "p": p, "w": w, "dpi": dpi, "r": None,
                    "net_div": None, "load": nan, "residual": nan, "norm": nan}
        r, net_div = self.equations.residual(hc, p, q, ctx["h_old"], ctx["u_old"], ctx["dt"])
        load = self._load_row(h, apex, q)
        res = float(np.sqrt(np.mean((r * ctx["dt"] / hc) ** 2)))
        return {"h": h, "hc": hc, "apex": apex, "q": q, "p": p, "w": w, "dpi": dpi, "r": r, "net_div": net_div,
                "load": load, "residual": res, "norm": float(np.hypot(res, load))}

    def _jvp(self, it, ctx, dh, dD):
        """Exact ``J (dh, dD)``: (cell rows in m/s, load row)."""
        m, g, e = self.model, self.model.grid, self.equations
        h, p, dt = it["hc"], it["p"], ctx["dt"]
        if m.operator_name == "free":
            dq = e.traction(dh, self.jvp_rtol) - dD * self._k1
            dL = g.integral(dq) / m.force
        else:
            dq = e.traction(dh, None)
            dL = (dD - float(g.unfold(dh).mean())) / self._length
        dp = dq - it["dpi"] * dh
        self._hv.setValue(g.to_fipy(h))
        self._dhv.setValue(g.to_fipy(dh))
        self._pv.setValue(g.to_fipy(p))
        dmob = g.from_fipy(self._dmob_div.value)
        dr = dh / dt - dmob - e.pressure_divergence(h, dp)
        if m.surface_velocity:
            u = e.tangential_displacement(it["q"])
            du = e.tangential_displacement(dq)
            zero = tuple(np.zeros_like(a) for a in du)
            dr = dr + e.advection_divergence(dh, u, ctx["u_old"], dt) + e.advection_divergence(h, du, zero, dt)
        ctx["jvps"] += 1
        return dr, dL

    def _local_solve(self, it, ctx, rhs):
        """``~A^-1 rhs`` with the film-form increment operator at the iterate."""
        # assembled once per Newton iteration (the iterate's mobility and Pi'), reused by
        # every preconditioner application of that iteration
        if ctx.get("assembled_for") is not it:
            self._film.assemble(it["h"], it["dpi"], ctx["dt"], it["p"], self._film_k0)
            ctx["assembled_for"] = it
        # one V-cycle, not an inner GMRES: the outer GMRES is not flexible, so its
        # preconditioner must be a fixed linear operator
        x = self._film.precondition(rhs)
        ctx["precon_iterations"] += 1
        ctx["precon_solves"] += 1
        return x

    def _newton_direction(self, it, ctx, eta):
        m, g = self.model, self.model.grid
        h, dt = it["h"], ctx["dt"]
        n = h.size
        row = dt / h / np.sqrt(n)  # scaled cell rows: ||(R row, L)||^2 = RMS(R dt/h)^2 + L^2
        b, d = self._jvp(it, ctx, np.zeros_like(h), 1.0)
        z2 = self._local_solve(it, ctx, b)
        if m.operator_name == "free":
            lt = lambda v: g.integral(self._k1 * v) / m.force
        else:
            lt = lambda v: -float(g.unfold(v).mean()) / self._length
        schur = d - lt(z2)

        def precondition(w):
            z1 = self._local_solve(it, ctx, w[:n].reshape(h.shape) / row)
            y = (w[n] - lt(z1)) / schur
            return z1 - z2 * y, y

        def matvec(w):
            x, y = precondition(w)
            dr, dL = self._jvp(it, ctx, x, y)
            return np.concatenate([(dr * row).ravel(), [dL]])

        op = spla.LinearOperator((n + 1, n + 1), matvec=matvec, dtype=float)
        rhs = -np.concatenate([(it["r"] * row).ravel(), [it["load"]]])
        count = [0]

        def callback(_):
            count[0] += 1

        w, info = spla.gmres(op, rhs, rtol=eta, atol=0.0, restart=min(self.krylov_max, 100),
                             maxiter=max(1, self.krylov_max // 100), callback=callback,
                             callback_type="pr_norm")
        ctx["krylov"] += count[0]
        dh, dD = precondition(w)
        return dh, float(dD), info

    # ---------------------------------------------------------------- the step
    def step(self, state, dt, guess=None):
        """Advance ``state`` by one backward-Euler step of ``dt`` (s), solved by Newton from
        ``guess`` (a FilmState) if given, else from ``state`` (a BDF2 step's base state is a
        combination of two states and need not be a film: filmflow.compare starts Newton from
        the last accepted state, so that the reference does not depend on the predictor)."""
        with threadpool_limits(limits=1, user_api="blas"):
            if self.model.rigid:
                return self._rigid_step(state, dt, state if guess is None else guess)
            return self._newton_step(state, dt, state if guess is None else guess)

    def _newton_step(self, state, dt, start):
        m, g = self.model, self.model.grid
        t0 = _time.perf_counter()
        ctx = {"h_old": state.h, "dt": dt, "jvps": 0, "krylov": 0, "precon_iterations": 0, "precon_solves": 0,
                   "u_old": m.tangential_displacement(state.q) if m.surface_velocity else None}
        self._length = float(np.sqrt(np.mean(start.h**2)))
        self._q_guess = None
        # free operator: Newton iterates on the traction form's (q, D), from the traction of
        # the start's film (the only traction solve of the state itself)
        free = m.operator_name == "free"
        it = self._evaluate(start.h.copy(), float(start.apex), ctx)
        history, loads, etas, steps = [it["residual"]], [it["load"]], [], []
        previous_norm, eta = None, 1e-2

        def stats(converged, message=""):
            self.last_stats = {"history": history, "load_history": loads, "forcing": etas, "line_search": steps,
                                   "krylov": ctx["krylov"], "jvps": ctx["jvps"], "precon_solves": ctx["precon_solves"],
                                   "precon_iterations": ctx["precon_iterations"], "converged": converged,
                                   "message": message, "wall": _time.perf_counter() - t0}

        def fail(message, last):
            stats(False, message)
            new = FilmState(state.time + dt, last["h"], last["p"], last["w"], last["q"], last["apex"])
            return StepResult(new, dt, False, len(history) - 1, last["residual"], history=history,
                              message=message)

        for k in range(self.max_iterations + 1):
            if not np.isfinite(it["norm"]):
                return fail("non-finite residual", it)
            if it["residual"] < self.tolerance and abs(it["load"]) < self.tolerance:
                stats(True)
                new = FilmState(state.time + dt, it["hc"], it["p"], it["w"], it["q"], it["apex"])
                outflow = -dt * g.integral(it["net_div"])
                return StepResult(new, dt, True, k, it["residual"], outflow=outflow, history=history)
            if k == self.max_iterations:
                break
            if self.forcing is not None:
                eta = self.forcing
            elif previous_norm is not None:
                # Eisenstat-Walker choice 2 with its safeguard; no oversolving below the tolerance
                ew = 0.9 * (it["norm"] / previous_norm) ** 2
                if 0.9 * eta**2 > 0.1:
                    ew = max(ew, 0.9 * eta**2)
                eta = min(0.1, ew)
            eta = max(eta, 0.1 * self.tolerance / it["norm"], 1e-12)
            etas.append(eta)
            try:
                dh, dD, info = self._newton_direction(it, ctx, eta)
            except RuntimeError as err:  # a traction CG that did not converge
                return fail(f"linear solve failed: {err}", it)
            # line search: h stays positive (at most 90% of the way to h = 0), then Armijo
            shrinking = dh < 0
            lam = min(1.0, 0.9 * float(np.min(it["h"][shrinking] / -dh[shrinking]))) if shrinking.any() else 1.0
            if free:
                # the traction form's step: dq = K dh - dD K(1), a solve on the increment (its
                # error falls with the increment; q itself is never re-solved)
                try:
                    dq = self.equations.traction(dh, self.jvp_rtol) - dD * self._k1
                except RuntimeError as err:
                    return fail(f"linear solve failed: {err}", it)
            for _ in range(self.line_search_steps):
                if free:
                    trial = self._evaluate_traction(it["q"] + lam * dq, it["apex"] + lam * dD, ctx)
                else:
                    trial = self._evaluate(it["h"] + lam * dh, it["apex"] + lam * dD, ctx)
                if np.isfinite(trial["norm"]) and trial["norm"] <= (1 - 1e-4 * lam) * it["norm"]:
                    break
                lam *= 0.5
            else:
                history.append(trial["residual"])
                loads.append(trial["load"])
                return fail(f"line search failed at Newton iteration {k + 1} (GMRES info {info}, "
                            f"forcing {eta:.1e}; residual {it['residual']:.2e}, tolerance "
                            f"{self.tolerance:.1e})", it)
            steps.append(lam)
            previous_norm = it["norm"]
            it = trial
            history.append(it["residual"])
            loads.append(it["load"])
        return fail(f"Newton did not converge in {self.max_iterations} iterations (residual "
                    f"{it['residual']:.2e}, load {it['load']:.1e}, tolerance {self.tolerance:.1e})", it)

    # ---------------------------------------------------------------- rigid sphere
    def _rigid_step(self, state, dt, start):
        """Newton on ``f(D) = D - D_n - dt F / Phi(D)`` from ``start.apex``, ``Phi'`` by a
        forward difference."""
        m = self.model
        d_old, d = state.apex, start.apex
        history = []
        t0 = _time.perf_counter()
        for k in range(self.max_iterations + 1):
            Phi, phi = m.scheme.flow(d)
            f = d - d_old - dt * m.force / Phi
            history.append(abs(f) / abs(d_old))
            if history[-1] < self.tolerance:
                rate = m.force / Phi
                new = m.scheme.state(d, rate, state.time + dt, phi)
                outflow = -(m.grid.integral(new.h) - m.grid.integral(state.h))
                self.last_stats = {"history": history, "krylov": 0, "wall": _time.perf_counter() - t0, "converged": True}
                return StepResult(new, dt, True, k, history[-1], outflow=outflow, history=history)
            if k == self.max_iterations:
                break
            eps = 1e-7 * abs(d)
            Phi_e, _ = m.scheme.flow(d + eps)
            dfdd = 1.0 + dt * m.force * (Phi_e - Phi) / (eps * Phi**2)
            d = d - f / dfdd
            if not d > m.scheme.ceiling:
                self.last_stats = {"history": history, "krylov": 0, "wall": _time.perf_counter() - t0, "converged": False}
                return StepResult(state, dt, False, k + 1, np.inf, history=history,
                                  message="the sphere reached the substrate (apex below its highest point)")
        self.last_stats = {"history": history, "krylov": 0, "wall": _time.perf_counter() - t0, "converged": False}
        return StepResult(state, dt, False, self.max_iterations, history[-1], history=history,
                          message=f"rigid-sphere Newton did not converge in {self.max_iterations} iterations")


def build_monolithic(config, **options):
    """A :class:`MonolithicFilm` around ``filmflow.coupling.CoupledFilm.from_config(config)``."""
    from .coupling import CoupledFilm

    return MonolithicFilm(CoupledFilm.from_config(config), **options)


__all__ = ["MonolithicFilm", "build_monolithic"]
