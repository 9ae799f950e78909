"""Scalar diagnostics of a film state: the diagnostics variables of ``run.nc``.

Functions take the grid (``x``, ``y`` cell centres in m, ``cell_area`` m^2, ``weight`` = 1, or
4 for the quarter domain ``[0, L]^2``, ``symmetry``), the substrate topography (m) and a
:class:`~filmflow.state.FilmState`; nothing here touches the solver. Full-plane integrals are
``weight * cell_area * sum``.

Dry region (``A_dry``): cells on the base plane (not on a pillar top, where ``z_topo > 1%`` of the highest
pillar) with ``h < threshold``. The threshold is the spinodal thickness
``h_s = h* (n/m)^(1/(n-m))`` (1.5 h* for n, m = 3, 2) when wetting is enabled: below it
``dPi/dh < 0`` and the film is on the stable, dry branch (under load it sits near or below h*),
while a wet film thicker than h_s is the other phase. A threshold of 2 h* counted a wet film
that had merely drained to 90 nm (h* = 50 nm) as dry. Without wetting the threshold is 0, so
that nothing is ever called dry (``A_dry = 0``, ``r_cl = 0``).
"""

import math

import numpy as np

COLUMNS = ("time", "dt", "apex_position", "load", "h_center", "h_min", "p_center", "contact_radius", "A_dry",
           "A_spot", "r_cl_axis", "r_cl_diagonal", "fixed_point_iterations", "fixed_point_residual", "volume",
           "outflow_total")
"""Diagnostics in order (SI units: s, s, m, N, m, m, Pa, m, m^2, m^2, m, m, -, -, m^3, m^3)."""

UNITS = dict(time="s", dt="s", apex_position="m", load="N", h_center="m", h_min="m", p_center="Pa",
             contact_radius="m", A_dry="m^2", A_spot="m^2", r_cl_axis="m", r_cl_diagonal="m", fixed_point_iterations="1",
             fixed_point_residual="1", volume="m^3", outflow_total="m^3")

LONG_NAMES = dict(
    time="time", dt="accepted step size", apex_position="apex height D of the undeformed sphere",
    load="integral of the traction q over the plane", h_center="film thickness at the origin",
    h_min="smallest film thickness", p_center="film pressure at the origin",
    contact_radius="contact-spot radius (outermost point on y = 0 where the traction q rises through 1% of its peak)",
    A_dry="dry base-plane area (h below the spinodal thickness)", A_spot="area of the dry spot grown from the origin",
    r_cl_axis="contact-line distance from the origin along y = 0 (outermost point of the dry spot)",
    r_cl_diagonal="contact-line distance from the origin along y = x (outermost point of the dry spot)",
    fixed_point_iterations="fixed-point iterations of the accepted step",
    fixed_point_residual="relative fixed-point residual of the accepted step",
    volume="liquid volume in the domain (full plane)",
    outflow_total="liquid volume that has left through the open boundary")
"""Meaning of each column (the ``long_name`` of the run.nc variables)."""

# Fraction of the peak traction q on the elastomer that marks the edge of the contact spot.
CONTACT_EDGE_FRACTION = 0.01
# Fraction of the pillar height above which a cell counts as a pillar top.
PILLAR_TOP_FRACTION = 0.01


def dry_threshold(config):
    """Film thickness (m) below which the base plane counts as dry: the spinodal thickness
    ``h* (n/m)^(1/(n-m))`` with wetting, else 0 (no dry region without a disjoining pressure)."""
    if not config.wetting.enabled:
        return 0.0
    from .wetting import spinodal_thickness

    return spinodal_thickness(config.wetting.precursor, *config.wetting.exponents)


def integral(grid, a):
    """Full-plane integral ``weight * cell_area * sum(a)`` of a cell field."""
    return float(grid.weight * grid.cell_area * np.sum(a))


def _near_zero(c):
    """Indices of the cells adjacent to the coordinate 0 (two for the full square, one for the
    quarter, whose first cell centre is dx/2 from the mirror plane)."""
    c = np.asarray(c)
    d = np.abs(c)
    return np.flatnonzero(d <= d.min() * (1 + 1e-9))


