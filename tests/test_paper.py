"""The paper's cases: their parameters, the reuse of finished runs, and (slow) the shape of the
dry spot on a sparse array."""

import json
import math

import pytest

from filmflow import paper
from filmflow.config import Config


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


@pytest.mark.slow
def test_dry_spot_on_a_sparse_array_is_diamond_shaped(tmp_path):
    """d_p = 50 um (quick settings): once the spot has left its unit cell the contact line runs
    ahead along the axes (through the gaps between pillars) and stays behind on the diagonal,
    where it is pinned at the pillar: r_cl_axis / r_cl_diagonal well above 1."""
    summary = paper.run_case(paper.case_config(50e-6), tmp_path / "dp050")
    assert summary["status"] == "completed" and summary["t_nuc"] is not None
    assert summary["anisotropy"]["40"] > 1.2
    cfg = Config.from_toml(tmp_path / "dp050" / "config.toml")
    assert cfg == paper.case_config(50e-6)
