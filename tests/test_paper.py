"""The paper's cases: their parameters, the reuse of finished runs, and (slow) the shape of the
dry spot on a sparse array and on a flat substrate, on a resolved grid."""

import json
import math

import pytest

from filmflow import paper


@pytest.mark.parametrize("setting", ["small", "medium", "full"])
@pytest.mark.parametrize("period", paper.PERIODS)
def test_cases_keep_the_paper_material_array_and_contact_pressure(period, setting):
    cfg = paper.case_config(period, setting)
    assert cfg.elastomer.young == 1.365e6 and cfg.elastomer.poisson == 0.499 and cfg.liquid.viscosity == 0.2646
    assert cfg.hertz_peak_pressure == pytest.approx(145e3, rel=0.01)
    assert cfg.wetting.enabled and cfg.defect.enabled and (cfg.defect.x, cfg.defect.y) == (0.0, 0.0)
    assert cfg.hertz_contact_radius == pytest.approx({"small": 40e-6, "medium": 80e-6, "full": 250e-6}[setting])
    # resolved: the pillar edge (the paper's 2.5 um) over 4 cells and the contact-line zone
    # E* h*^2 / W over 2 cells, so no ResolutionWarning
    assert cfg.warnings() == []
    if math.isfinite(period):
        s = cfg.substrate
        assert (s.period, s.pillar_radius, s.pillar_height, s.edge_width) == (period, 3.5e-6, 1e-6, 2.5e-6)
        assert s.rows % 2 == 0  # the origin at a unit-cell centre
        if setting == "full":
            # the array ends inside the contact (<= 0.5 a) and holds the spot to the paper's last
            # Fig. 5 moment, r_cl = 100 h_p = 0.4 a
            a = cfg.hertz_contact_radius
            assert s.rows * period / 2 <= 0.5 * a * (1 + 1e-9)
            assert s.rows * period / 2 >= 0.4 * a * (1 - 1e-9)
        else:
            # the array covers the domain
            assert s.rows * period >= 2 * cfg.domain.half_width - 1e-12
    else:
        assert cfg.substrate.flat
    assert cfg.domain.half_width > 1.5 * cfg.hertz_contact_radius


def test_an_unknown_setting_is_refused_by_name():
    with pytest.raises(ValueError, match=r"setting must be one of \['full', 'medium', 'small'\].*'quick'"):
        paper.case_config(25e-6, "quick")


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


# r_cl_axis / h_p at which the shape is measured: the spot has outgrown the defect (5 um) and the
# first unit cell's pillars hold its diagonal (d_p / sqrt(2) - r_p = 14 um from the centre at
# d_p = 25 um); on the small contact (a = 40 um) its dimple's rim dries by itself and the spot
# joins that dry ring later (r_cl_axis 22 -> 39 um at t = 0.52 s on the array)
SPOT_LEVELS = (10, 12, 15)


def _shape(period):
    from filmflow.coupling import CoupledFilm
    from filmflow.diagnostics import anisotropy
    from filmflow.driver import run

    cfg = paper.case_config(period, "small")
    summary = run(CoupledFilm.from_config(cfg))
    assert summary.status == "completed", summary.message
    # None for a level the spot jumped over by merging with the dry rim (diagnostics.merged)
    return anisotropy(summary.rows, cfg.substrate.pillar_height, levels=SPOT_LEVELS)


@pytest.mark.slow
def test_dry_spot_runs_ahead_along_the_axes_of_an_array_and_stays_round_on_a_flat_substrate():
    """The small paper setting (a = 40 um at the paper's resolution), d_p = 25 um (paper:
    "essentially unhindered along the axes but slowed down along the main diagonal"): inside
    the first unit cell the contact line runs ahead along the axes, towards the gaps between
    the pillars, and lags on the diagonal, towards the first pillar; the same contact on a flat
    substrate stays round.

    Measured with the former isotherm (3, 2) (commit 58eba74, 290 s and 121 s beside other
    jobs): r_cl_axis / r_cl_diagonal = 1.28, 1.44, 1.70 at r_cl_axis = 10, 12, 15 um on the array,
    1.00 on the flat substrate. With the chosen (4, 3) it passes (257 s beside a paper-scale run);
    its ratios were not recorded.
    Not tested: the diamond of the paper's Fig. 5 beyond the first unit cell (the spot joins
    the contact's dried rim at r_cl_axis = 22 um on the array, 20 um on flat)."""
    import concurrent.futures

    # the two runs in parallel: half the wall time on the CI's 2 cores
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as pool:
        sparse, flat = pool.map(_shape, [25e-6, math.inf])
    assert all(sparse[str(level)] is not None for level in SPOT_LEVELS), sparse
    # ahead along the axes, and more so as the diagonal is held by the first pillar
    values = [sparse[str(level)] for level in SPOT_LEVELS]
    assert min(values) > 1.2 and values == sorted(values), sparse
    assert all(flat[str(level)] is not None for level in SPOT_LEVELS), flat
    assert max(abs(v - 1) for v in flat.values()) < 0.05, flat
