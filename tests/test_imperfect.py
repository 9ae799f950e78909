"""The imperfect-array study's cases and reductions."""

import json
import math

import numpy as np
import pytest

from elastic import topography as topo
from filmflow import imperfect, morphology
from filmflow.sweep import write_table


@pytest.mark.parametrize("period", imperfect.PERIODS)
def test_a_case_is_the_map_case_on_the_full_plane_with_each_pillar_jittered_within_its_bounds(period):
    cfg = imperfect.case(period, 0.1, seed=2)
    base = morphology.case(period, imperfect.PRESSURE)
    assert cfg.domain.symmetry == "none" and cfg.domain.cells == base.domain.cells
    assert (cfg.load.force, cfg.elastomer.radius) == (base.load.force, base.elastomer.radius)
    sub = cfg.substrate
    centres, radii, heights = topo.jittered_square_array(
        sub.period, sub.rows, sub.pillar_radius, sub.pillar_height, sub.jitter_position, sub.jitter_radius,
        sub.jitter_height, sub.seed)
    lattice = topo.square_array_centres(sub.period, sub.rows)
    shift = np.abs(centres - lattice)
    # uniform draws fill their bounds: the largest shift is near the bound, none beyond it
    assert shift.max() <= 0.1 * period and shift.max() > 0.09 * period
    assert np.abs(radii - sub.pillar_radius).max() <= 0.1 * sub.pillar_radius
    assert np.abs(heights - sub.pillar_height).max() <= 0.1 * sub.pillar_height
    other = topo.jittered_square_array(sub.period, sub.rows, sub.pillar_radius, sub.pillar_height,
                                       sub.jitter_position, sub.jitter_radius, sub.jitter_height, 3)[0]
    assert not np.allclose(other, centres)


@pytest.mark.parametrize("amplitude", [-0.1, 1.0, math.nan])
def test_a_bad_amplitude_is_refused_by_name(amplitude):
    with pytest.raises(ValueError, match="amplitude"):
        imperfect.case(15e-6, amplitude, 1)


def test_the_sweep_runs_the_larger_amplitude_on_both_periods_first():
    sw = imperfect.sweep()
    assert [c.name for c in sw.cases[:2]] == ["dp015_p145_j10_s1", "dp050_p145_j10_s1"]
    assert len({c.name for c in sw.cases}) == len(imperfect.PERIODS) * len(imperfect.AMPLITUDES) * len(imperfect.SEEDS)


def _grid(n=201, half=50e-6):
    x = (np.arange(n) + 0.5) / n * 2 * half - half
    return x, x


def test_the_extents_of_a_diamond_and_of_a_disc():
    x, y = _grid()
    X, Y = np.meshgrid(x, y, indexing="ij")
    dx = x[1] - x[0]
    # a diamond with its corners on the axes: extent L on the axes, L / sqrt(2) on the diagonals
    L = 30e-6
    ext = imperfect.spot_extents(x, y, np.abs(X) + np.abs(Y) < L)
    assert ext[0::2] == pytest.approx(np.full(4, L), abs=dx)
    assert ext[1::2] == pytest.approx(np.full(4, L / math.sqrt(2)), abs=dx)
    # a disc shifted along +x: longer on +x than on -x, by twice the shift
    ext = imperfect.spot_extents(x, y, (X - 5e-6) ** 2 + Y**2 < L**2)
    assert ext[0] - ext[4] == pytest.approx(10e-6, abs=2 * dx)
    assert ext[2] == pytest.approx(ext[6], abs=dx)
    # dry film beyond a wet gap on the ray is not the spot's
    ring = np.hypot(X, Y)
    ext = imperfect.spot_extents(x, y, (ring < 10e-6) | ((ring > 20e-6) & (ring < 30e-6)))
    assert ext == pytest.approx(np.full(8, 10e-6), abs=dx)


