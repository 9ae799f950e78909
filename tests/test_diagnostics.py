"""Diagnostics against fields with known integrals, radii and dry spots, on the full square
and on the quarter domain (which must agree)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.optimize

from elastic import reference as ref
from elastic.topography import jittered_square_array, pillar_array, pillar_profile

from filmflow import diagnostics as dg
from filmflow.grid import FilmGrid
from filmflow.state import FilmState, StepResult
from filmflow.wetting import spinodal_thickness

L = 100e-6


def grid(cells, symmetry):
    """The FilmGrid attributes the diagnostics use (cell centres, area, weight)."""
    dx = 2 * L / cells
    n = cells if symmetry == "none" else cells // 2
    x = (-L if symmetry == "none" else 0.0) + (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(x, x, indexing="ij")
    return SimpleNamespace(x=x, y=x.copy(), X=X, Y=Y, dx=dx, dy=dx, cell_area=dx * dx, shape=(n, n),
                           symmetry=symmetry, weight=1.0 if symmetry == "none" else 4.0)


def state(g, h, p=None, time=0.5, apex=1e-6):
    p = np.zeros_like(h) if p is None else p
    return FilmState(time, h, p, np.zeros_like(h), p.copy(), apex)


@pytest.mark.parametrize("symmetry", ["none", "quarter"])
def test_volume_load_centre_and_contact_radius_of_a_hertz_like_state(symmetry):
    g = grid(128, symmetry)
    r = np.hypot(g.X, g.Y)
    a, p0, h0, R = 50e-6, 1e5, 0.2e-6, 1e-3
    p = p0 * np.sqrt(np.clip(1 - (r / a) ** 2, 0, None))
    h = h0 + r**2 / (2 * R)
    row = dg.diagnostics_row(g, np.zeros_like(h), state(g, h, p))
    assert tuple(row) == dg.COLUMNS
    # load = (2/3) pi a^2 p0; volume of the paraboloid over the square [-L, L]^2
    assert row["load"] == pytest.approx(2 / 3 * math.pi * a**2 * p0, rel=2e-3)
    assert row["volume"] == pytest.approx(4 * L**2 * h0 + (8 / 3) * L**4 / (2 * R), rel=1e-3)
    # the cells around the origin sit at (+-dx/2, +-dx/2): h = h0 + (dx^2/2)/(2R)
    assert row["h_center"] == pytest.approx(h0 + g.dx**2 / (4 * R), rel=1e-12)
    assert row["p_center"] == pytest.approx(p0 * math.sqrt(1 - g.dx**2 / 2 / a**2), rel=1e-12)
    # 1% of the peak is at r = a sqrt(1 - 1e-4), within a cell of a
    assert abs(row["contact_radius"] - a) < g.dx
    assert row["A_dry"] == 0 and row["r_cl_axis"] == 0 and row["r_cl_diagonal"] == 0
    assert row["time"] == 0.5 and row["apex_position"] == 1e-6 and row["h_min"] == h.min()


def test_quarter_and_full_square_agree():
    rows = []
    for symmetry in ("none", "quarter"):
        g = grid(64, symmetry)
        r = np.hypot(g.X, g.Y)
        h = 1e-7 + 1e-3 * (r - 30e-6).clip(0)
        rows.append(dg.diagnostics_row(g, np.zeros_like(h), state(g, h, 1e4 * np.exp(-(r / 40e-6) ** 2)),
                                       dry_threshold=5e-8 + 1e-3 * 10e-6))
    for key in dg.COLUMNS:
        assert rows[0][key] == pytest.approx(rows[1][key], rel=1e-12, abs=1e-30), key


@pytest.mark.parametrize("symmetry", ["none", "quarter"])
def test_dry_disc_area_and_contact_line(symmetry):
    g = grid(128, symmetry)
    r = np.hypot(g.X, g.Y)
    h_star, rd = 10e-9, 30e-6
    h = h_star * (1 + r / rd)   # h = 2 h* exactly at r = rd
    row = dg.diagnostics_row(g, np.zeros_like(h), state(g, h), dry_threshold=2 * h_star)
    assert row["A_dry"] == pytest.approx(math.pi * rd**2, rel=0.02)
    # h is linear in r: interpolation along the ray is exact up to the cells being off-axis
    assert row["r_cl_axis"] == pytest.approx(rd, abs=0.05 * g.dx)
    assert row["r_cl_diagonal"] == pytest.approx(rd, abs=1e-3 * g.dx)


def test_pillar_tops_are_not_dry_and_pin_the_diagonal_contact_line():
    g = grid(200, "quarter")
    h = np.full(g.shape, 5e-9)                      # dry everywhere on the base plane
    d, rp, sp, hp = 40e-6, 8e-6, 4e-6, 1e-6          # one smoothed pillar at (d/2, d/2)
    topo = pillar_profile(np.hypot(g.X - d / 2, g.Y - d / 2), rp, hp, sp)
    # a pillar top is where z_topo > 1% h_p: out to r1
    r1 = scipy.optimize.brentq(lambda r: pillar_profile(r, rp, hp, sp) - 0.01 * hp, rp, rp + sp)
    row = dg.diagnostics_row(g, topo, state(g, h), dry_threshold=2e-8)
    assert row["A_dry"] == pytest.approx(4 * (L**2 - math.pi * r1**2), rel=0.01)
    # dry beyond the pillar as well: the line has gone round it, to the end of the domain
    assert row["r_cl_diagonal"] == pytest.approx(math.sqrt(2) * g.x[-1])
    assert row["r_cl_axis"] == pytest.approx(g.x[-1])
    # wet beyond the pillar: pinned at its near edge
    beyond = np.hypot(g.X, g.Y) > math.sqrt(2) * d / 2
    row = dg.diagnostics_row(g, topo, state(g, np.where(beyond, 1e-7, h)), dry_threshold=2e-8)
    # the 1% level sits on the flat cubic foot of the smoothed edge, which linear
    # interpolation between diagonal cells (sqrt(2) dx apart) places up to a cell early
    assert row["r_cl_diagonal"] == pytest.approx(math.sqrt(2) * d / 2 - r1, abs=g.dx)
    assert row["r_cl_diagonal"] < math.sqrt(2) * d / 2 - r1


def test_origin_wet_gives_zero_contact_line_and_no_dry_area_without_wetting():
    g = grid(64, "none")
    r = np.hypot(g.X, g.Y)
    h = 1e-8 + 1e-3 * np.abs(r - 30e-6)             # thin ring, thick centre
    r_axis, r_diag = dg.contact_line_radii(g, h, np.zeros_like(h), 2e-8)
    assert r_axis == 0 and r_diag == 0
    assert dg.dry_mask(h, np.zeros_like(h), 2e-8).any()
    assert not dg.dry_mask(h, np.zeros_like(h), 0.0).any()


def test_result_columns_and_dry_threshold_from_config():
    from filmflow.config import Config
    g = grid(16, "none")
    h = np.full(g.shape, 1e-7)
    res = StepResult(state(g, h), dt=1e-3, converged=True, iterations=7, residual=3e-9, outflow=1e-15)
    row = dg.diagnostics_row(g, np.zeros_like(h), res.state, res, outflow_total=2e-15)
    assert (row["dt"], row["fixed_point_iterations"], row["fixed_point_residual"], row["outflow_total"]) == \
        (1e-3, 7, 3e-9, 2e-15)
    assert dg.dry_threshold(Config()) == 0.0
    # the spinodal thickness 1.5 h* (h* = 20 nm, n, m = 3, 2)
    assert dg.dry_threshold(Config.from_dict({"wetting": {"enabled": True}})) == pytest.approx(30e-9)


def test_contact_radius_nan_when_pressure_fills_the_domain():
    g = grid(32, "none")
    assert math.isnan(dg.contact_radius(g, np.ones(g.shape)))
    assert dg.contact_radius(g, np.zeros(g.shape)) == 0.0


def test_dewetting_summary_times_and_anisotropy_from_rows():
    # a spot nucleating at t = 1 s, r_axis = 10 um/s (t - 1), r_diag = r_axis / 1.2, contact
    # radius 68 um: the spot reaches it at t = 7.8 s, between the rows at 7.5 and 8 s
    rows = []
    for t in np.arange(0, 8.51, 0.5):
        r = max(0.0, 10e-6 * (t - 1))
        rows.append(dict(time=float(t), A_dry=np.pi * r**2, r_cl_axis=r, r_cl_diagonal=r / 1.2,
                         contact_radius=68e-6))
    out = dg.dewetting_summary(rows, pillar_height=1e-6)
    assert out["t_nuc"] == 1.5 and out["t_edge"] == pytest.approx(7.8, rel=1e-12)
    assert out["anisotropy"]["20"] == pytest.approx(1.2) and out["anisotropy"]["60"] == pytest.approx(1.2)
    assert out["anisotropy"]["80"] is None and out["anisotropy"]["100"] is None
    assert list(out["anisotropy"]) == ["20", "40", "60", "80", "100"]
    none = dg.dewetting_summary([dict(time=0.0, A_dry=0.0, r_cl_axis=0.0, r_cl_diagonal=0.0, contact_radius=1e-5)],
                                1e-6)
    assert none["t_nuc"] is None and none["t_edge"] is None and set(none["anisotropy"].values()) == {None}


def test_a_partial_merge_is_a_merge_and_a_rewetting_is_not():
    # a jittered array's spot swallows half the cells that dried outside it (the dry area
    # outside falls from 5e-9 to 2.6e-9 m^2, the spot grows by that and more): a merge, which
    # a test asking the outside area to halve would miss; outside dry film lost without the
    # spot taking it (it rewetted), or a spot growing while outside cells nucleate, is not
    prev = dict(A_dry=5.5e-9, A_spot=0.5e-9)
    assert dg.merged(prev, dict(A_dry=5.7e-9, A_spot=3.1e-9))
    assert not dg.merged(prev, dict(A_dry=3.1e-9, A_spot=0.5e-9))
    assert not dg.merged(prev, dict(A_dry=6.5e-9, A_spot=0.9e-9))
    # a loss under a quarter (the line running over one small patch) does not change the shape
    assert not dg.merged(prev, dict(A_dry=5.5e-9, A_spot=1.4e-9))


def test_anisotropy_is_not_read_across_a_merge_with_dry_film_outside_the_spot():
    # the spot grows 2 um per row with r_diag = r_axis / 1.5 while a dry rim outside it grows;
    # between t = 5 and 6 s the spot swallows the rim and r_cl_axis jumps from 14 to 38 um
    rows = []
    for t in range(9):
        r = 4e-6 + 2e-6 * t if t <= 5 else 38e-6 + 1e-6 * (t - 6)
        spot = np.pi * r**2 / 1.5
        rim = 0.0 if t > 5 else 2e-10 * t
        rows.append(dict(time=float(t), A_dry=spot + rim, A_spot=spot, r_cl_axis=r, r_cl_diagonal=r / 1.5))
    assert not any(dg.merged(p, r) for p, r in zip(rows[:5], rows[1:6])) and dg.merged(rows[5], rows[6])
    out = dg.anisotropy(rows, 1e-6, levels=(10, 20, 39))
    # 10 um is crossed by the spot, 20 um by the merge; 39 um after it by the merged region
    assert out == {"10": pytest.approx(1.5), "20": None, "39": pytest.approx(1.5)}


@pytest.mark.parametrize("symmetry", ["none", "quarter"])
def test_spot_area_keeps_only_the_dry_region_connected_to_the_origin(symmetry):
    g = grid(128, symmetry)
    r = np.hypot(g.X, g.Y)
    h_star, rd, ring = 10e-9, 30e-6, (60e-6, 70e-6)
    h = np.where((r < rd) | ((r > ring[0]) & (r < ring[1])), h_star, 10 * h_star)
    row = dg.diagnostics_row(g, np.zeros_like(h), state(g, h), dry_threshold=2 * h_star)
    assert row["A_spot"] == pytest.approx(math.pi * rd**2, rel=0.02)
    assert row["A_dry"] == pytest.approx(math.pi * (rd**2 + ring[1] ** 2 - ring[0] ** 2), rel=0.02)
    # the ring alone (wet origin): no spot
    h_ring = np.where((r > ring[0]) & (r < ring[1]), h_star, 10 * h_star)
    assert dg.diagnostics_row(g, np.zeros_like(h), state(g, h_ring), dry_threshold=2 * h_star)["A_spot"] == 0


# ------------------------------------------------------------------ contact radius from q

@pytest.mark.parametrize("symmetry", ["none", "quarter"])
def test_contact_radius_is_read_from_outside_and_ignores_a_spike_or_dry_spot_at_the_origin(symmetry):
    # a Hertz contact of a ~ 80 um (E = 1.365 MPa, nu = 0.499, R = 1 mm, F = 1.2 mN)
    e_star = 1.365e6 / (1 - 0.499**2)
    a = ref.hertz_contact_radius(1.2e-3, 1e-3, e_star)
    p0 = ref.hertz_peak_pressure(a, 1e-3, e_star)
    g = FilmGrid(1.5 * a, 192, symmetry)                 # dx = a / 64
    r = np.hypot(g.X, g.Y)
    hertz = ref.hertz_pressure(r, p0, a)
    spiked = np.where(r < 3 * g.dx, 2 * p0, hertz)       # a spike of twice the peak at the origin
    # what the film pressure of a fresh dry spot looks like: the spike, then ~0 across the
    # spot (Pi carries the load there), the Hertz pressure outside it
    dry_spot = np.where((r >= 3 * g.dx) & (r < 15e-6), 1e-4 * p0, spiked)
    radii = [dg.contact_radius(g, q) for q in (hertz, spiked, dry_spot)]
    assert abs(radii[0] - a) < 2 * g.dx
    assert max(radii) - min(radii) < g.dx, radii
    # the dry-spot field does fool the first fall below 1% of the peak beyond it (the former
    # definition): it falls there at the spot's edge, not the contact's
    x, line = dg.axis_profile(g, dry_spot)
    k = int(np.argmax(line))
    assert x[k + np.flatnonzero(line[k:] < dg.CONTACT_EDGE_FRACTION * line[k])[0]] < 15e-6
    # diagnostics_row reads q, not p: p the dry-spot field, q the Hertz traction
    row = dg.diagnostics_row(g, np.zeros(g.shape),
                             FilmState(0.0, np.full(g.shape, 1e-7), dry_spot, np.zeros(g.shape), hertz, 0.0))
    assert row["contact_radius"] == radii[0]
    # q above the cut at the outer edge: NaN (domain too small)
    assert math.isnan(dg.contact_radius(g, ref.hertz_pressure(r, p0, 2 * g.half_width)))


# ------------------------------------------------- contact line on a pillar array with rings

PERIOD, R_P, H_P, EDGE = 25e-6, 3.5e-6, 1e-6, 2.5e-6
H_STAR, H_WET, RING = 50e-9, 300e-9, 1.5e-6
THRESHOLD = spinodal_thickness(H_STAR, 3, 2)             # 75 nm
# a pillar top is where z_topo > 1% h_p: out to R1 from the pillar's axis
R1 = scipy.optimize.brentq(lambda r: pillar_profile(r, R_P, H_P, EDGE) - 0.01 * H_P, R_P, R_P + EDGE)
D1 = math.sqrt(2) * PERIOD / 2                           # the first diagonal pillar's axis from the origin


def pillar_film(symmetry, spot, rings=True):
    """A 4 x 4 pillar array (0.625 um cells) and the film ``h``: ``H_STAR`` where ``spot(X, Y)``
    and on the pillar tops, ``H_WET`` elsewhere and (``rings``) in a wet ring of width ``RING``
    round every pillar top, where the elastomer tents over the pillar."""
    g = FilmGrid(50e-6, 160, symmetry)
    centres, radii, heights = jittered_square_array(PERIOD, 4, R_P, H_P)
    z = pillar_array(g.x, g.y, centres, radii, heights, EDGE)
    top = z > dg.PILLAR_TOP_FRACTION * z.max()
    d = np.min([np.hypot(g.X - cx, g.Y - cy) for cx, cy in centres], axis=0)
    h = np.where(spot(g.X, g.Y), H_STAR, H_WET)
    if rings:
        h[~top & (d < R1 + RING)] = H_WET
    h[top] = H_STAR
    return g, z, h


@pytest.mark.parametrize("symmetry", ["none", "quarter"])
def test_a_diamond_spot_that_has_gone_round_the_pillars_and_their_wet_rings(symmetry):
    c = 40e-6
    g, z, h = pillar_film(symmetry, lambda x, y: np.abs(x) + np.abs(y) < c)
    row = dg.diagnostics_row(g, z, FilmState(0.0, h, np.zeros_like(h), np.zeros_like(h), np.zeros_like(h), 0.0),
                             dry_threshold=THRESHOLD)
    # the axis samples are the row(s) at y = +-dx/2, where the diamond ends at x = c - dx/2
    assert row["r_cl_axis"] == pytest.approx(c - g.dx / 2, abs=g.dx)
    assert row["r_cl_diagonal"] == pytest.approx(c / math.sqrt(2), abs=math.sqrt(2) * g.dx)
    # beyond the far side of the first diagonal pillar's wet ring (23.8 um): not the ring's
    # inner edge (11.6 um), which the first wet point on the ray is
    assert row["r_cl_diagonal"] > D1 + R1 + RING
    assert row["r_cl_axis"] / row["r_cl_diagonal"] == pytest.approx(math.sqrt(2), rel=0.02)
    rows = [dict(time=0.0, A_dry=0.0, A_spot=0.0, r_cl_axis=0.0, r_cl_diagonal=0.0), dict(row, time=1.0)]
    assert dg.anisotropy(rows, H_P, levels=(39,))["39"] == pytest.approx(math.sqrt(2), rel=0.02)


@pytest.mark.parametrize("symmetry", ["none", "quarter"])
def test_a_round_spot_on_the_pillar_array_has_anisotropy_one(symmetry):
    rs = 30e-6                                           # round the first pillar, short of the next ones
    g, z, h = pillar_film(symmetry, lambda x, y: np.hypot(x, y) < rs)
    r_axis, r_diag = dg.contact_line_radii(g, h, z, THRESHOLD)
    assert r_axis == pytest.approx(rs, abs=g.dx) and r_diag == pytest.approx(rs, abs=math.sqrt(2) * g.dx)
    assert r_axis / r_diag == pytest.approx(1, abs=0.03)


@pytest.mark.parametrize("symmetry", ["none", "quarter"])
@pytest.mark.parametrize("rings", [True, False])
def test_a_spot_that_has_not_gone_round_the_first_diagonal_pillar_is_held_at_its_near_side(symmetry, rings):
    # a disc of 20 um reaches past the first diagonal pillar's axis (17.7 um) beside it, but
    # not its far side (23.8 um with the ring): on the diagonal the line is held at the inner
    # edge of the wet ring, or without rings at the near edge of the top (where z_topo rises
    # through 1% h_p)
    g, z, h = pillar_film(symmetry, lambda x, y: np.hypot(x, y) < 20e-6, rings)
    spot = dg.spot_mask(g, h, z, THRESHOLD)
    assert (spot & ((g.X + g.Y) / math.sqrt(2) > D1)).any(), "the spot does not reach beside the pillar"
    r_axis, r_diag = dg.contact_line_radii(g, h, z, THRESHOLD)
    held = D1 - R1 - (RING if rings else 0.0)
    assert r_diag == pytest.approx(held, abs=math.sqrt(2) * g.dx)
    assert r_axis == pytest.approx(20e-6, abs=g.dx)
