"""The paper's cases: their parameters, the reuse of finished runs, and (slow) the shape of the
dry spot on a sparse array and on a flat substrate, on a resolved grid."""

import json
import math

import pytest

from filmflow import paper


@pytest.mark.parametrize("quick", [True, False])
@pytest.mark.parametrize("period", paper.PERIODS)
def test_cases_keep_the_paper_material_array_and_contact_pressure(period, quick):
    cfg = paper.case_config(period, quick)
    assert cfg.elastomer.young == 1.365e6 and cfg.elastomer.poisson == 0.499 and cfg.liquid.viscosity == 0.2646
    assert cfg.hertz_peak_pressure == pytest.approx(145e3, rel=0.01)
    assert cfg.wetting.enabled and cfg.defect.enabled and (cfg.defect.x, cfg.defect.y) == (0.0, 0.0)
    assert cfg.hertz_contact_radius == pytest.approx(40e-6 if quick else 250e-6)
    if math.isfinite(period):
        s = cfg.substrate
        assert (s.period, s.pillar_radius, s.pillar_height) == (period, 3.5e-6, 1e-6)
        # the array covers the domain, with the origin at a unit-cell centre
        assert s.rows % 2 == 0 and s.rows * period >= 2 * cfg.domain.half_width - 1e-12
    else:
        assert cfg.substrate.flat
    assert cfg.domain.half_width > 1.5 * cfg.hertz_contact_radius


def test_a_completed_run_of_the_same_config_is_reused_and_another_is_not(tmp_path):
    cfg = paper.case_config(25e-6)
    out = tmp_path / "dp025"
    out.mkdir()
    done = json.loads(json.dumps({"status": "completed", "t_nuc": 0.1, "config": cfg.to_dict()}))
    (out / "summary.json").write_text(json.dumps(done))
    assert paper.run_case(cfg, out) == {**done, "reused": True}
    # another configuration is run afresh: here it fails at once (one fixed-point iteration,
    # no smaller step allowed), which shows that it ran
    other = cfg.updated({"solver": {"max_iterations": 1}, "time": {"dt_min": 1e-4}})
    failed = paper.run_case(other, out)
    assert failed["status"] == "failed" and "dt_min" in failed["message"] and not failed["reused"]


def test_figure_sweep_names_the_cases_by_period():
    sweep = paper.figure_sweep(paper.FIGURE_PERIODS[7])
    assert [c.name for c in sweep.cases] == [paper.case_name(p) for p in paper.PERIODS]
    assert all(c.config == paper.case_config(c.values["substrate.period"]) for c in sweep.cases)


def test_case_names():
    assert [paper.case_name(p) for p in paper.PERIODS] == ["dp015", "dp020", "dp022", "dp025", "dp050", "dp100",
                                                         "flat"]
    assert set(paper.FIGURE_PERIODS) == {5, 7, 8}


def resolved_case(period, contact_radius=60e-6, contact_angle=20.0, dx=5e-6 / 3):
    """A paper case (material, array, p0 = 145 kPa, h* = 50 nm, the defect) that the grid
    resolves: the quick settings' dx = 1.67 um and s_p = 6.7 um (4 cells across the pillar
    edge) with theta = 20 deg (W = 1.33 mJ/m^2), so that the contact-line zone E* h*^2 / W =
    3.4 um spans 2.0 cells (theta = 30 deg gives 0.9); a = 60 um. (A thicker precursor resolves
    the zone too, but h* = 100 nm puts the spinodal, 150 nm, above the film at the dimple's
    rim, which then dries early and swallows the spot: measured on the flat substrate.)"""
    base = paper.case_config(period, quick=True)
    radius = contact_radius / paper.CONTACT_OVER_RADIUS
    force = 4 * base.elastomer.contact_modulus * contact_radius**3 / (3 * radius)
    half_width, substrate = 1.6 * contact_radius, {}
    if math.isfinite(period):
        rows = max(2, 2 * math.ceil(half_width / period - 1e-9))
        half_width = max(half_width, rows * period / 2)
        substrate = {"rows": rows}
    return base.updated({"elastomer": {"radius": radius}, "load": {"force": force}, "substrate": substrate,
                         "domain": {"half_width": half_width, "cells": 2 * math.ceil(half_width / dx)},
                         "wetting": {"contact_angle": contact_angle}})


# r_cl_axis / h_p at which the shape is measured: the range where both runs grow without a
# jump (chosen from the measured runs): the spot has outgrown the defect (5 um), and a dry
# ring at the dimple's rim has not yet joined it (on the array the axis line, running through
# the gap channel, connects to that ring at 12 um, t = 1.8 s, and jumps to 59 um; on the flat
# substrate the join comes at 26 um)
SPOT_LEVELS = (8, 10, 12)


def _shape(period):
    from filmflow.coupling import build_model
    from filmflow.diagnostics import anisotropy
    from filmflow.driver import run

    cfg = resolved_case(period)
    assert cfg.warnings() == [], cfg.warnings()  # resolved: no contact-line-zone warning
    summary = run(build_model(cfg))
    assert summary.status == "completed", summary.message
    h_p = cfg.substrate.pillar_height
    # each level is crossed by the growing spot, not jumped over by a merging dry ring (the
    # anisotropy would then be an interpolation across a jump of ~40 um): the rows bracketing
    # a level differ by less than 5 um along the axis (measured <= 1.1 um)
    axis = [r["r_cl_axis"] for r in summary.rows]
    for level in SPOT_LEVELS:
        k = next(i for i, r in enumerate(axis) if r >= level * h_p)
        assert axis[k] - axis[k - 1] < 5e-6, (level, axis[k - 1], axis[k])
    return anisotropy(summary.rows, h_p, levels=SPOT_LEVELS)


@pytest.mark.slow
def test_dry_spot_runs_ahead_along_the_axes_of_an_array_and_stays_round_on_a_flat_substrate():
    """On a resolved grid, d_p = 25 um (paper: "essentially unhindered along the axes but
    slowed down along the main diagonal"): inside the first unit cell the contact line runs
    ahead along the axes, towards the gaps between the pillars, and lags on the diagonal,
    towards the first pillar; the same contact on a flat substrate stays round.

    Measured (2106 s and 1374 s of wall time at load 7-8 on 2 cores): r_cl_axis /
    r_cl_diagonal = 1.22, 1.42, 1.63 at r_cl_axis = 8, 10, 12 um on the array (the diagonal
    line moves from 6.5 to 7.4 um), 0.985, 0.990, 0.993 on the flat substrate. Not tested: the
    diamond of the paper's Fig. 5 beyond the first unit cell, r_cl over several periods; the
    dimple's rim dries first at a = 60 um, so it needs a >= 125 um (4x the cells)."""
    import concurrent.futures

    # the two runs in parallel: half the wall time on the CI's 2 cores
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        sparse, flat = pool.map(_shape, [25e-6, math.inf])
    assert all(sparse[str(level)] is not None for level in SPOT_LEVELS), sparse
    assert min(sparse.values()) > 1.1, sparse
    assert all(flat[str(level)] is not None for level in SPOT_LEVELS), flat
    assert max(abs(v - 1) for v in flat.values()) < 0.05, flat
