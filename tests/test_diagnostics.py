"""Diagnostics against fields with known integrals, radii and dry spots, on the full square
and on the quarter domain (which must agree)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.optimize

from elastic.topography import pillar_profile

from filmflow import diagnostics as dg
from filmflow.state import FilmState, StepResult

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
