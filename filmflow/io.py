"""Run output: one NetCDF4 dataset per run, appended as the run goes.

Layout of a run directory ``DIR``::

    DIR/config.toml      the resolved configuration (``filmflow run`` accepts it)
    DIR/run.nc           diagnostics of every accepted step and the field snapshots (NetCDF4/HDF5)
    DIR/checkpoint.npz   the solver state to resume from (``filmflow run --resume``)
    DIR/summary.json     how the run ended, paths relative to DIR (written last)

``run.nc`` follows the CF conventions (``Conventions = "CF-1.10"``): an unlimited ``time``
dimension (s) with one entry per accepted step (the initial state first), coordinates ``x``,
``y`` (m, cell centres), fields ``h``, ``p``, ``w``, ``q`` on ``(time, y, x)``, the
``topography`` on ``(y, x)``, and the diagnostics of :mod:`filmflow.diagnostics` as 1-D
variables on ``time``, each with ``units`` and ``long_name``. Fields are stored at the
snapshot steps only (every ``output.every`` steps and the last); between them they read as
NaN and take no space on disk (one HDF5 chunk per time, never written). ``snapshot`` is 1
where the fields are stored: :func:`snapshots` selects those times. Global attributes: the
package version (``filmflow_version``), the resolved configuration (``config``, TOML), and
``symmetry``: ``"quarter"`` when only ``x, y > 0`` was solved (mirror planes at x = 0 and
y = 0); :func:`unfold` mirrors such a dataset onto the full square.

Written with h5netcdf (pure Python over h5py, so no netCDF C library to build, and xarray's
own engine for NetCDF4). Every append is followed by an HDF5 flush, so a run killed at any
moment (SIGKILL included) leaves a file that opens with every step flushed before the kill.
"""

import contextlib
import json
import os
import pathlib
import signal
import threading
import time

import numpy as np

from ._version import version  # re-exported: filmflow.io.version
from .diagnostics import COLUMNS, LONG_NAMES, UNITS

DATASET = "run.nc"
CHECKPOINT = "checkpoint.npz"

FIELDS = {
    "h": ("m", "film thickness"),
    "p": ("Pa", "film pressure p_f (ambient = 0)"),
    "w": ("m", "normal elastomer displacement (positive away from the substrate)"),
    "q": ("Pa", "normal traction on the elastomer, p_f + Pi(h)"),
}


def check_output_dir(out_dir, overwrite=False):
    """Raise ValueError unless ``out_dir`` can take a new run: not a file, and not holding a
    run already (a ``run.nc``, or an older run's ``diagnostics.csv``) unless ``overwrite``.
    Creates nothing. Returns the path."""
    out_dir = pathlib.Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output directory {str(out_dir)!r} exists and is not a directory")
    for marker in (DATASET, "diagnostics.csv"):  # diagnostics.csv: a run of filmflow before run.nc
        if (out_dir / marker).exists() and not overwrite:
            raise ValueError(f"{str(out_dir)!r} already holds a run ({marker}); choose another output "
                             f"directory, overwrite it, or resume it")
    return out_dir


class Terminated(KeyboardInterrupt):
    """SIGTERM (a batch system's time limit, ``kill``) raised like Ctrl-C, so that the driver
    writes the last good state and summary.json before the process ends."""


def _raise_terminated(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def sigterm_as_interrupt():
    """While the block runs, SIGTERM raises :class:`Terminated` in the main thread. Left alone:
    a SIGTERM handler the caller installed (or SIG_IGN), and any thread but the main one."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def deferred_signals():
    """Hold SIGINT and SIGTERM back while the block runs and deliver them after: a Ctrl-C or a
    batch system's kill then never lands in the middle of an HDF5 write or of the driver's
    bookkeeping (an interrupted write left h5py unusable; an interrupted step record left the
    counters and the files out of step). The Python-level handlers are swapped for a recorder,
    so a signal whose handler was already pending when the block began is held too. Only in
    the main thread (the only one Python delivers signals to)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []

    def hold(signum, frame):
        caught.append(signum)

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, hold)
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if caught:
            signal.raise_signal(caught[0])  # now, to the handler the caller had


