"""The paper's cases: their parameters, the reuse of finished runs, and (slow) the shape of the
dry spot on a sparse array."""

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
    (out / "config.toml").write_text(cfg.to_toml())
    (out / "summary.json").write_text(json.dumps({"status": "completed", "t_nuc": 0.1}))
    assert paper.run_case(cfg, out) == {"status": "completed", "t_nuc": 0.1}
    assert paper._completed(out, cfg.updated({"time": {"end": 1.0}})) is None
    (out / "summary.json").write_text(json.dumps({"status": "failed"}))
    assert paper._completed(out, cfg) is None


def test_case_names():
    assert [paper.case_name(p) for p in paper.PERIODS] == ["dp015", "dp020", "dp022", "dp025", "dp050", "dp100",
                                                         "flat"]
    assert set(paper.FIGURE_PERIODS) == {5, 7, 8}


def resolved_case(period, contact_radius=60e-6, contact_angle=20.0, dx=5e-6 / 3):
    """A paper case (material, array, p0 = 145 kPa, h* = 50 nm, the defect) that the grid
    resolves: the quick settings' dx = 1.67 um and s_p = 6.7 um (4 cells across the pillar
    edge) with theta = 20 deg (W = 1.33 mJ/m^2), so that the contact-line zone E* h*^2 / W =
    3.4 um spans 2.0 cells (theta = 30 deg gives 0.9); and a = 60 um, so that the spot crosses
    the first unit cell of d_p = 25 um well inside the contact. (A thicker precursor resolves the zone
    too, but h* = 100 nm puts the spinodal, 150 nm, above the film at the dimple's rim: a dry
    ring forms there and swallows the spot, measured on the flat substrate.)"""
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


# r_cl_axis / h_p at which the shape is measured: past the foot of the first diagonal pillar
# (its centre is 17.7 um from the origin, its smoothed edge starts at ~11 um) up to one period,
# before the rim of the dimple dries (measured on the flat substrate: a ring at r ~ a joins
# the spot when it reaches ~26 um, t = 2.9 s, and the spot jumps to 61 um)
DIAMOND_LEVELS = (15, 20, 25)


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
    # anisotropy would then be an interpolation across the jump, ~35 um): the rows bracketing
    # a level differ by less than 10 um along the axis (measured <= 5.8 um while it grows)
    axis = [r["r_cl_axis"] for r in summary.rows]
    for level in DIAMOND_LEVELS:
        k = next(i for i, r in enumerate(axis) if r >= level * h_p)
        assert axis[k] - axis[k - 1] < 10e-6, (level, axis[k - 1], axis[k])
    return anisotropy(summary.rows, h_p, levels=DIAMOND_LEVELS)


@pytest.mark.slow
def test_dry_spot_is_a_diamond_on_a_sparse_array_and_round_on_a_flat_substrate():
    """Paper Fig. 5 (d_p / h_p >= 25: diamond), on a resolved grid: at d_p = 25 um the contact
    line runs ahead along the axes (through the gaps between pillar rows) and stays behind on
    the diagonal, where the pillars pin it, at every size from 15 um to one period; the same
    contact on a flat substrate stays round (measured: 0.9997, 1.0011, 0.9969 at 15, 20, 25 um;
    1374 s on a machine at load 8). 1 is round, sqrt(2) a diamond with its corners on the axes.
    Larger sizes need a larger contact (a >= 125 um: 4x the cells)."""
    import concurrent.futures

    # the two runs in parallel: half the wall time on the CI's 2 cores
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        sparse, flat = pool.map(_shape, [25e-6, math.inf])
    assert all(sparse[str(level)] is not None for level in DIAMOND_LEVELS), sparse
    assert min(sparse.values()) > 1.1, sparse
    assert all(flat[str(level)] is not None for level in DIAMOND_LEVELS), flat
    assert max(abs(v - 1) for v in flat.values()) < 0.05, flat
