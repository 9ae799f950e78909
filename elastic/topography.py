"""Rigid substrate topography: square arrays of smoothed cylindrical pillars (paper eqs 3-4).

``z_topo(r) = sum_i z_p(|r - r_i|)``, ``z_p(r) = h_p f_hs(2 (r_p - r) / s_p)`` with the C2
smoothed Heaviside ``f_hs``; heights in m above the base plane z = 0.
"""

import math

import numpy as np

from . import validation


def smoothed_heaviside(s):
    """C2 step: 0 for s <= -1, 1 for s >= 1, ``1/2 + 15 s/16 - 5 s^3/8 + 3 s^5/16`` between."""
    s = np.clip(np.asarray(s, dtype=float), -1.0, 1.0)
    return 0.5 + s * (15 / 16 - s**2 * (5 / 8 - 3 * s**2 / 16))


def pillar_profile(r, radius, height, edge_width):
    """Height (m) of one pillar at distance ``r`` (m) from its axis; ``edge_width`` s_p (m) is
    the width of the smooth edge (0 gives a sharp-edged cylinder: ``height`` for r < radius)."""
    r = np.asarray(r, dtype=float)
    if edge_width == 0:
        return np.where(r < radius, height, 0.0)
    return height * smoothed_heaviside(2.0 * (radius - r) / edge_width)


def check_pillars(period, radius, height, edge_width):
    """Validate pillar parameters (m); ``period`` may be inf (flat substrate)."""
    period = validation.positive("period", period) if period != math.inf else math.inf
    radius = validation.positive("radius", radius)
    if height != math.inf:
        height = validation.positive("height", height)
    edge_width = float(edge_width)
    if not (edge_width >= 0 and math.isfinite(edge_width)):
        raise ValueError(f"edge_width must be finite and >= 0, got {edge_width!r}")
    if period != math.inf and radius >= period / 2:
        raise ValueError(f"pillars overlap: radius {radius!r} m must be < period/2 = {period / 2!r} m; "
                         f"use a larger period or a smaller radius")
    return period, radius, height, edge_width


def square_array_centres(period, rows):
    """Centres (N, 2) in m of a ``rows`` x ``rows`` square array centred on the origin.

    ``rows`` must be even, so that the origin is the centre of a unit cell (point beta).
    """
    if int(rows) != rows or rows < 2 or rows % 2:
        raise ValueError(f"rows must be an even integer >= 2 (the origin is a unit-cell centre), got {rows!r}")
    c = (np.arange(rows) - rows / 2 + 0.5) * period
    cx, cy = np.meshgrid(c, c, indexing="ij")
    return np.column_stack([cx.ravel(), cy.ravel()])


def pillar_array(x, y, centres, radius, height, edge_width):
    """Topography (m) on the grid of cell-centre coordinate vectors ``x`` (nx,) and ``y`` (ny,).

    ``centres`` (N, 2) in m; ``radius`` and ``height`` scalars or (N,) arrays (imperfect arrays).
    Each pillar is evaluated only inside its bounding box, so the cost is the pillars' area.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    centres = np.atleast_2d(np.asarray(centres, dtype=float))
    n = len(centres)
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (n,))
    height = np.broadcast_to(np.asarray(height, dtype=float), (n,))
    z = np.zeros((x.size, y.size))
    for (cx, cy), r_p, h_p in zip(centres, radius, height):
        reach = r_p + edge_width / 2
        i0, i1 = np.searchsorted(x, [cx - reach, cx + reach])
        j0, j1 = np.searchsorted(y, [cy - reach, cy + reach])
        if i0 >= i1 or j0 >= j1:
            continue
        r = np.hypot(x[i0:i1, None] - cx, y[None, j0:j1] - cy)
        z[i0:i1, j0:j1] += pillar_profile(r, r_p, h_p, edge_width)
    return z


def periodic_cell(x, y, period, radius, height, edge_width):
    """Topography (m) of one periodic unit cell with pillars at (+-d/2, +-d/2) (beta at the origin);
    ``x``, ``y`` (m) broadcastable arrays. Sums the nearest pillar and its periodic images."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    u = x / period - 0.5
    v = y / period - 0.5
    u = (u - np.round(u)) * period
    v = (v - np.round(v)) * period
    z = np.zeros(np.broadcast(u, v).shape)
    for i in (-1, 0, 1):
        for j in (-1, 0, 1):
            z += pillar_profile(np.hypot(u + i * period, v + j * period), radius, height, edge_width)
    return z


def jittered_square_array(period, rows, radius, height, jitter_position=0.0, jitter_radius=0.0,
                          jitter_height=0.0, seed=0):
    """An imperfect square array: ``(centres (N, 2), radii (N,), heights (N,))`` in m.

    Each pillar of :func:`square_array_centres` is moved by ``U(-j_pos, j_pos)`` in x and in y,
    its radius and height drawn from ``r_p + U(-j_r, j_r)`` and ``h_p + U(-j_h, j_h)``
    (uniform, so the bounds are hard: neighbours cannot overlap when
    ``r_p + j_r + j_pos < period/2``, checked here with the edge excluded); ``seed`` makes
    the array reproducible. All jitters 0 give the perfect array.
    """
    period, radius, height, _ = check_pillars(period, radius, height, 0.0)
    jitters = dict(jitter_position=jitter_position, jitter_radius=jitter_radius, jitter_height=jitter_height)
    for name, value in jitters.items():
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be finite and >= 0 m, got {value!r}")
    if jitter_radius >= radius or jitter_height >= height:
        raise ValueError(f"jitter_radius ({jitter_radius!r} m) and jitter_height ({jitter_height!r} m) must be "
                         f"smaller than the radius ({radius!r} m) and the height ({height!r} m)")
    if radius + jitter_radius + jitter_position >= period / 2:
        raise ValueError(f"jittered pillars may overlap: radius + jitter_radius + jitter_position = "
                         f"{radius + jitter_radius + jitter_position!r} m must be < period/2 = {period / 2!r} m")
    centres = square_array_centres(period, rows)
    rng = np.random.default_rng(seed)
    n = len(centres)
    centres = centres + rng.uniform(-1, 1, (n, 2)) * jitter_position
    radii = radius + rng.uniform(-1, 1, n) * jitter_radius
    heights = height + rng.uniform(-1, 1, n) * jitter_height
    return centres, radii, heights