class _KeptInterrupts:
    """The handlers a kept_interrupts block began with, and the signals delivered since."""

    def __init__(self):
        self.handlers, self.pending = {}, []

    def wrap(self, handler):
        def recorded(signum, frame):
            self.pending.append(signum)
            handler(signum, frame)
        return recorded

    def check(self):
        """Deliver again, to the handler the block began with, a signal whose exception
        was swallowed since; a no-op otherwise."""
        if self.pending:
            signum = self.pending[0]
            self.pending.clear()
            self.handlers[signum](signum, None)


@contextlib.contextmanager
def kept_interrupts():
    """While the block runs, remember every SIGINT and SIGTERM delivered to a Python handler,
    so that ``kept.check()`` (called by the driver between steps) raises it again if the
    exception never arrived. FiPy evaluates variables inside bare ``except:`` clauses (an
    operator variable's ``unit``), which swallow a KeyboardInterrupt raised there: a Ctrl-C
    or a batch system's SIGTERM that landed in one was lost, and the run went on. Yields
    the object with ``check()``; only the main thread receives signals, so elsewhere
    ``check()`` is a no-op."""
    kept = _KeptInterrupts()
    if threading.current_thread() is not threading.main_thread():
        yield kept
        return
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            handler = signal.getsignal(sig)
            if callable(handler):
                kept.handlers[sig] = handler
                signal.signal(sig, kept.wrap(handler))
        yield kept
    finally:
        for sig, handler in kept.handlers.items():
            signal.signal(sig, handler)


def _h5file(path, mode):
    import h5netcdf

    # no HDF5 file lock: a notebook may open a run that is still being written
    return h5netcdf.File(path, mode, locking=False)


