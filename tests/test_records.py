"""Reduced records (filmflow.records): every diagnostics row kept, the fields at the moments the
figures use, cell averages that keep the film volume; read back as a run."""

import json

import numpy as np
import pytest

import filmflow
from filmflow.io import snapshots
from filmflow.paper import small_flat_case
from filmflow.records import reduce_run


@pytest.fixture(scope="module")
def axisymmetric_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("axi") / "run"
    cfg = small_flat_case(cells=160, end=0.4).updated({"domain": {"symmetry": "axisymmetric"},
                                                        "output": {"every": 1}})
    filmflow.run(cfg, out=out, progress=False)
    return out


def test_record_keeps_every_row_and_the_figure_snapshots(axisymmetric_run, tmp_path):
    reduce_run(axisymmetric_run, tmp_path / "rec", levels=(2, 5, 8), coarsen=1, pillar_height=1e-6)
    full, rec = filmflow.open_run(axisymmetric_run), filmflow.open_run(tmp_path / "rec")
    for name in ("time", "A_spot", "r_cl_axis", "contact_radius", "volume", "fixed_point_iterations"):
        assert np.array_equal(full[name].values, rec[name].values), name
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    t_nuc = summary["t_nuc"]
    kept = snapshots(rec)
    times, r_axis = kept.time.values, kept.r_cl_axis.values
    # the last state before nucleation, the first at each level, the start and the end
    before = full.time.values[full.time.values < t_nuc][-1]
    assert before in times and full.time.values[0] in times and full.time.values[-1] in times
    for level in (2, 5, 8):
        first = full.time.values[np.flatnonzero(full.r_cl_axis.values >= level * 1e-6)[0]]
        assert first in times
    assert len(times) <= 6
    for k in range(len(times)):
        exact = full.sel(time=times[k])
        assert np.allclose(kept.h.values[k], exact.h.values, rtol=1e-6)
        assert np.all(np.isnan(kept.q.values[k]))
    assert r_axis.max() >= 8e-6


def test_cell_averages_keep_the_film_volume(tmp_path):
    cfg = filmflow.Config.from_dict({"domain": {"cells": 32, "symmetry": "quarter"}, "time": {"end": 2e-3},
                                     "output": {"every": 2}})
    filmflow.run(cfg, out=tmp_path / "run", progress=False)
    reduce_run(tmp_path / "run", tmp_path / "rec", coarsen=2)
    full, rec = filmflow.open_run(tmp_path / "run"), filmflow.open_run(tmp_path / "rec")
    last_full, last_rec = snapshots(full).isel(time=-1), snapshots(rec).isel(time=-1)
    dx_full = float(full.x[1] - full.x[0])
    dx_rec = float(rec.x[1] - rec.x[0])
    assert dx_rec == pytest.approx(2 * dx_full)
    v_full = float(last_full.h.sum()) * dx_full**2
    v_rec = float(last_rec.h.sum()) * dx_rec**2
    assert v_rec == pytest.approx(v_full, rel=1e-6)
    assert rec.sizes["x"] == full.sizes["x"] // 2


def test_bad_coarsening_is_refused(axisymmetric_run, tmp_path):
    with pytest.raises(ValueError, match="coarsen"):
        reduce_run(axisymmetric_run, tmp_path / "rec", coarsen=0)
