"""Run output: config.toml, one CF NetCDF4 dataset (run.nc) appended step by step and flushed,
readable while the run is open and after a SIGKILL, summary.json with relative paths."""

import json
import math
import pathlib
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest

from filmflow.config import Config, load_config
from filmflow.diagnostics import COLUMNS
from filmflow.io import RunWriter, open_run, read_diagnostics, snapshots, unfold
from filmflow.state import FilmState

ROOT = pathlib.Path(__file__).resolve().parents[1]


def fields(nx=6, ny=4, time=0.25, seed=4):
    rng = np.random.default_rng(seed)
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


def writer(path, cfg=None):
    w = RunWriter(path, cfg or Config())
    w.set_geometry(*geometry())
    return w


def test_config_and_diagnostics_are_on_disk_before_close(tmp_path):
    cfg = Config().updated({"domain": {"cells": 64}})
    w = writer(tmp_path / "run", cfg)
    assert load_config(tmp_path / "run" / "config.toml") == cfg
    w.write_step(row(1.0))
    w.write_step(row(2.0))
    # flushed: readable while the writer is still open (a killed run keeps its rows)
    d = read_diagnostics(tmp_path / "run")
    assert list(d) == list(COLUMNS)
    volume = float(COLUMNS.index("volume"))
    assert d["time"].tolist() == [0.0, 0.0] and d["volume"].tolist() == [volume, 2 * volume]
    assert d["fixed_point_iterations"].tolist() == [7, 7] and np.isnan(d["contact_radius"]).all()
    w.close()


def test_dataset_is_cf_with_units_time_axis_and_the_config(tmp_path):
    cfg = Config().updated({"domain": {"symmetry": "quarter"}})
    with writer(tmp_path, cfg) as w:
        for k, t in enumerate((0.0, 0.5, 1.5)):
            w.write_step({**row(t), "time": t})
        w.write_snapshot(fields(time=0.0), 0)
        w.write_snapshot(fields(time=1.5), 2)
    ds = open_run(tmp_path)
    assert ds.attrs["Conventions"] == "CF-1.10" and ds.attrs["symmetry"] == "quarter"
    assert Config.from_toml_string(ds.attrs["config"]) == cfg
    from filmflow import __version__

    assert ds.attrs["filmflow_version"] == __version__ and __version__ in ds.attrs["source"]
    assert ds["h"].dims == ("time", "y", "x") and ds["topography"].dims == ("y", "x")
    assert ds["time"].values.tolist() == [0.0, 0.5, 1.5] and ds["time"].attrs["units"] == "s"
    assert ds["x"].attrs["units"] == "m" and ds["p"].attrs["units"] == "Pa" and ds["A_spot"].attrs["units"] == "m^2"
    for name in COLUMNS[1:]:
        assert ds[name].dims == ("time",) and ds[name].attrs["units"] and ds[name].attrs["long_name"]


def test_snapshots_round_trip_exactly_and_are_nan_between(tmp_path):
    grid, topo = geometry()
    s = fields()
    with writer(tmp_path) as w:
        for k in range(4):
            w.write_step(row(float(k)))
        assert w.write_snapshot(s, 2) == 2
    ds = open_run(tmp_path)
    assert ds["snapshot"].values.tolist() == [0, 0, 1, 0]
    snap = snapshots(ds)
    assert snap.sizes["time"] == 1
    for name in ("h", "p", "w", "q"):
        np.testing.assert_array_equal(snap[name].values[0].T, getattr(s, name))
        assert np.isnan(ds[name].isel(time=1)).all()
    np.testing.assert_array_equal(ds["topography"].values.T, topo)
    np.testing.assert_array_equal(ds["x"].values, grid.x)
    assert float(snap["apex"][0]) == -3e-5


def test_lazy_open_reads_the_same_values_on_demand(tmp_path):
    with writer(tmp_path) as w:
        for k in range(3):
            w.write_step(row(float(k)))
            w.write_snapshot(fields(seed=k), k)
    eager = open_run(tmp_path, full_plane=True)
    lazy = open_run(tmp_path, full_plane=True, lazy=True)
    assert lazy["h"].chunks is not None  # dask: nothing read yet
    assert lazy.load().identical(eager)
    lazy.close()


def test_resuming_drops_later_steps_and_unlisted_snapshots(tmp_path):
    with writer(tmp_path) as w:
        for k in range(6):
            w.write_step(row(float(k)))
        for k in (0, 2, 3, 5):  # 3: an interrupted run's last state; 5: after the checkpoint
            w.write_snapshot(fields(seed=k), k)
    with RunWriter(tmp_path, Config(), resume_steps=3, resume_snapshots=[0, 2]) as w:
        assert w.steps == 4
        w.write_step(row(4.0))
        w.write_step(row(5.0))
    ds = open_run(tmp_path)
    # the old step 5 and its fields are gone, not read back after the file grew again
    assert ds.sizes["time"] == 6 and ds["snapshot"].values.tolist() == [1, 0, 1, 0, 0, 0]
    assert np.isnan(ds["h"].values[5]).all()
    assert np.isnan(ds["h"].values[3]).all() and np.isnan(ds["apex"].values[3])
    np.testing.assert_array_equal(ds["h"].values[2].T, fields(seed=2).h)
    with pytest.raises(ValueError, match="fewer than the checkpoint's"):
        RunWriter(tmp_path, Config(), resume_steps=9)