def center_value(grid, a):
    """Value at the origin: mean of the 2x2 cells around it (symmetry none), the corner cell
    (quarter)."""
    i, j = _near_zero(grid.x), _near_zero(grid.y)
    return float(np.asarray(a)[np.ix_(i, j)].mean())


def axis_profile(grid, a):
    """``(r, a(r, 0))``: cell-centre distances ``x > 0`` along the positive x axis and the field
    averaged over the row(s) adjacent to y = 0."""
    j = _near_zero(grid.y)
    row = np.asarray(a)[:, j].mean(axis=1)
    keep = grid.x > 0
    return grid.x[keep], row[keep]


def diagonal_profile(grid, a):
    """``(r, a)`` along the ray y = x from the origin: the diagonal cells of the first quadrant
    (the grid is square: dx = dy), ``r = hypot(x, y)``."""
    i0 = int(np.searchsorted(grid.x, 0.0))
    j0 = int(np.searchsorted(grid.y, 0.0))
    n = min(len(grid.x) - i0, len(grid.y) - j0)
    k = np.arange(n)
    return np.hypot(grid.x[i0 + k], grid.y[j0 + k]), np.asarray(a)[i0 + k, j0 + k]


def _crossing(r, a, level, k):
    """Linear interpolation of where ``a`` passes ``level`` between samples k-1 and k."""
    return float(r[k - 1] + (r[k] - r[k - 1]) * (level - a[k - 1]) / (a[k] - a[k - 1]))


def spot_extent(r, in_spot, h, topography, threshold, top_cut):
    """Distance (m) from the origin to the contact line along a sampled ray: the dry spot's
    OUTERMOST point on the ray (the paper's Fig. 7a), 0 when the first sample is not in the spot.

    ``r`` (m) the samples' distances from the origin (increasing), ``in_spot`` whether each
    sample belongs to the dry spot connected to the origin (:func:`spot_mask`, face
    connectivity in 2D, so a spot that has gone round a pillar and the wet ring the elastomer
    leaves round it counts beyond them), ``h`` (m) the film thickness, ``topography`` (m) the
    substrate height and ``threshold``, ``top_cut`` (m) as in :func:`dry_mask`. With ``K`` the
    last spot sample, the distance is

    - ``r[-1]`` when ``K`` is the ray's last sample;
    - where the topography rises through ``top_cut`` between ``K`` and ``K + 1`` when sample
      ``K + 1`` is on a pillar top: the line is held at the top's near edge;
    - else where ``h`` rises through ``threshold`` between ``K`` and ``K + 1``, linearly
      interpolated: the edge of the wet film, which is the inner edge of the wet ring round a
      pillar when that ring holds the line;
    - ``(r[K] + r[K + 1]) / 2`` in the one case left, a dry base-plane sample ``K + 1`` not
      connected to the spot through faces.

    A wet patch, a ring or a pillar between the origin and ``K`` does not stop the line, so
    it stays held at a pillar's ring or top until the spot has reached the ray beyond it.
    """
    r, h, topography = (np.asarray(a, dtype=float) for a in (r, h, topography))
    in_spot = np.asarray(in_spot, dtype=bool)
    if len(r) == 0 or not in_spot[0]:
        return 0.0
    k = int(np.flatnonzero(in_spot)[-1])
    if k == len(r) - 1:
        return float(r[-1])
    if topography[k + 1] > top_cut:
        return _crossing(r, topography, top_cut, k + 1)
    if h[k + 1] >= threshold and h[k + 1] > h[k]:
        return _crossing(r, h, threshold, k + 1)
    return float(0.5 * (r[k] + r[k + 1]))


def contact_radius(grid, field):
    """Radius (m) of the contact spot from the traction on the elastomer ``field`` = q
    (= p + Pi, Pa) along the positive x axis (the row(s) adjacent to y = 0): scanning from the
    outer boundary inwards, the outermost point where it rises through
    ``CONTACT_EDGE_FRACTION`` (1%) of its largest value on that axis, linearly interpolated;
    0 when it has no positive value, NaN when it is above that level at the domain's outer
    edge (the domain is too small).

    q is smooth and is the contact pressure inside a dry spot; the film pressure p is not:
    with a steep isotherm it spikes at the origin of a fresh dry spot (above the Hertz peak)
    and falls just beside it, so its first fall below 1% of its peak, the former definition,
    was found at 0.3 um at an 80 um contact. Only the outer edge is read: what q does inside it does not
    matter beyond setting the largest value."""
    r, line = axis_profile(grid, field)
    if len(line) == 0:
        return 0.0
    peak = float(np.max(line))
    if not peak > 0:
        return 0.0
    cut = CONTACT_EDGE_FRACTION * peak
    if line[-1] >= cut:
        return math.nan
    k = int(np.flatnonzero(line >= cut)[-1])  # < len - 1: the last sample is below the cut
    return _crossing(r, line, cut, k + 1)


