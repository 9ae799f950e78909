"""Steady contact mechanics of one periodic unit cell of a rigid pillar array pressed into
the elastomer at an average pressure p_av (paper Figs 3, 9, 10; docs/model.md section 6). SI units.

Grid: ``n x n`` cells over one period d_p, samples ``x_i = i d_p / n``; pillars at
(+-d_p/2, +-d_p/2), so beta (cell centre) is index (0, 0), alpha = (d_p/2, 0) is (n/2, 0) and
the pillar axis is (n/2, n/2). ``w`` (m) is positive into the elastomer, ``q`` (Pa) compressive.

* Case 1, ``height = inf``: flat rigid punches of radius r_p (sharp edge), ``w = delta`` on the
  tops, zero traction elsewhere (linear: the punch pressure is positive everywhere).
* Case 2, finite h_p: the smoothed pillars of :func:`elastic.topography.periodic_cell`; the
  elastomer surface sits at ``z_s = h_p - delta_r + w`` above the base plane and the gap
  ``g = z_s - z_topo`` obeys a hard wall or the penalty ``q = C_f (-g)_+^{3/2}`` (paper eq 5).

With ``PeriodicHalfSpace`` (no ``thickness``) w has zero mean: ``delta`` is measured from the
mean surface level (an incompressible layer on a rigid support far below, the paper's H >> d_p);
with ``thickness`` the ``BondedLayer`` gives the absolute level (uniaxial strain included).
"""

import dataclasses
import math

import numpy as np
import scipy.optimize

from . import constants, validation
from .contact import solve_contact
from .operators import BondedLayer, PeriodicHalfSpace
from .topography import check_pillars, periodic_cell

#: The paper's parameters (r_p, h_p, s_p in m; E in Pa; C_f in Pa m^-3/2; elastic.constants).
PAPER = {"radius": constants.PILLAR_RADIUS, "height": constants.PILLAR_HEIGHT, "edge_width": constants.PILLAR_EDGE,
         "young": constants.YOUNG, "poisson": constants.POISSON, "stiffness": constants.CONTACT_STIFFNESS}

#: Minimum number of grid cells across the resolved length (s_p, or r_p for sharp pillars).
MIN_CELLS_ACROSS = 4
#: Cells across s_p (smoothed finite pillars) and across r_p (tall or sharp pillars, whose edge
#: singularity converges slowly) aimed at by the default grid. Measured at d_p = 17 um: 8 across
#: s_p (64^2) gives F1, F2, the protrusions and s_cl within 0.3% of 256^2; 16 across r_p gives
#: the case-1 protrusion within 0.5% of the grid twice as fine (d_p = 100 um).
DEFAULT_CELLS_ACROSS = {"edge": 8, "radius": 16}
#: Elastomer points with z_topo below this fraction of h_p count as base-plane contact.
BASE_LEVEL = 0.01

SUMMARY_KEYS = ("delta", "protrusion_alpha", "protrusion_beta", "force_per_pillar",
                "base_contact_fraction", "contact_at_alpha", "contact_at_beta", "s_cl_axis",
                "s_cl_diagonal", "iterations", "converged")


@dataclasses.dataclass
class UnitCellResult:
    """One unit-cell solve. Scalars (SI): ``delta`` (w at the pillar axis), ``protrusion_alpha``
    and ``protrusion_beta`` (delta - w there: the paper's delta + dz), ``force_per_pillar``
    p_av d_p^2, ``base_contact_fraction``, ``contact_at_alpha``/``beta``, ``s_cl_axis`` and
    ``s_cl_diagonal`` (extent of the base contact from beta), ``iterations``, ``converged``,
    ``residual``; fields on the grid: ``traction``, ``displacement``, ``gap``, ``topography``."""

    delta: float
    protrusion_alpha: float
    protrusion_beta: float
    force_per_pillar: float
    base_contact_fraction: float
    contact_at_alpha: bool
    contact_at_beta: bool
    s_cl_axis: float
    s_cl_diagonal: float
    iterations: int
    converged: bool
    residual: float
    cells: int
    period: float
    traction: np.ndarray = dataclasses.field(repr=False)
    displacement: np.ndarray = dataclasses.field(repr=False)
    gap: np.ndarray = dataclasses.field(repr=False)
    topography: np.ndarray = dataclasses.field(repr=False)
    base_contact: np.ndarray = dataclasses.field(repr=False)
    contact_indicator: np.ndarray = dataclasses.field(repr=False)

    def summary(self):
        """The scalar results as a JSON-ready dict (the ``elastic unitcell`` keys, plus
        ``residual`` and ``cells``)."""
        out = {k: getattr(self, k) for k in SUMMARY_KEYS}
        out.update(residual=self.residual, cells=self.cells)
        return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in out.items()}