def test_snapshot_needs_its_diagnostics_row(tmp_path):
    with writer(tmp_path) as w, pytest.raises(ValueError, match="no diagnostics row"):
        w.write_snapshot(fields(), 0)


def test_unfold_mirrors_a_quarter_onto_the_full_square(tmp_path):
    cfg = Config().updated({"domain": {"symmetry": "quarter"}})
    with writer(tmp_path, cfg) as w:
        w.write_step(row(0.0))
        w.write_snapshot(fields(), 0)
    quarter = open_run(tmp_path)
    full = open_run(tmp_path, full_plane=True)
    assert full.attrs["symmetry"] == "none" and full.sizes["x"] == 12 and full.sizes["y"] == 8
    x, y = full["x"].values, full["y"].values
    np.testing.assert_array_equal(x, -x[::-1])
    h = full["h"].values[0]
    # even about both mirror planes, and the quarter x, y > 0 is the solved one
    np.testing.assert_array_equal(h, h[::-1, :])
    np.testing.assert_array_equal(h, h[:, ::-1])
    np.testing.assert_array_equal(full["h"].sel(x=x[x > 0], y=y[y > 0]).values, quarter["h"].values)
    assert unfold(full) is full


def test_existing_run_is_refused_unless_overwrite(tmp_path):
    with writer(tmp_path) as w:
        w.write_step(row(1.0))
    with pytest.raises(ValueError, match="already holds a run"):
        RunWriter(tmp_path, Config())
    with RunWriter(tmp_path, Config(), overwrite=True) as w:
        w.write_summary({"status": "completed"})
        assert not (tmp_path / "run.nc").exists()


def test_summary_has_relative_paths_the_version_and_the_config(tmp_path):
    cfg = Config().updated({"domain": {"cells": 32}})
    with RunWriter(tmp_path / "a", cfg) as w:
        w.write_summary({"status": "completed", "snapshots": [0, 3]})
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["dataset"] == "run.nc" and summary["config_file"] == "config.toml"
    assert Config.from_dict(summary["config"]) == cfg and summary["filmflow_version"]
    # the folder moves: its summary still names its own files
    moved = tmp_path / "b"
    (tmp_path / "a").rename(moved)
    assert (moved / json.loads((moved / "summary.json").read_text())["config_file"]).is_file()


def test_writing_before_set_geometry_is_an_error(tmp_path):
    with RunWriter(tmp_path, Config()) as w, pytest.raises(RuntimeError, match="set_geometry"):
        w.write_step(row(0.0))


CHILD = """
import sys, numpy as np
from types import SimpleNamespace
from filmflow.config import Config
from filmflow.io import RunWriter
from filmflow.diagnostics import COLUMNS
from filmflow.state import FilmState
n = 96
x = (np.arange(n) + 0.5) * 1e-6
w = RunWriter(sys.argv[1], Config())
w.set_geometry(SimpleNamespace(x=x, y=x), np.zeros((n, n)))
k = 0
while True:
    w.write_step({c: float(k) for c in COLUMNS})
    a = np.random.default_rng(k).random((n, n))
    w.write_snapshot(FilmState(float(k), a, a, a, a, 1.0), k)
    print(k, flush=True)
    k += 1
"""


def test_sigkill_at_any_moment_leaves_a_readable_file_with_every_flushed_step(tmp_path):
    """HDF5 can be left corrupt by a kill in the middle of a write; the writer flushes after
    every append. Killed at 4 different moments (mid-write included: writes are back to back),
    the file opens each time and holds every step the writer had reported flushed, exactly."""
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    for trial, delay in enumerate((0.0, 0.07, 0.19, 0.4)):
        out = tmp_path / f"run{trial}"
        proc = subprocess.Popen([sys.executable, str(script), str(out)], stdout=subprocess.PIPE, text=True,
                                cwd=ROOT)
        first = proc.stdout.readline()
        assert first.strip() == "0"
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        rest, _ = proc.communicate(timeout=30)
        reported = int((first + rest).split()[-1])
        ds = open_run(out)
        n = ds.sizes["time"]
        assert n >= reported + 1
        assert ds["time"].values.tolist() == list(map(float, range(n)))
        for k in range(reported + 1):
            expected = np.random.default_rng(k).random((96, 96))
            np.testing.assert_array_equal(ds["h"].values[k].T, expected)