def _top_cut(topography):
    """Height (m) above which a cell is a pillar top (inf on a flat substrate)."""
    top = float(np.max(topography)) if np.size(topography) else 0.0
    return PILLAR_TOP_FRACTION * top if top > 0 else math.inf


def dry_mask(h, topography, threshold):
    """Boolean mask of dry base-plane cells: ``h < threshold`` and not on a pillar top."""
    return (np.asarray(h) < threshold) & ~(np.asarray(topography) > _top_cut(topography))


def spot_mask(grid, h, topography, threshold):
    """The dry spot grown from the origin: the dry cells (:func:`dry_mask`) connected (through
    faces) to the cell(s) at the origin; all False when the origin is not dry. Unlike
    ``A_dry`` it leaves out dry patches elsewhere, such as the rim of the dimple of a small
    contact that drains to the precursor on its own."""
    import scipy.ndimage

    dry = dry_mask(h, topography, threshold)
    labels, _ = scipy.ndimage.label(dry)
    centre = labels[np.ix_(_near_zero(grid.x), _near_zero(grid.y))]
    keep = np.unique(centre[centre > 0])
    return np.isin(labels, keep) if keep.size else np.zeros_like(dry)


def contact_line_radii(grid, h, topography, threshold):
    """``(r_cl_axis, r_cl_diagonal)`` (m): the dry spot's outermost extent from the origin along
    y = 0 and along y = x (:func:`spot_extent` of :func:`spot_mask` on the ray); 0 when the
    origin is not dry. On the axis a sample is in the spot when the cells of every row
    adjacent to y = 0 are."""
    if threshold <= 0 or not center_value(grid, dry_mask(h, topography, threshold)) == 1:
        return 0.0, 0.0
    cut = _top_cut(topography)
    spot = spot_mask(grid, h, topography, threshold).astype(float)
    radii = []
    for profile in (axis_profile, diagonal_profile):
        r, hr = profile(grid, h)
        _, zr = profile(grid, topography)
        _, sr = profile(grid, spot)
        radii.append(spot_extent(r, sr == 1, hr, zr, threshold, cut))
    return tuple(radii)


def diagnostics_row(grid, topography, state, result=None, outflow_total=0.0, dry_threshold=0.0):
    """The diagnostics row of ``state`` (dict keyed by :data:`COLUMNS`).

    ``result`` is the :class:`~filmflow.state.StepResult` that produced the state (None for the
    initial state: dt, iterations and residual 0); ``outflow_total`` the cumulative liquid
    volume (m^3) that has left through the open boundary, so that ``volume + outflow_total``
    stays the initial volume; ``dry_threshold`` as returned by :func:`dry_threshold`.
    """
    h, p, q = state.h, state.p, state.q
    r_axis, r_diag = contact_line_radii(grid, h, topography, dry_threshold)
    row = dict(
        time=float(state.time),
        dt=float(result.dt) if result is not None else 0.0,
        apex_position=float(state.apex),
        load=integral(grid, q),
        h_center=center_value(grid, h),
        h_min=float(np.min(h)),
        p_center=center_value(grid, p),
        contact_radius=contact_radius(grid, q),
        A_dry=integral(grid, dry_mask(h, topography, dry_threshold)),
        A_spot=integral(grid, spot_mask(grid, h, topography, dry_threshold)),
        r_cl_axis=r_axis,
        r_cl_diagonal=r_diag,
        fixed_point_iterations=int(result.iterations) if result is not None else 0,
        fixed_point_residual=float(result.residual) if result is not None else 0.0,
        volume=integral(grid, h),
        outflow_total=float(outflow_total),
    )
    assert tuple(row) == COLUMNS
    return row