def resolved_length(radius, height, edge_width):
    """The length the grid must resolve: s_p for smoothed finite pillars, else r_p."""
    return edge_width if (height != math.inf and edge_width > 0) else radius


def default_cells(period, radius=PAPER["radius"], height=PAPER["height"], edge_width=PAPER["edge_width"]):
    """Smallest power of two >= 64 with ``DEFAULT_CELLS_ACROSS`` cells across the resolved length:
    8 across s_p (64 at the paper's d_p = 17 um, 512 at 100 um), 16 across r_p for tall pillars."""
    length = resolved_length(radius, height, edge_width)
    across = DEFAULT_CELLS_ACROSS["edge" if length == edge_width else "radius"]
    return max(64, 1 << math.ceil(math.log2(across * period / length)))


def _check_cells(cells, period, radius, height, edge_width):
    try:
        n = int(cells)
        ok = float(cells) == n
    except (TypeError, ValueError):
        ok = False
    if not ok or n < 4 or n % 2:
        raise ValueError(f"cells must be an even integer >= 4 (alpha and the pillar axis are grid "
                         f"points), got {cells!r}")
    length = resolved_length(radius, height, edge_width)
    what = "the pillar edge s_p" if length == edge_width else "the pillar radius r_p"
    across = length / (period / n)
    if across < MIN_CELLS_ACROSS:
        n_min = 2 * math.ceil(MIN_CELLS_ACROSS * period / length / 2)
        raise ValueError(f"cells={n} gives {across:.2f} cells across {what} ({length!r} m); at least "
                         f"{MIN_CELLS_ACROSS} are needed: use cells (--cells) >= {n_min}")
    return n


def _grid(period, n):
    x = np.arange(n) * (period / n)
    return np.meshgrid(x, x, indexing="ij")


def _ray_extent(indicator, positions, limit=None):
    """Distance from index 0 along a ray of samples ``indicator`` (< 0 = in contact) to the
    first crossing to >= 0, interpolated linearly; 0 if index 0 is not in contact, ``limit``
    (or the last position) if the whole ray is."""
    if indicator[0] >= 0:
        return 0.0
    out = np.nonzero(indicator >= 0)[0]
    if out.size == 0:
        return float(positions[-1] if limit is None else limit)
    i = out[0]
    f0, f1 = indicator[i - 1], indicator[i]
    return float(positions[i - 1] + (positions[i] - positions[i - 1]) * (-f0) / (f1 - f0))


def solve_unitcell(*, period, pressure, radius=PAPER["radius"], height=PAPER["height"],
                   young=PAPER["young"], poisson=PAPER["poisson"], contact="penalty",
                   stiffness=PAPER["stiffness"], thickness=None, cells=None,
                   edge_width=PAPER["edge_width"], rtol=1e-6, maxiter=2000, initial=None):
    """Unit cell of the pillar array (period d_p, radius r_p, height h_p, edge width s_p; m)
    pressed at mean pressure p_av (Pa) into the elastomer (E, nu; ``thickness`` H in m for a
    bonded layer, None for the half-space). ``contact``: ``"penalty"`` (C_f = ``stiffness``,
    Pa m^-3/2) or ``"hard"``; ignored for ``height=inf`` (case 1, exact punch). ``cells``: even
    grid size n (default :func:`default_cells`). ``initial``: a starting traction (warm start).

    Returns a :class:`UnitCellResult`; ``converged`` is False if the contact solver did not
    reach ``rtol`` (relative KKT residual) in ``maxiter`` iterations.
    """
    period, radius, height, edge_width = check_pillars(period, radius, height, edge_width)
    if period == math.inf:
        raise ValueError("period must be finite for a unit cell, got inf")
    pressure = validation.positive("pressure", pressure)
    if contact not in ("hard", "penalty"):
        raise ValueError(f"contact must be 'hard' or 'penalty', got {contact!r}")
    if cells is None:
        cells = default_cells(period, radius, height, edge_width)
    n = _check_cells(cells, period, radius, height, edge_width)
    shape, lengths = (n, n), (period, period)
    if thickness is None:
        op = PeriodicHalfSpace(shape, lengths, young, poisson)
    else:
        op = BondedLayer(shape, lengths, young, poisson, thickness)
    X, Y = _grid(period, n)
    tall = height == math.inf
    if tall:
        u = np.abs(X - period / 2)
        v = np.abs(Y - period / 2)
        top = np.hypot(u, v) < radius
        topo = np.where(top, np.inf, 0.0)  # only the tops exist
        gap0 = np.where(top, 0.0, np.inf)
        res = solve_contact(op, gap0, pressure, law="hard", rtol=rtol, maxiter=maxiter, initial=initial)
    else:
        topo = periodic_cell(X, Y, period, radius, height, edge_width)
        gap0 = height - topo
        res = solve_contact(op, gap0, pressure, law=contact, stiffness=stiffness, rtol=rtol,
                            maxiter=maxiter, initial=initial)
    q, w = res.traction, res.displacement
    h = n // 2
    delta = float(w[h, h])
    if tall:
        indicator = np.ones_like(w)
        base = np.zeros(shape, dtype=bool)
        eligible = -np.ones(shape)
    else:
        if contact == "hard":
            # gap outside, -q x (compliance of the Nyquist mode, 2 dx / (pi E*)) inside: a signed
            # field continuous through the contact edge, so its zero locates the edge within a cell
            indicator = res.gap - q * 2 * (period / n) / (math.pi * op.contact_modulus)
        else:
            indicator = res.gap  # the penalty gap is negative (overlap) inside the contact
        eligible = topo - BASE_LEVEL * height  # <= 0 on the base plane
        base = (q > 0) & (eligible <= 0)
        indicator = np.where(q > 0, np.minimum(indicator, -np.finfo(float).tiny), np.maximum(indicator, 0.0))
    dx = period / n
    axis = np.arange(h + 1) * dx
    diag = axis * math.sqrt(2)
    i = np.arange(h + 1)

    def extent(line, positions, limit=None):
        # contact that is also on the base plane: the tighter of the two crossings
        return min(_ray_extent(indicator[line], positions, limit), _ray_extent(eligible[line], positions, limit))

    s_axis = extent((i, 0 * i), axis, period / 2) if base[0, 0] else 0.0
    s_diag = extent((i, i), diag) if base[0, 0] else 0.0
    return UnitCellResult(
        delta=delta,
        protrusion_alpha=delta - float(w[h, 0]),
        protrusion_beta=delta - float(w[0, 0]),
        force_per_pillar=pressure * period**2,
        base_contact_fraction=float(base.mean()),
        contact_at_alpha=bool(base[h, 0]),
        contact_at_beta=bool(base[0, 0]),
        s_cl_axis=s_axis,
        s_cl_diagonal=s_diag,
        iterations=res.iterations,
        converged=res.converged,
        residual=res.residual,
        cells=n,
        period=period,
        traction=q,
        displacement=w,
        gap=res.gap,
        topography=topo,
        base_contact=base,
        contact_indicator=indicator,
    )


