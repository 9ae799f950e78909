"""Run output: the resolved configuration, the diagnostics table, field snapshots.

Layout of a run directory ``DIR``::

    DIR/config.toml                      the resolved configuration (``filmflow run`` accepts it)
    DIR/diagnostics.csv                  one row per accepted step (filmflow.diagnostics.COLUMNS)
    DIR/snapshots/snapshot_000012.nc     fields after accepted step 12 (NetCDF3)
    DIR/summary.json                     how the run ended (written last)

Each diagnostics row is flushed when written and each snapshot is written to a temporary file
and renamed, so a killed run leaves only complete files. Snapshots are NetCDF3 files written
with ``scipy.io.netcdf_file`` (no extra dependency): dims ``(x, y)``, coordinates ``x``, ``y``
(m), variables ``h``, ``p``, ``w``, ``q``, ``topography`` with ``units`` and ``long_name``,
global attributes ``time`` (s), ``apex`` (m) and ``step``. xarray opens one with
``xr.open_dataset(path)`` and a series with ``xr.open_mfdataset(paths, combine="nested",
concat_dim="time")``.

The writer is an object with ``write_step``, ``write_snapshot`` and ``close`` so that a later
issue can replace the snapshot files by one NetCDF with a time dimension and add
checkpoint/resume without touching the driver.
"""

import json
import os
import pathlib

import numpy as np
import scipy.io

from .diagnostics import COLUMNS

FIELDS = {
    "h": ("m", "film thickness"),
    "p": ("Pa", "film pressure p_f (ambient = 0)"),
    "w": ("m", "normal elastomer displacement (positive away from the substrate)"),
    "q": ("Pa", "normal traction on the elastomer, p_f + Pi(h)"),
    "topography": ("m", "substrate height z_topo above the base plane"),
}


def snapshot_path(out_dir, index):
    return pathlib.Path(out_dir) / "snapshots" / f"snapshot_{index:06d}.nc"


def check_output_dir(out_dir, overwrite=False):
    """Raise ValueError unless ``out_dir`` can take a new run: not a file, and not holding a
    run already (a ``diagnostics.csv``) unless ``overwrite``. Creates nothing. Returns the path."""
    out_dir = pathlib.Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output directory {str(out_dir)!r} exists and is not a directory")
    if (out_dir / "diagnostics.csv").exists() and not overwrite:
        raise ValueError(f"{str(out_dir)!r} already holds a run (diagnostics.csv); "
                         f"choose another output directory or overwrite it")
    return out_dir


class RunWriter:
    """Writes one run into ``out_dir`` (created if missing).

    Refuses a directory that already holds a run (a ``diagnostics.csv``) unless ``overwrite``,
    in which case the old diagnostics and snapshots are removed first, so two runs never mix.
    Call :meth:`set_geometry` (the driver does) before the first snapshot.
    """

    def __init__(self, out_dir, config, overwrite=False):
        self.out_dir = check_output_dir(out_dir, overwrite)
        self.config = config
        csv = self.out_dir / "diagnostics.csv"
        self.snapshot_dir = self.out_dir / "snapshots"
        self.snapshot_dir.mkdir(parents=True, exist_ok=True)
        for old in [csv, self.out_dir / "summary.json", *self.snapshot_dir.glob("snapshot_*.nc")]:
            old.unlink(missing_ok=True)
        (self.out_dir / "config.toml").write_text(config.to_toml(header="filmflow configuration of this run"))
        self._csv = open(csv, "w", newline="")
        self._csv.write(",".join(COLUMNS) + "\n")
        self._csv.flush()
        self.x = self.y = self.topography = None
        self.snapshots = []

    def set_geometry(self, grid, topography):
        """Coordinates (``grid.x``, ``grid.y``, m) and topography (m) written into every snapshot."""
        self.x, self.y = np.asarray(grid.x, float), np.asarray(grid.y, float)
        self.topography = np.asarray(topography, float)

    def write_step(self, row):
        """Append one diagnostics row (dict with the keys COLUMNS) and flush it to disk."""
        self._csv.write(",".join(_csv_value(row[c]) for c in COLUMNS) + "\n")
        self._csv.flush()

    def write_snapshot(self, state, index):
        """Write the fields of ``state`` after accepted step ``index``; returns the path."""
        if self.x is None:
            raise RuntimeError("RunWriter.set_geometry(grid, topography) must be called before write_snapshot")
        path = snapshot_path(self.out_dir, index)
        tmp = path.with_suffix(".nc.part")
        with scipy.io.netcdf_file(tmp, "w", version=2) as f:
            f.title = "filmflow snapshot"
            # numpy doubles: scipy stores a Python float attribute as 32-bit NC_FLOAT
            f.time = np.float64(state.time)
            f.apex = np.float64(state.apex)
            f.step = int(index)
            for name, values in (("x", self.x), ("y", self.y)):
                f.createDimension(name, len(values))
                v = f.createVariable(name, "d", (name,))
                v[:] = values
                v.units, v.long_name = "m", f"cell-centre coordinate {name}"
            fields = dict(h=state.h, p=state.p, w=state.w, q=state.q, topography=self.topography)
            for name, (units, long_name) in FIELDS.items():
                v = f.createVariable(name, "d", ("x", "y"))
                v[:] = np.asarray(fields[name], float)
                v.units, v.long_name = units, long_name
        os.replace(tmp, path)
        self.snapshots.append(path)
        return path

    def write_summary(self, summary):
        """Write ``summary.json`` (a JSON-serialisable dict: status, message, counts)."""
        (self.out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    def close(self):
        if not self._csv.closed:
            self._csv.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _csv_value(value):
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    return repr(float(value))  # round-trips exactly; nan and inf as numpy reads them


def read_diagnostics(path):
    """diagnostics.csv (file or run directory) as ``{column: float array}``."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "diagnostics.csv"
    table = np.genfromtxt(path, delimiter=",", names=True, ndmin=1)
    return {name: np.atleast_1d(table[name]).astype(float) for name in table.dtype.names}


def read_snapshot(path):
    """One snapshot as a dict: arrays ``x``, ``y``, ``h``, ``p``, ``w``, ``q``, ``topography``
    and scalars ``time``, ``apex``, ``step``."""
    with scipy.io.netcdf_file(path, "r", mmap=False) as f:
        out = {name: f.variables[name][:].copy() for name in ("x", "y", *FIELDS)}
        out["time"] = float(f.time)
        out["apex"] = float(f.apex)
        out["step"] = int(f.step)
    return out


def list_snapshots(out_dir):
    """Snapshot paths of a run directory, in step order."""
    return sorted((pathlib.Path(out_dir) / "snapshots").glob("snapshot_*.nc"))
