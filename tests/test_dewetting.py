"""Dewetting under the soft sphere: nucleation at the chemical defect, the shape of the dry spot
and its growth (docs/model.md sections 3, 7), on :func:`filmflow.paper.small_flat_case` (the demo's
contact, a = 35 um at p0 = 145 kPa, h* = 50 nm, a 6 um defect of theta_d = 90 deg).

Resolved: at the default 160 cells (dx = 0.75 um) the contact-line zone E* h*^2 / W = 1.54 um
spans 2.05 cells and no ResolutionWarning is raised (the tests below would show one). The
growth rate is claimed by the refinement test (marked slow): 160 -> 320 cells.
(At 64 cells, 0.82 cells across the zone, the grid pinned the contact line: 64 and 128 cells
differed by 4-12% in sqrt(A_spot).)"""

import math

import numpy as np
import pytest

from filmflow.coupling import CoupledFilm
from filmflow.diagnostics import dry_mask, dry_threshold
from filmflow.driver import run
from filmflow.paper import small_flat_case
from conftest import assert_film_equilibrium

FLAT = small_flat_case()
DEFECT_RADIUS, DEFECT_EDGE = FLAT.defect.radius, FLAT.defect.edge_width


class MemoryWriter:
    """Keeps every state in memory (the driver's writer interface)."""

    def __init__(self):
        self.states = []

    def set_geometry(self, grid, topography):
        pass

    def write_step(self, row):
        pass

    def write_snapshot(self, state, index):
        self.states.append(state)
        return index

    def write_summary(self, summary):
        self.summary = summary


def simulate(changes):
    cfg = FLAT.updated({"output": {"every": 1}, **changes})
    model = CoupledFilm.from_config(cfg)
    writer = MemoryWriter()
    summary = run(model, writer)
    assert summary.status == "completed", summary.message
    return model, summary.rows, writer.states


@pytest.fixture(scope="module")
def flat():
    return simulate({})


def test_dry_spot_nucleates_at_the_defect_and_nowhere_else(flat):
    model, rows, states = flat
    threshold = dry_threshold(model.config)
    k = next(i for i, r in enumerate(rows) if r["A_dry"] > 0)
    t_nuc = rows[k]["time"]
    dry = dry_mask(states[k].h, model.topography, threshold)
    r = np.hypot(model.grid.X, model.grid.Y)
    assert r[dry].max() <= DEFECT_RADIUS + DEFECT_EDGE / 2 + model.grid.dx
    # the same contact without the defect: still wet everywhere three times later (it dries
    # eventually, at the rim of its dimple, where the film is thinnest)
    _, twin_rows, _ = simulate({"defect": {"enabled": False}, "time": {"end": 3 * t_nuc}})
    assert max(row["A_dry"] for row in twin_rows) == 0


def test_dry_spot_on_a_flat_substrate_stays_round(flat):
    _, rows, _ = flat
    grown = [r for r in rows if r["r_cl_axis"] >= DEFECT_RADIUS + DEFECT_EDGE]
    assert len(grown) >= 3, "the spot did not outgrow the defect"
    ratios = np.array([r["r_cl_axis"] / r["r_cl_diagonal"] for r in grown])
    assert np.abs(ratios - 1).max() < 0.03, ratios


def test_dry_area_never_decreases_under_constant_load(flat):
    _, rows, _ = flat
    a_dry = np.array([r["A_dry"] for r in rows])
    a_spot = np.array([r["A_spot"] for r in rows])
    assert a_dry[-1] > 0 and a_spot[-1] > math.pi * DEFECT_RADIUS**2
    assert (np.diff(a_dry) >= 0).all() and (np.diff(a_spot) >= 0).all()

def test_elastomer_stays_in_equilibrium_through_nucleation_and_growth(flat):
    model, rows, states = flat
    k = next(i for i, r in enumerate(rows) if r["A_dry"] > 0)
    for state in (states[k - 1], states[k], states[-1]):
        assert_film_equilibrium(model, state)


def test_full_plane_keeps_the_mirror_symmetry_of_a_symmetric_case():
    # the fixed point to 1e-6: the mirror error is the fixed point's (4.7e-6 at its default 1e-4)
    model, rows, states = simulate({"domain": {"cells": 32, "symmetry": "none"}, "time": {"end": 0.15},
                                    "solver": {"tolerance": 1e-6}})
    assert rows[-1]["A_dry"] > 0, "no dry spot: the test would not see the dewetting phase"
    h = states[-1].h
    for mirrored in (h[::-1, :], h[:, ::-1], h.T):
        assert np.abs(mirrored / h - 1).max() < 1e-6


@pytest.mark.slow
def test_dry_spot_growth_converges_under_grid_refinement(flat):
    """160 -> 320 cells (dx = 0.75 -> 0.375 um, 2.05 -> 4.1 cells across the contact-line zone):
    sqrt(A_spot)(t) agrees within 1.5% from t = 0.2 s (the spot twice the defect's area) to 0.6 s,
    and t_nuc within 2%. Measured: <= 0.6% (1.5% at 0.1 s, where the spot still has the defect's
    size); t_nuc 0.03832 / 0.03823 s. The under-resolved pair 64 -> 128 differed by 4-12%."""
    _, coarse_rows, _ = flat
    _, fine_rows, _ = simulate({"domain": {"cells": 320}})
    times = np.array([0.2, 0.3, 0.4, 0.5, 0.6])

    def spot(rows):
        return np.interp(times, [r["time"] for r in rows], np.sqrt([r["A_spot"] for r in rows]))

    def t_nuc(rows):
        return next(r["time"] for r in rows if r["A_dry"] > 0)

    assert np.abs(spot(coarse_rows) / spot(fine_rows) - 1).max() < 0.015
    assert t_nuc(coarse_rows) == pytest.approx(t_nuc(fine_rows), rel=0.02)


def test_plane_code_agrees_with_the_axisymmetric_solver(flat):
    """The same flat case on rings (filmflow.axisymmetric: the ring-load kernel instead of the
    zero-padded FFT, Newton on the dense Jacobian instead of the fixed point, a disc of radius L
    instead of the square): the squeeze before nucleation (h_center within 3% at 5-30 ms), t_nuc
    within 5% and sqrt(A_spot)(t) within 3% at 0.2-0.6 s. Measured: h_center <= 1.3%, t_nuc
    0.0383 s (plane) / 0.0371 s (rings), sqrt(A_spot) <= 1.5%; the plane code's own grid
    error on sqrt(A_spot) is 0.6% (the refinement test below), the rest is the square's
    corners and its open boundary against the disc's."""
    from filmflow.api import model_for

    _, rows, _ = flat
    axi = run(model_for(FLAT.updated({"domain": {"symmetry": "axisymmetric"}})))
    assert axi.status == "completed", axi.message

    def at(rows, key, times, f=lambda v: v):
        return np.interp(times, [r["time"] for r in rows], f(np.array([r[key] for r in rows])))

    early = np.array([0.005, 0.01, 0.02, 0.03])
    assert np.abs(at(rows, "h_center", early) / at(axi.rows, "h_center", early) - 1).max() < 0.03
    assert axi.dewetting["t_nuc"] == pytest.approx(next(r["time"] for r in rows if r["A_dry"] > 0), rel=0.05)
    late = np.array([0.2, 0.3, 0.4, 0.5, 0.6])
    plane, rings = at(rows, "A_spot", late, np.sqrt), at(axi.rows, "A_spot", late, np.sqrt)
    assert np.abs(plane / rings - 1).max() < 0.03, plane / rings