def _record(directory, name, config, beta):
    rows = []
    for k in range(80):
        t = 0.3 + 0.05 * k
        r = 0.0 if k == 0 else 20e-6 * (0.05 * k) ** beta
        rows.append(dict(time=t, A_dry=math.pi * r * r if k else 1e-18, r_cl_axis=r, r_cl_diagonal=r,
                         A_spot=math.pi * r * r))
    write_table([dict(time=0.0, A_dry=0.0, r_cl_axis=0.0, r_cl_diagonal=0.0, A_spot=0.0), *rows],
                directory / f"{name}.csv")
    (directory / f"{name}.toml").write_text(config.to_toml())
    (directory / f"{name}.json").write_text(json.dumps({"status": "completed", "t_edge": 2.0, "steps": 80}))


def test_the_table_joins_the_jittered_records_and_the_perfect_array(tmp_path):
    rec, perfect = tmp_path / "imperfect", tmp_path / "morphology"
    rec.mkdir(), perfect.mkdir()
    _record(rec, "dp050_p145_j10_s2", imperfect.case(50e-6, 0.1, 2), beta=0.8)
    _record(perfect, "dp050_p145", morphology.case(50e-6, 145e3), beta=1.2)
    _record(perfect, "dp025_p145", morphology.case(25e-6, 145e3), beta=1.2)  # another period: not joined
    rows = imperfect.table(rec, perfect)
    assert [(r["case"], r["amplitude"], r["seed"]) for r in rows] == [("dp050_p145", 0.0, 0),
                                                                     ("dp050_p145_j10_s2", pytest.approx(0.1), 2)]
    assert [r["growth_exponent"] for r in rows] == pytest.approx([1.2, 0.8], rel=1e-9)
    # the first dry cell (here outside the spot) and the spot's own first row
    assert [(r["t_nuc"], r["t_spot"]) for r in rows] == [(0.3, 0.35)] * 2
    assert (rec / "imperfect.csv").exists()
    (path,) = imperfect.figure(rows, tmp_path / "imperfect.png")
    assert path.stat().st_size > 0


def test_the_perfect_array_full_plane_spot_has_the_square_symmetry_the_jittered_one_breaks():
    # committed records of the 80 um case on the 25 um array, both solved on the full plane:
    # the perfect array's spot reaches equally far along the four half-axes and the four
    # half-diagonals; the array with pillars moved by up to 2 um does not
    import pathlib

    records = pathlib.Path(__file__).parents[1] / "docs" / "records" / "medium"
    cell = 2 * 0.625e-6  # the records' coarsened cell
    _, ext = imperfect.extents_at(records / "dp025_rows4_plane", 40e-6)
    assert np.ptp(ext[0::2]) <= cell and np.ptp(ext[1::2]) <= cell
    assert ext[0] >= 40e-6
    _, ext = imperfect.extents_at(records / "dp025_rows4_plane_jitter2um", 40e-6)
    assert np.ptp(ext[0::2]) > 10 * cell


def test_a_recorded_case_row_reads_the_spread_of_the_spot_from_its_fields(tmp_path):
    import pathlib
    import shutil

    records = pathlib.Path(__file__).parents[1] / "docs" / "records" / "medium"
    spread = {}
    for name in ("dp025_rows4_plane", "dp025_rows4_plane_jitter2um"):
        morphology.record_case(records / name, tmp_path, name)
        shutil.copytree(records / name, tmp_path / f"{name}_fields")
        row = imperfect.case_row(tmp_path, name)
        spread[name] = row["rays_spread_40"]
        assert row["rays_anisotropy_40"] > 0
    assert spread["dp025_rows4_plane"] < 0.05 < 0.5 < spread["dp025_rows4_plane_jitter2um"]
    assert imperfect.case_row(tmp_path, "dp025_rows4_plane_jitter2um")["amplitude"] == pytest.approx(0.08)


def test_the_shapes_are_drawn_from_the_records_fields(tmp_path):
    import pathlib
    import shutil

    records = pathlib.Path(__file__).parents[1] / "docs" / "records" / "medium"
    name = "dp025_rows4_plane_jitter2um"
    morphology.record_case(records / name, tmp_path, name)
    shutil.copytree(records / name, tmp_path / f"{name}_fields")
    (path,) = imperfect.shapes(tmp_path, [name], tmp_path / "shapes.png")
    assert path == tmp_path / "shapes.png" and path.stat().st_size > 0
    assert not (tmp_path / "figure5.png").exists()
