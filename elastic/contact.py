"""Normal, frictionless contact of an elastic surface operator with a rigid surface at a
prescribed mean pressure (SI units).

Gap convention (displacement ``w`` and traction ``q`` positive into the body, as in
:mod:`elastic.operators`): ``g = g0 + w - delta``, with ``g0`` (m) the undeformed gap at zero
rigid approach and ``delta`` (m) the rigid approach that makes ``mean(q) = mean_pressure``.

* hard wall: ``g >= 0``, ``q >= 0``, ``q g = 0``;
* penalty (paper eq 5): ``q = C (-g)_+^{3/2}``, ``C`` in Pa m^-3/2.

Both minimise the convex complementary energy
``f(q) = q.G q / 2 + q.g0 + sum (3/5) C^{-2/3} q^{5/3}`` (last term only for the penalty)
over ``q >= 0`` with the mean fixed; ``delta`` is the Lagrange multiplier of the mean. The
solver is Polonsky & Keer's constrained conjugate gradients (Wear 231, 206, 1999) with the
load re-scaled after every step; for the penalty the step length comes from an exact line
search along the search direction instead of the quadratic formula.

Convergence: the KKT residual, ``max |g + (q/C)^{2/3}|`` on the contact set and the largest
penetration ``max(-g)`` outside it, relative to the displacement range ``ptp(w)``, below ``rtol``.
"""

import dataclasses
import math

import numpy as np
import scipy.optimize

from . import validation


@dataclasses.dataclass
class ContactResult:
    """Solution of :func:`solve_contact`.

    ``traction`` q (Pa), ``displacement`` w (m), ``gap`` g = g0 + w - delta (m; inf where the
    surface can never touch), ``offset`` delta (m), ``iterations``, ``converged``, ``residual``
    (the relative KKT residual reached).
    """

    traction: np.ndarray
    displacement: np.ndarray
    gap: np.ndarray
    offset: float
    iterations: int
    converged: bool
    residual: float


def _contact_law(law, stiffness):
    if law not in ("hard", "penalty"):
        raise ValueError(f"contact law must be 'hard' or 'penalty', got {law!r}")
    if law == "hard":
        return None
    return validation.positive("stiffness", stiffness)


def solve_contact(op, gap0, mean_pressure, law="hard", stiffness=1e17, rtol=1e-6, maxiter=2000,
                  initial=None):
    """Traction (Pa) of the operator ``op`` pressed onto a rigid surface at ``mean_pressure`` (Pa).

    ``op`` has ``shape`` and ``displacement(q)`` (any operator of :mod:`elastic.operators`);
    ``gap0`` (m) is the undeformed gap at zero approach, ``np.inf`` where the surfaces never
    touch (e.g. outside a flat punch); ``law`` is ``"hard"`` or ``"penalty"`` with
    ``stiffness`` C (Pa m^-3/2); ``initial`` is an optional starting traction (warm start).
    Returns a :class:`ContactResult`; ``converged`` is False (never silently) when ``rtol``
    is not reached in ``maxiter`` iterations.
    """
    gap0 = np.asarray(gap0, dtype=float)
    if gap0.shape != tuple(op.shape):
        raise ValueError(f"gap0 must have the grid shape {tuple(op.shape)}, got {gap0.shape}")
    if np.isnan(gap0).any() or (gap0 == -np.inf).any():
        raise ValueError("gap0 contains NaN or -inf values")
    p_mean = validation.positive("mean_pressure", mean_pressure)
    c_f = _contact_law(law, stiffness)
    rtol = validation.positive("rtol", rtol)
    if int(maxiter) != maxiter or maxiter < 1:
        raise ValueError(f"maxiter must be an integer >= 1, got {maxiter!r}")
    admissible = np.isfinite(gap0)
    if not admissible.any():
        raise ValueError("gap0 is infinite everywhere: no point can carry the load")
    h0 = np.where(admissible, gap0, 0.0)

    def overlap(q):
        # penalty overlap (q / C)^(2/3): the extra compliance of the contact law
        return np.cbrt(q / c_f) ** 2

    if initial is None:
        q = np.where(admissible, 1.0, 0.0)
    else:
        q = np.where(admissible, np.clip(validation.field("initial", initial, op.shape), 0, None), 0.0)
        if q.sum() <= 0:
            q = np.where(admissible, 1.0, 0.0)
    q *= p_mean / q.mean()

    t = np.zeros_like(q)
    norm_old, restart = 1.0, True
    converged, residual, it = False, math.inf, 0
    for it in range(1, maxiter + 1):
        w = op.displacement(q)
        grad = h0 + w if c_f is None else h0 + w + overlap(q)
        c = q > 0
        n_c = np.count_nonzero(c)
        delta = _dot(c, grad) / n_c
        g = grad - delta
        g_c = np.where(c, g, 0.0)
        scale = max(float(np.ptp(w)), np.finfo(float).tiny)
        outside = admissible & ~c
        penetration = max(-float(np.where(outside, g, 0.0).min()), 0.0)
        residual = max(float(np.abs(g_c).max()), penetration) / scale
        if residual <= rtol:
            converged = True
            break
        norm = _dot(g_c, g_c)
        t = g_c if restart else g_c + (norm / norm_old) * t
        norm_old = norm
        r = op.displacement(t)
        # t vanishes outside c; the mean of r over c is the rigid-offset part of the step
        curvature = _dot(r, t) - _dot(c, r) / n_c * float(t.sum())
        slope = _dot(g_c, t)
        if curvature <= 0 or slope <= 0:
            # not a descent direction (round-off near convergence): restart along -g
            t = g_c
            r = op.displacement(t)
            curvature, slope = _dot(r, t) - _dot(c, r) / n_c * float(t.sum()), norm
        tau = slope / curvature
        if c_f is not None:
            r_c = r[c] - _dot(c, r) / n_c
            tau = _penalty_step(q[c], t[c], g[c], r_c, overlap, tau)
        q = q - tau * t
        q[q < 0] = 0.0
        # penetrating points outside the contact set join it (the Polonsky-Keer correction)
        joining = outside & (g < 0)
        restart = bool(joining.any())
        if restart:
            q[joining] = -tau * g[joining]
        q *= p_mean / q.mean()
    w = op.displacement(q)
    grad = h0 + w if c_f is None else h0 + w + overlap(q)
    c = q > 0
    delta = float(grad[c].mean())
    gap = np.where(admissible, h0 + w - delta, np.inf)
    return ContactResult(q, w, gap, delta, it, converged, float(residual))


def _dot(a, b):
    # einsum, not np.dot: BLAS threads stall on a busy 2-core machine (measured 5 ms vs 0.03 ms)
    return float(np.einsum("ij,ij->", a, b)) if a.ndim == 2 else float(np.einsum("i,i->", a, b))


def _penalty_step(q, t, g, r, overlap, tau_max):
    """Exact step along ``-t`` for the penalty energy: root of the directional derivative
    ``psi(tau) = sum t (g - tau r + overlap(q - tau t) - overlap(q))``, decreasing in tau,
    with ``psi(0) > 0`` and ``psi(tau_max) <= 0`` (the quadratic step overshoots)."""
    s0 = overlap(q)

    def psi(tau):
        return float(np.einsum("i,i->", t, g - tau * r + overlap(np.clip(q - tau * t, 0, None)) - s0))

    if psi(tau_max) >= 0:
        return tau_max
    return scipy.optimize.brentq(psi, 0.0, tau_max, xtol=1e-12 * tau_max, rtol=1e-6)