class RunWriter:
    """Writes one run into ``out_dir`` (created if missing).

    Refuses a directory that already holds a run unless ``overwrite`` (the old files are then
    removed first, so two runs never mix). ``resume_steps``: continue the run already in
    ``out_dir`` after its accepted step ``resume_steps`` (the checkpoint's): later steps in
    ``run.nc`` are dropped, as the resumed run writes them again, and so are fields at steps
    not in ``resume_snapshots`` (the last state an interrupted run wrote on its way out, which
    an uninterrupted run does not have). Call :meth:`set_geometry`
    (the driver does) before the first snapshot.
    """

    def __init__(self, out_dir, config, overwrite=False, resume_steps=None, resume_snapshots=()):
        self.out_dir = pathlib.Path(out_dir)
        self.config = config
        self.path = self.out_dir / DATASET
        self._file = None
        self.steps = 0
        if resume_steps is None:
            check_output_dir(self.out_dir, overwrite)
            self.out_dir.mkdir(parents=True, exist_ok=True)
            for old in (self.path, self.out_dir / "summary.json", self.out_dir / CHECKPOINT,
                        self.out_dir / "diagnostics.csv"):
                old.unlink(missing_ok=True)
            (self.out_dir / "config.toml").write_text(
                config.to_toml(header=f"filmflow {version()} configuration of this run"))
        else:
            self._file = _h5file(self.path, "a")
            self.steps = int(resume_steps) + 1
            if self._file.dimensions["time"].size < self.steps:
                raise ValueError(f"{str(self.path)!r} holds {self._file.dimensions['time'].size} steps, "
                                 f"fewer than the checkpoint's {self.steps}")
            with deferred_signals():
                self._resize(self.steps)
                f = self._file
                keep = {int(k) for k in resume_snapshots}
                for k in np.flatnonzero(f.variables["snapshot"][:]):
                    if int(k) not in keep:
                        for name in FIELDS:
                            f.variables[name][k] = np.nan
                        f.variables["apex"][k] = np.nan
                        f.variables["snapshot"][k] = 0
                self._flush()
            (self.out_dir / "summary.json").unlink(missing_ok=True)

    def set_geometry(self, grid, topography):
        """Create ``run.nc`` with coordinates ``grid.x``, ``grid.y`` (m) and ``topography`` (m)."""
        if self._file is not None:
            return
        with deferred_signals():
            self._create(np.asarray(grid.x, float), np.asarray(grid.y, float), topography)

    def _create(self, x, y, topography):
        # built under a temporary name and renamed once complete and flushed: a reader never
        # meets a half-made file (HDF5 then keeps a stale view of it for the whole process)
        part = self.path.with_name(self.path.name + ".part")
        f = self._file = _h5file(part, "w")
        f.attrs.update({
            "Conventions": "CF-1.10",
            "title": "filmflow run: liquid film between a soft sphere and a micropillar array",
            "source": f"filmflow {version()}",
            "references": "Elastohydrodynamic Dewetting of Thin Liquid Films, Langmuir 2020",
            "filmflow_version": version(),
            "config": self.config.to_toml(header=f"filmflow {version()} configuration of this run"),
            "symmetry": self.config.domain.symmetry,
        })
        f.dimensions = {"time": None, "y": len(y), "x": len(x)}
        for name, values in (("x", x), ("y", y)):
            v = f.create_variable(name, (name,), "f8", data=values)
            v.attrs.update(units="m", long_name=f"cell-centre coordinate {name}", axis=name.upper())
        t = f.create_variable("time", ("time",), "f8", chunks=(1024,))
        t.attrs.update(units="s", long_name="time since the sphere was set down", standard_name="time",
                       axis="T")
        z = f.create_variable("topography", ("y", "x"), "f8", data=np.asarray(topography, float).T)
        z.attrs.update(units="m", long_name="substrate height z_topo above the base plane")
        for name, (units, long_name) in FIELDS.items():
            v = f.create_variable(name, ("time", "y", "x"), "f8", chunks=(1, len(y), len(x)),
                                  fillvalue=np.nan)
            v.attrs.update(units=units, long_name=long_name)
        v = f.create_variable("apex", ("time",), "f8", chunks=(1024,), fillvalue=np.nan)
        v.attrs.update(units="m", long_name="apex height D of the undeformed sphere above the base plane")
        # no _FillValue: HDF5 fills with 0 and xarray leaves the flag unmasked
        v = f.create_variable("snapshot", ("time",), "i1", chunks=(1024,))
        v.attrs.update(units="1", long_name="1 where the fields are stored")
        for name in COLUMNS[1:]:
            v = f.create_variable(name, ("time",), "f8", chunks=(1024,), fillvalue=np.nan)
            v.attrs.update(units=UNITS[name], long_name=LONG_NAMES[name])
        self._flush()
        os.replace(part, self.path)

    def _resize(self, n):
        self._file.resize_dimension("time", n)

    def _flush(self):
        # h5netcdf's flush writes its own bookkeeping only; the HDF5 flush puts the data on disk
        self._file.flush()
        self._file._h5file.flush()

    def write_step(self, row):
        """Append one diagnostics row (dict keyed by COLUMNS) at the next time and flush."""
        if self._file is None:
            raise RuntimeError("RunWriter.set_geometry(grid, topography) must be called before write_step")
        k = self.steps
        with deferred_signals():
            self._resize(k + 1)
            f = self._file
            f.variables["time"][k] = row["time"]
            for name in COLUMNS[1:]:
                f.variables[name][k] = row[name]
            self.steps = k + 1
            self._flush()

    def write_snapshot(self, state, index):
        """Store the fields of ``state`` at time index ``index`` (its diagnostics row, written
        before); returns ``index``."""
        if self._file is None:
            raise RuntimeError("RunWriter.set_geometry(grid, topography) must be called before write_snapshot")
        if not 0 <= index < self.steps:
            raise ValueError(f"snapshot index {index} has no diagnostics row (rows 0..{self.steps - 1})")
        f = self._file
        with deferred_signals():
            for name in FIELDS:
                f.variables[name][index] = np.asarray(getattr(state, name), float).T
            f.variables["apex"][index] = float(state.apex)
            f.variables["snapshot"][index] = 1
            self._flush()
        return int(index)

    def write_checkpoint(self, checkpoint):
        """Write ``checkpoint`` (see :func:`filmflow.checkpoint.save`) atomically."""
        from .checkpoint import save

        with deferred_signals():
            save(self.out_dir / CHECKPOINT, checkpoint)

    def write_summary(self, summary):
        """Write ``summary.json``: ``summary`` plus the version, the configuration and the
        dataset's path relative to the run directory."""
        full = {**summary, "filmflow_version": version(), "dataset": DATASET, "config_file": "config.toml",
                "config": self.config.to_dict()}
        text = json.dumps(full, indent=2, default=_json_default) + "\n"
        tmp = self.out_dir / "summary.json.part"
        with deferred_signals():
            tmp.write_text(text)
            os.replace(tmp, self.out_dir / "summary.json")

    def close(self):
        if self._file is not None:
            with deferred_signals():
                self._file.close()
            self._file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _json_default(value):
    if isinstance(value, float) or hasattr(value, "item"):
        return float(value)
    raise TypeError(f"not JSON-serialisable: {value!r}")


