"""The morphology map's cases and reductions."""

import math

import pytest

from elastic import reference as ref
from filmflow import morphology
from filmflow.paper import case_config


@pytest.mark.parametrize("pressure", [100e3, 210e3])
def test_a_case_keeps_the_contact_radius_and_has_the_asked_peak_pressure(pressure):
    base = case_config(25e-6, "medium")
    cfg = morphology.case(25e-6, pressure)
    e_star = cfg.elastomer.contact_modulus
    a0 = ref.hertz_contact_radius(base.load.force, base.elastomer.radius, e_star)
    a = ref.hertz_contact_radius(cfg.load.force, cfg.elastomer.radius, e_star)
    assert a == pytest.approx(a0, rel=1e-12)
    assert ref.hertz_peak_pressure(a, cfg.elastomer.radius, e_star) == pytest.approx(pressure, rel=1e-12)
    # the mean pressure carries the load: F = pi a^2 (2 p0 / 3)
    assert cfg.load.force == pytest.approx(math.pi * a**2 * 2 * pressure / 3, rel=1e-12)


@pytest.mark.parametrize("pressure", [0.0, -1.0, math.inf, math.nan])
def test_a_bad_pressure_is_refused_by_name(pressure):
    with pytest.raises(ValueError, match="pressure"):
        morphology.case(25e-6, pressure)


def _power_law_rows(beta, t_nuc=0.3, defect_radius=5e-6, a=80e-6):
    # a round spot, r = c (t - t_nuc)^beta, beyond the fit's range too (dry film counted outside
    # it would bend the fit), then a rim that dries by itself beyond a / 2 (outside the fit)
    rows = [dict(time=t, A_dry=0.0, r_cl_axis=0.0) for t in (0.0, 0.1, 0.2)]
    rows.append(dict(time=t_nuc, A_dry=1e-18, r_cl_axis=0.0))  # nucleation: the first dry cell
    for k in range(1, 80):
        tau = 0.05 * k
        r = 20e-6 * tau**beta
        rim = 1e-9 if r > a / 2 else 0.0
        rows.append(dict(time=t_nuc + tau, A_dry=math.pi * r * r + rim, r_cl_axis=r))
    return rows


@pytest.mark.parametrize("beta", [0.5, 1.5])
def test_the_growth_exponent_of_a_power_law_spot(beta):
    got = morphology.growth_exponent(_power_law_rows(beta), 5e-6, 80e-6)
    assert got == pytest.approx(beta, rel=1e-9)


def test_no_growth_exponent_without_a_spot():
    rows = [dict(time=t, A_dry=0.0, r_cl_axis=0.0) for t in (0.0, 0.1, 0.2)]
    assert morphology.growth_exponent(rows, 5e-6, 80e-6) is None


def test_the_sweep_runs_the_paper_pressure_first():
    sw = morphology.sweep(periods=(15e-6, 50e-6), pressures=(100e3, 145e3, 210e3))
    assert [c.name for c in sw.cases[:2]] == ["dp015_p145", "dp050_p145"]
    assert len(sw.cases) == 6 and len({c.name for c in sw.cases}) == 6


def test_the_shape_of_a_growing_diamond_and_of_a_merge():
    # a diamond with its corners on the axes: r_cl_diagonal = r_cl_axis / sqrt(2), growing
    grow = [dict(time=0.1 * k, r_cl_axis=5e-6 * k, r_cl_diagonal=5e-6 * k / math.sqrt(2),
                 A_dry=1e-10 * k, A_spot=1e-10 * k) for k in range(1, 20)]
    ratio, joined = morphology.shape_at(grow, 40e-6)
    assert ratio == pytest.approx(math.sqrt(2), rel=1e-12) and not joined
    # the spot (12 um) joins a dry cell outside it and jumps to 45 um on the axis
    merge = [dict(time=0.0, r_cl_axis=12e-6, r_cl_diagonal=8e-6, A_dry=3e-10, A_spot=1e-10),
             dict(time=0.1, r_cl_axis=45e-6, r_cl_diagonal=15e-6, A_dry=4e-10, A_spot=4e-10)]
    ratio, joined = morphology.shape_at(merge, 40e-6)
    assert ratio == pytest.approx(3.0) and joined
    assert morphology.shape_at(merge, 50e-6) == (None, False)


def test_the_map_is_rebuilt_from_committed_records(tmp_path):
    # a recorded case (its rows, configuration and summary, as record_case writes them) gives
    # the map's row: the asked pressure and period, the power law's exponent, the critical forces
    import json

    from filmflow.sweep import write_table

    cfg = morphology.case(25e-6, 210e3)
    rows = [dict(r, r_cl_diagonal=r["r_cl_axis"], A_spot=r["A_dry"]) for r in _power_law_rows(1.5)]
    write_table(rows, tmp_path / "dp025_p210.csv")
    (tmp_path / "dp025_p210.toml").write_text(cfg.to_toml())
    (tmp_path / "dp025_p210.json").write_text(json.dumps({"status": "completed", "t_edge": 1.2, "steps": 80}))
    (row,) = morphology.table(tmp_path)
    assert row["case"] == "dp025_p210" and row["status"] == "completed"
    assert row["pressure"] == pytest.approx(210e3, rel=1e-9) and row["period"] == 25e-6
    assert row["growth_exponent"] == pytest.approx(1.5, rel=1e-9)
    assert row["anisotropy_40"] == pytest.approx(1.0) and row["merged_40"] == 0
    # F_p at the mean pressure 2 p0 / 3; the cell first touches the base plane (F1), then merges (F2)
    assert row["F_p"] == pytest.approx(2 * 210e3 / 3 * (25e-6) ** 2, rel=1e-9)
    assert 0 < row["F1"] < row["F2"]
    assert (tmp_path / "morphology.csv").exists()
    assert morphology.read(tmp_path / "morphology.csv")[0]["case"] == "dp025_p210"
    # the figure draws every pressure's row, a missing quantity (None) left out, not an error
    missing = dict(row, pressure=145e3, growth_exponent=None, anisotropy_20=None, F_p_over_F2=None)
    (path,) = morphology.figure([row, missing], tmp_path / "morphology.png")
    assert path.stat().st_size > 0


def test_a_recorded_sweep_keeps_each_case_rows_configuration_and_fields(tmp_path):
    # the real model on a local cluster of one worker: a study's record of a case is its every
    # accepted step and its configuration, and (with fields) a reduced record that reads as a run
    from test_run_api import TINY

    from filmflow.config import Config
    from filmflow.io import open_run
    from filmflow.sweep import Case, Sweep

    cfg = TINY.updated({"time": {"end": 4e-4, "dt_min": 1e-4}, "output": {"every": 1}})
    sw = Sweep((Case("tiny", {}, cfg),), (), "zip", {})
    records = morphology.run_recorded(sw, tmp_path / "out", workers=1, log=lambda line: None, fields=True)
    assert records == tmp_path / "out" / "records"
    run = open_run(tmp_path / "out" / "tiny")
    rows = morphology.read(records / "tiny.csv")
    assert [r["time"] for r in rows] == pytest.approx(list(run["time"].values), rel=1e-12)
    assert Config.from_toml(records / "tiny.toml") == Config.from_toml(tmp_path / "out" / "tiny" / "config.toml")
    reduced = open_run(records / "tiny_fields")
    assert reduced.sizes["time"] == run.sizes["time"] and "h" in reduced