def critical_forces(*, period, radius=PAPER["radius"], height=PAPER["height"], young=PAPER["young"],
                    poisson=PAPER["poisson"], contact="penalty", stiffness=PAPER["stiffness"],
                    thickness=None, cells=None, edge_width=PAPER["edge_width"], rtol=0.01):
    """Critical forces per pillar (N): ``F1`` (the elastomer first touches the base plane, at
    beta) and ``F2`` (the base contact reaches alpha: neighbouring cells merge).

    Each is the root in p_av of the signed contact indicator at beta or alpha (the gap where
    open, -q times the grid-scale compliance where closed; continuous and decreasing in p_av),
    bracketed by doubling from the case-1 estimate and narrowed by Brent's method until the
    bracket is within ``rtol`` (relative). Returns also the pressures ``p1``, ``p2`` (Pa) and
    the number of ``solves``; raises ``RuntimeError`` if a solve does not converge. A force is
    None (with a ``note``) when its point lies on a pillar shoulder, above 0.01 h_p (dense arrays).
    """
    if height == math.inf:
        raise ValueError("height must be finite for critical forces (with height=inf the base plane "
                         "is never reached)")
    rtol = validation.positive("rtol", rtol)
    kw = dict(period=period, radius=radius, height=height, young=young, poisson=poisson, contact=contact,
              stiffness=stiffness, thickness=thickness, cells=cells, edge_width=edge_width)
    state = {"initial": None, "solves": 0}

    def indicator(p, point):
        res = solve_unitcell(pressure=p, initial=state["initial"], **kw)
        state["solves"] += 1
        if not res.converged:
            raise RuntimeError(f"unit-cell solve at p_av = {p!r} Pa did not converge "
                               f"(residual {res.residual:.2e} after {res.iterations} iterations)")
        state["initial"] = res.traction
        h = res.cells // 2
        return float(res.contact_indicator[(0, 0) if point == "beta" else (h, 0)] / height)

    def root(point, p_start):
        f_start = indicator(p_start, point)
        lo = hi = p_start
        f_lo = f_hi = f_start
        for _ in range(40):
            if f_hi < 0 <= f_lo:
                break
            if f_start >= 0:
                lo, f_lo = hi, f_hi
                hi *= 2.0
                f_hi = indicator(hi, point)
            else:
                hi, f_hi = lo, f_lo
                lo /= 2.0
                f_lo = indicator(lo, point)
        else:
            raise RuntimeError(f"could not bracket the critical pressure at {point}")
        return scipy.optimize.brentq(lambda p: indicator(p, point), lo, hi, xtol=1e-9 * lo, rtol=rtol / 2)

    # beta or alpha on a pillar shoulder (dense arrays): that point never reaches the base plane
    period, radius, height, edge_width = check_pillars(period, radius, height, edge_width)
    z_beta, z_alpha = (float(periodic_cell(x, 0.0, period, radius, height, edge_width))
                       for x in (0.0, period / 2))
    reachable = {"beta": z_beta <= BASE_LEVEL * height, "alpha": z_alpha <= BASE_LEVEL * height}
    area = period**2
    out = {"F1": None, "F2": None, "p1": None, "p2": None}
    if reachable["beta"]:
        # case-1 estimate: protrusion at beta is linear in p_av and reaches h_p at F1
        tall = solve_unitcell(pressure=1.0, **{**kw, "height": math.inf})
        p1 = root("beta", height / tall.protrusion_beta)
        out.update(F1=p1 * area, p1=p1)
        if reachable["alpha"]:
            p2 = root("alpha", p1)
            out.update(F2=p2 * area, p2=p2)
    for point, ok in reachable.items():
        if not ok:
            out.setdefault("note", [])
            out["note"].append(f"{point} lies on a pillar shoulder (z_topo > {BASE_LEVEL} h_p): "
                               f"the base contact never reaches it")
    if "note" in out:
        out["note"] = "; ".join(out["note"])
    out["solves"] = state["solves"]
    return out