def _dataset_path(run_dir):
    run_dir = pathlib.Path(run_dir)
    path = run_dir / DATASET if run_dir.is_dir() else run_dir
    if not path.is_file():
        raise ValueError(f"no run in {str(run_dir)!r}: {str(path)!r} does not exist")
    return path


_READ_ATTEMPTS = 5


def open_run(run_dir, full_plane=False, lazy=False):
    """The run in ``run_dir`` (a directory or its run.nc) as an ``xarray.Dataset``, finished,
    failed, killed or still running. ``full_plane``: mirror a quarter-domain run onto the
    full square (:func:`unfold`). By default the dataset is loaded into memory and the file
    closed (a file caught in the middle of an append, the run still going, is read again, up
    to 5 times); ``lazy``: a dask-backed dataset in the stored chunks (one time of a field),
    read on demand (for runs larger than memory; the file stays open until ``ds.close()``)."""
    import xarray as xr

    path = _dataset_path(run_dir)
    options = {"engine": "h5netcdf", "lock": False, "driver_kwds": {"locking": False}}
    if lazy:
        ds = xr.open_dataset(path, chunks={}, **options)  # the stored chunks: one time per field chunk
        return unfold(ds) if full_plane else ds
    for attempt in range(_READ_ATTEMPTS):
        try:
            with xr.open_dataset(path, **options) as ds:
                ds = ds.load()
            break
        except (OSError, RuntimeError, KeyError, ValueError) as err:
            # a run still going can be caught in the middle of an append: read it again
            if attempt == _READ_ATTEMPTS - 1:
                raise ValueError(f"cannot read {str(path)!r}: {type(err).__name__}: {err}") from err
            time.sleep(0.2)
    return unfold(ds) if full_plane else ds


def unfold(ds):
    """A quarter-domain dataset (``symmetry = "quarter"``: x, y > 0, fields even about x = 0
    and y = 0) mirrored onto the full square; any other dataset unchanged."""
    import xarray as xr

    if ds.attrs.get("symmetry") != "quarter":
        return ds
    for dim in ("x", "y"):
        mirror = ds.isel({dim: slice(None, None, -1)})
        mirror = mirror.assign_coords({dim: -mirror[dim].values})
        ds = xr.concat([mirror, ds], dim=dim, data_vars="minimal", coords="minimal", compat="override")
    return ds.assign_attrs(symmetry="none")


def snapshots(ds):
    """The times of ``ds`` at which the fields are stored."""
    return ds.isel(time=np.flatnonzero(ds["snapshot"].values == 1))


def snapshot_at_radius(run_dir, radius):
    """The full-plane dataset of the run in ``run_dir`` at its first field snapshot with
    ``r_cl_axis >= radius`` (m), or None."""
    snaps = snapshots(open_run(run_dir, full_plane=True))
    hits = np.flatnonzero(snaps["r_cl_axis"].values >= radius)
    return snaps.isel(time=hits[0]) if hits.size else None


def read_diagnostics(run_dir):
    """The diagnostics of a run (directory or run.nc) as ``{column: float array}``, one entry
    per accepted step (the initial state first)."""
    ds = open_run(run_dir)
    return {name: np.asarray(ds[name].values, float) for name in COLUMNS}