def model_diagnostics(model, state, result=None, outflow_total=0.0):
    """:func:`diagnostics_row` for a model (``model.grid``, ``model.topography``,
    ``model.config``)."""
    return diagnostics_row(model.grid, model.topography, state, result, outflow_total,
                           dry_threshold(model.config))


# Levels of r_cl_axis / h_p at which summary.json reports the anisotropy (paper Fig. 5).
ANISOTROPY_LEVELS = (20, 40, 60, 80, 100)


def nucleation_time(rows):
    """Time (s) of the first row with a dry area, or None."""
    return next((r["time"] for r in rows if r["A_dry"] > 0), None)


def edge_time(rows):
    """Time (s) at which the dry spot reaches the edge of the contact spot,
    ``f = max(r_cl_axis, r_cl_diagonal) - contact_radius = 0``, or None: linear in time between
    the first row with ``f >= 0`` and the row before it when that one already has a dry spot
    (else the first row's time). Taking the first row's time alone put t_edge up to one step
    late: 2-4% at the 0.02-0.05 s steps of a dewetting run's end."""
    def gap(r):
        return max(r["r_cl_axis"], r["r_cl_diagonal"]) - r["contact_radius"]

    for k, r in enumerate(rows):
        if r["A_dry"] > 0 and r["contact_radius"] > 0 and gap(r) >= 0:
            before = rows[k - 1] if k > 0 else None
            if before is None or not (before["A_dry"] > 0 and before["contact_radius"] > 0):
                return r["time"]
            f0, f1 = gap(before), gap(r)
            return before["time"] + (r["time"] - before["time"]) * (-f0) / (f1 - f0)
    return None


MERGE_FRACTION = 0.25
"""The fraction of the dry area outside the spot that, lost in one diagnostics step to the
spot, marks a merge (:func:`merged`)."""


def merged(prev, row):
    """Whether the dry spot joined dry base plane outside it between two diagnostics rows: the
    dry area outside the spot, ``O = A_dry - A_spot`` (m^2), fell by at least
    :data:`MERGE_FRACTION` of itself and the spot grew by at least what ``O`` lost (the lost
    dry area went into the spot). A moving contact line does not shrink ``O``; the rim of a
    small contact or a jittered array's cells dry by themselves and the spot then swallows
    some or all of them."""
    outside = prev["A_dry"] - prev.get("A_spot", prev["A_dry"])
    if outside <= 0:
        return False
    lost = outside - (row["A_dry"] - row.get("A_spot", row["A_dry"]))
    gained = row.get("A_spot", row["A_dry"]) - prev.get("A_spot", prev["A_dry"])
    return lost >= MERGE_FRACTION * outside and gained >= lost


def anisotropy(rows, pillar_height, levels=ANISOTROPY_LEVELS):
    """``{str(level): r_cl_axis / r_cl_diagonal}`` when ``r_cl_axis`` first reaches
    ``level * pillar_height`` (m), both radii interpolated linearly in time between the rows
    that bracket the crossing; None for a level never reached, reached before the spot reached
    the diagonal, or jumped over when the spot merged with dry film outside it (:func:`merged`:
    the ratio would measure the merge, not the spot's shape). 1 is round, ``sqrt(2)`` a diamond
    with its corners on the axes."""
    out = {}
    for level in levels:
        target, value = level * pillar_height, None
        for prev, row in zip(rows, rows[1:]):
            if prev["r_cl_axis"] < target <= row["r_cl_axis"]:
                if not merged(prev, row):
                    f = (target - prev["r_cl_axis"]) / (row["r_cl_axis"] - prev["r_cl_axis"])
                    diagonal = prev["r_cl_diagonal"] + f * (row["r_cl_diagonal"] - prev["r_cl_diagonal"])
                    value = target / diagonal if diagonal > 0 else None
                break
        out[str(level)] = value
    return out


def dewetting_summary(rows, pillar_height):
    """``t_nuc``, ``t_edge`` (s or None) and ``anisotropy`` (see :func:`anisotropy`) of a run's
    diagnostics rows: the dewetting part of summary.json."""
    return dict(t_nuc=nucleation_time(rows), t_edge=edge_time(rows), anisotropy=anisotropy(rows, pillar_height))