def fig9_data(periods, pressure=1e5, radius=PAPER["radius"], young=PAPER["young"], poisson=PAPER["poisson"],
              cells=None):
    """Paper Fig. 9: case 1 (tall pillars) at constant ``pressure`` for each period (m).

    Returns arrays (m) ``gap_width`` d_p - 2 r_p, ``delta``, ``protrusion_alpha``,
    ``protrusion_beta`` and the ``iterations`` of each solve."""
    rows = [solve_unitcell(period=d, pressure=pressure, radius=radius, height=math.inf, young=young,
                           poisson=poisson, cells=cells) for d in periods]
    for r in rows:
        if not r.converged:
            raise RuntimeError(f"unit-cell solve at d_p = {r.period!r} m did not converge")
    return {
        "period": np.array([r.period for r in rows]),
        "gap_width": np.array([r.period - 2 * radius for r in rows]),
        "delta": np.array([r.delta for r in rows]),
        "protrusion_alpha": np.array([r.protrusion_alpha for r in rows]),
        "protrusion_beta": np.array([r.protrusion_beta for r in rows]),
        "iterations": np.array([r.iterations for r in rows]),
    }


def fig10_data(periods, map_period=17e-6, force_factors=(1.0, 1.15, 1.4, 2.0, 3.5, 6.0, 10.0),
               map_factors=(1.05, None, 1.05, 2.5), contact="penalty", cells=None, **pillars):
    """Paper Fig. 10: dry (base) contact versus force per pillar F_p.

    For each period (m): the critical forces and ``s_cl_axis``, ``s_cl_diagonal`` (m) at
    F_p = ``force_factors`` x F1. For ``map_period``: the base-contact maps at F_p =
    1.05 F1, (F1 + F2)/2, 1.05 F2 and 2.5 F2 (``map_factors``: None = midway). ``pillars``
    overrides radius, height, edge_width, young, poisson. Returns a dict of plain data.
    """
    kw = {k: pillars.get(k, PAPER[k]) for k in ("radius", "height", "edge_width", "young", "poisson")}
    kw.update(contact=contact, cells=cells)
    curves = []
    for d in periods:
        cf = critical_forces(period=d, **kw)
        rows = [solve_unitcell(period=d, pressure=f * cf["p1"], **kw) for f in force_factors]
        curves.append({"period": d, **cf,
                       "force": np.array([r.force_per_pillar for r in rows]),
                       "s_cl_axis": np.array([r.s_cl_axis for r in rows]),
                       "s_cl_diagonal": np.array([r.s_cl_diagonal for r in rows]),
                       "converged": all(r.converged for r in rows)})
    cf = critical_forces(period=map_period, **kw)
    pressures = [cf["p1"] * map_factors[0], 0.5 * (cf["p1"] + cf["p2"]), cf["p2"] * map_factors[2],
                 cf["p2"] * map_factors[3]]
    maps = []
    for p in pressures:
        r = solve_unitcell(period=map_period, pressure=p, **kw)
        maps.append({"force": r.force_per_pillar, "base_contact": r.base_contact, "topography": r.topography,
                     "s_cl_axis": r.s_cl_axis, "s_cl_diagonal": r.s_cl_diagonal, "converged": r.converged})
    return {"curves": curves, "maps": maps, "map_period": map_period, "map_F1": cf["F1"], "map_F2": cf["F2"],
            "radius": kw["radius"], "height": kw["height"]}
