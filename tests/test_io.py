"""Run output: config.toml, diagnostics.csv flushed row by row, NetCDF snapshots that read
back with scipy (and xarray when it is installed)."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.io

from filmflow.config import Config, load_config
from filmflow.diagnostics import COLUMNS
from filmflow.io import RunWriter, list_snapshots, read_diagnostics, read_snapshot
from filmflow.state import FilmState


def fields(nx=6, ny=4, time=0.25):
    rng = np.random.default_rng(4)
    a = [rng.random((nx, ny)) for _ in range(4)]
    return FilmState(time, a[0] * 1e-7, a[1] * 1e5, a[2] * 1e-6, a[3] * 1e5, apex=-3e-5)


def geometry(nx=6, ny=4):
    x = (np.arange(nx) + 0.5) * 1e-6
    y = (np.arange(ny) + 0.5) * 2e-6
    return SimpleNamespace(x=x, y=y), np.outer(x, y)


def row(t):
    r = {c: float(i) * t for i, c in enumerate(COLUMNS)}
    r["fixed_point_iterations"] = 7
    r["contact_radius"] = math.nan
    return r


def test_config_and_diagnostics_are_on_disk_before_close(tmp_path):
    cfg = Config().updated({"domain": {"cells": 64}})
    w = RunWriter(tmp_path / "run", cfg)
    assert load_config(tmp_path / "run" / "config.toml") == cfg
    w.write_step(row(1.0))
    w.write_step(row(2.0))
    # flushed: readable while the writer is still open (a killed run keeps its rows)
    d = read_diagnostics(tmp_path / "run")
    assert list(d) == list(COLUMNS)
    volume = float(COLUMNS.index("volume"))
    assert d["time"].tolist() == [0.0, 0.0] and d["volume"].tolist() == [volume, 2 * volume]
    assert d["fixed_point_iterations"].tolist() == [7, 7] and np.isnan(d["contact_radius"]).all()
    header = (tmp_path / "run" / "diagnostics.csv").read_text().splitlines()[0]
    assert header == ",".join(COLUMNS)
    w.close()


def test_snapshot_reads_back_with_scipy_units_and_time(tmp_path):
    grid, topo = geometry()
    s = fields()
    with RunWriter(tmp_path, Config()) as w:
        w.set_geometry(grid, topo)
        path = w.write_snapshot(s, 12)
    assert path.name == "snapshot_000012.nc" and list_snapshots(tmp_path) == [path]
    assert not list(tmp_path.glob("snapshots/*.part"))
    back = read_snapshot(path)
    for name in ("h", "p", "w", "q"):
        np.testing.assert_array_equal(back[name], getattr(s, name))
    np.testing.assert_array_equal(back["topography"], topo)
    np.testing.assert_array_equal(back["x"], grid.x)
    assert (back["time"], back["apex"], back["step"]) == (0.25, -3e-5, 12)
    with scipy.io.netcdf_file(path, "r", mmap=False) as f:
        assert f.variables["h"].dimensions == ("x", "y")
        assert f.variables["p"].units == b"Pa" and f.variables["x"].units == b"m"
        assert b"film thickness" in f.variables["h"].long_name


def test_snapshot_opens_in_xarray(tmp_path):
    import xarray as xr  # in the test extra: this test must run, not skip
    grid, topo = geometry()
    with RunWriter(tmp_path, Config()) as w:
        w.set_geometry(grid, topo)
        path = w.write_snapshot(fields(), 3)
    ds = xr.open_dataset(path)
    assert ds["h"].dims == ("x", "y") and ds.attrs["time"] == 0.25
    # the same numbers and units as the writer was given
    assert np.array_equal(ds["h"].values, read_snapshot(path)["h"]) and ds["h"].attrs["units"] == "m"
    ds.close()


def test_existing_run_is_refused_unless_overwrite(tmp_path):
    grid, topo = geometry()
    with RunWriter(tmp_path, Config()) as w:
        w.set_geometry(grid, topo)
        w.write_snapshot(fields(), 1)
        w.write_step(row(1.0))
    with pytest.raises(ValueError, match="already holds a run"):
        RunWriter(tmp_path, Config())
    with RunWriter(tmp_path, Config(), overwrite=True) as w:
        w.write_summary({"status": "completed"})
    assert list_snapshots(tmp_path) == []
    assert (tmp_path / "diagnostics.csv").read_text().count("\n") == 1
    assert json.loads((tmp_path / "summary.json").read_text()) == {"status": "completed"}


def test_snapshot_without_geometry_is_an_error(tmp_path):
    with RunWriter(tmp_path, Config()) as w, pytest.raises(RuntimeError, match="set_geometry"):
        w.write_snapshot(fields(), 0)
