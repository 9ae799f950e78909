"""Parameter sweeps on Dask: many runs of one base configuration, one table of their summaries.

A sweep file (TOML)::

    base = "case.toml"            # a configuration file, relative to the sweep file (optional)
    mode = "product"              # or "zip": the lists are paired, not multiplied
    [sweep]
    "substrate.period" = [15e-6, 50e-6]
    "substrate.seed" = [0, 1]

runs every case (here 4) in its own run directory ``DIR/<case>`` (the folder name lists the
swept values) on a ``dask.distributed`` cluster: a ``LocalCluster`` of ``workers`` processes
by default, or any running scheduler by address (an HPC user starts one with dask-jobqueue).
A case that fails is recorded and never stops the others. Re-running a sweep skips the
cases already completed (same configuration) and resumes killed ones from their checkpoints.

``DIR/summary.csv`` gets one row per case: the case folder, every swept key, ``status``
(``completed``, ``failed``, ``interrupted``), the failure's message, ``t_nuc``, ``t_edge`` (s),
the anisotropy ``r_cl_axis / r_cl_diagonal`` at each level (``anisotropy_20``, ...), the
steps, the wall time (s), whether the run was reused and the filmflow version that made it; ``DIR/summary.nc`` the same table as an xarray Dataset with the
swept keys as dimensions (product mode) or along ``case`` (zip mode).
"""

import csv
import itertools
import math
import os
import pathlib
import time as _time
import tomllib
from dataclasses import dataclass

from ._version import version
from .config import Config
from .diagnostics import ANISOTROPY_LEVELS


@dataclass(frozen=True)
class Case:
    """One run of a sweep: its folder ``name``, the swept ``values`` ({dotted key: value}) and
    the resolved ``config``."""

    name: str
    values: dict
    config: Config


@dataclass(frozen=True)
class Sweep:
    """The cases of a sweep; ``keys`` the swept dotted keys in file order; ``mode`` "product"
    or "zip"; ``axes`` the values of each key (product mode: the dimensions of the table)."""

    cases: tuple
    keys: tuple
    mode: str
    axes: dict


def _set(data, dotted, value):
    section, _, key = dotted.partition(".")
    if not key or "." in key:
        raise ValueError(f"sweep key {dotted!r} must be 'section.key', e.g. 'substrate.period'")
    data.setdefault(section, {})[key] = value


def _case_name(values):
    return ",".join(f"{k}={v!r}" for k, v in values.items()).replace("/", "_")


def make_sweep(base, table, mode="product"):
    """The :class:`Sweep` of ``base`` (a Config) with ``table`` ({dotted key: list of values})
    combined as their product or (``mode = "zip"``) paired. Every case is validated here, so
    a bad value is reported before any run starts."""
    if mode not in ("product", "zip"):
        raise ValueError(f"sweep mode = {mode!r} is not allowed; use 'product' or 'zip'")
    if not isinstance(table, dict) or not table:
        raise ValueError("the [sweep] table must map at least one 'section.key' to a list of values")
    for key, values in table.items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"sweep key {key!r} must map to a non-empty list of values, got {values!r}")
    keys = tuple(table)
    if mode == "zip":
        lengths = {k: len(v) for k, v in table.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"mode = 'zip' needs lists of equal length, got {lengths}")
        combos = list(zip(*table.values()))
    else:
        combos = list(itertools.product(*table.values()))
    cases = []
    for combo in combos:
        values = dict(zip(keys, combo))
        changes = {}
        for k, v in values.items():
            _set(changes, k, v)
        try:
            config = base.updated(changes)
        except ValueError as err:
            raise ValueError(f"sweep case {_case_name(values)}: {err}") from None
        cases.append(Case(_case_name(values), values, config))
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ValueError("the sweep has repeated cases (the same values twice)")
    return Sweep(tuple(cases), keys, mode, {k: list(v) for k, v in table.items()})


def load_sweep(path):
    """Read a sweep file (see the module docstring) into a :class:`Sweep`."""
    path = pathlib.Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise ValueError(f"cannot read the sweep file {str(path)!r}: {err.strerror}") from None
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not valid TOML: {err}") from None
    unknown = set(data) - {"base", "mode", "sweep"}
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}; allowed: base, mode, [sweep]")
    base = Config()
    if "base" in data:
        if not isinstance(data["base"], str):
            raise ValueError(f"{path}: base must be a path to a configuration file, got {data['base']!r}")
        base = Config.from_toml(path.parent / data["base"])
    try:
        return make_sweep(base, data.get("sweep"), data.get("mode", "product"))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


SUPERSEDED = "superseded"


def _keep_superseded(out_dir):
    """Move the run files in ``out_dir`` to ``out_dir/superseded/`` (replacing the one kept
    there before), so that starting a case afresh never deletes a run: the resume of a paper
    case whose settings had been changed meanwhile overwrote a 70-minute run. One earlier run
    is kept, so a folder holds at most twice its run."""
    import shutil

    from .io import CHECKPOINT, DATASET

    present = [name for name in ("config.toml", DATASET, CHECKPOINT, "summary.json") if (out_dir / name).exists()]
    if not present:
        return
    kept = out_dir / SUPERSEDED
    if kept.exists():
        shutil.rmtree(kept)
    kept.mkdir()
    for name in present:
        os.replace(out_dir / name, kept / name)


def run_case(config, out_dir):
    """Run one case into ``out_dir`` and return its summary dict, never raising: a completed
    run of the same configuration is reused (``reused`` true), a killed one (a checkpoint
    of the same configuration and version) resumed, anything else run afresh, the run it
    replaces kept in ``out_dir/superseded/``. A failure gives ``status = "failed"`` and its
    ``message``. Runs on a Dask worker."""
    import json

    from .api import run
    from .checkpoint import CheckpointError
    from .driver import RunError
    from .io import CHECKPOINT

    out_dir = pathlib.Path(out_dir)
    start = _time.perf_counter()
    try:
        summary = json.loads((out_dir / "summary.json").read_text())
        if summary.get("status") == "completed" and Config.from_dict(summary["config"]) == config:
            return {**summary, "reused": True}
    except (OSError, ValueError, KeyError):
        pass
    try:
        resume = False
        if (out_dir / CHECKPOINT).exists():
            from .checkpoint import load_matching

            try:
                load_matching(out_dir / CHECKPOINT, config)
                resume = True
            except CheckpointError:
                resume = False  # another run's checkpoint: start this case afresh
        if not resume:
            _keep_superseded(out_dir)
        result = run(config, out_dir, progress=False, overwrite=not resume, resume=resume)
        return {**result.summary, "reused": False}
    except RunError as err:
        return {**err.summary.to_dict(), "status": "failed", "message": str(err), "reused": False}
    except Exception as err:  # noqa: BLE001  (a failing case never stops the sweep: its row says why)
        return {"status": "failed", "message": f"{type(err).__name__}: {err}", "reused": False,
                "wall_time": _time.perf_counter() - start}


def _row(case, summary):
    row = {"case": case.name, **case.values, "status": summary.get("status", "failed"),
           "message": summary.get("message", ""), "t_nuc": summary.get("t_nuc"),
           "t_edge": summary.get("t_edge")}
    aniso = summary.get("anisotropy") or {}
    for level in ANISOTROPY_LEVELS:
        row[f"anisotropy_{level}"] = aniso.get(str(level))
    row["steps"] = summary.get("steps")
    row["wall_time"] = summary.get("wall_time")
    row["reused"] = bool(summary.get("reused", False))
    # a reused case may come from an older filmflow
    row["filmflow_version"] = summary.get("filmflow_version", "")
    return row


def write_table(rows, path):
    """``rows`` (dicts with the same keys) as CSV; None is written as an empty cell."""
    path = pathlib.Path(path)
    tmp = path.with_suffix(".csv.part")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    tmp.replace(path)


def read_table(path):
    """The rows of a CSV written by :func:`write_table`: numbers as floats, empty cells as None,
    other text as it is."""
    def value(v):
        if v == "":
            return None
        try:
            return float(v)
        except ValueError:
            return v

    with open(path, newline="") as fh:
        return [{k: value(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def table_dataset(sweep, rows):
    """The summary rows as an xarray Dataset: dimensions the swept keys (product mode) or
    ``case`` with the keys as coordinates (zip mode); numbers as float (NaN for none)."""
    import numpy as np
    import xarray as xr

    numeric = ["t_nuc", "t_edge", *[f"anisotropy_{lv}" for lv in ANISOTROPY_LEVELS], "steps", "wall_time"]
    units = {"t_nuc": "s", "t_edge": "s", "steps": "1", "wall_time": "s",
             **{f"anisotropy_{lv}": "1" for lv in ANISOTROPY_LEVELS}}

    def number(v):
        return math.nan if v is None else float(v)

    if sweep.mode == "product":
        dims = list(sweep.keys)
        shape = [len(sweep.axes[k]) for k in dims]
        index = {k: {repr(v): i for i, v in enumerate(sweep.axes[k])} for k in dims}
        data = {name: np.full(shape, np.nan) for name in numeric}
        text = {name: np.full(shape, "", dtype=object) for name in ("case", "status", "message", "filmflow_version")}
        for row in rows:
            at = tuple(index[k][repr(row[k])] for k in dims)
            for name in numeric:
                data[name][at] = number(row[name])
            for name, values in text.items():
                values[at] = row[name]
        coords = {k: sweep.axes[k] for k in dims}
    else:
        dims = ["case"]
        data = {name: np.array([number(r[name]) for r in rows]) for name in numeric}
        text = {name: np.array([r[name] for r in rows], dtype=object)
                for name in ("status", "message", "filmflow_version")}
        coords = {"case": [r["case"] for r in rows], **{k: ("case", [r[k] for r in rows]) for k in sweep.keys}}
    ds = xr.Dataset({name: (dims, a, {"units": units[name]}) for name, a in data.items()}, coords=coords)
    for name, a in text.items():
        ds[name] = (dims, a.astype(str))
    ds.attrs.update(Conventions="CF-1.10", title="filmflow sweep summary", filmflow_version=version(),
                    mode=sweep.mode)
    return ds


def _client(scheduler, workers):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    # one thread per worker process: a case is serial, and the GIL serialises threads
    cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster), cluster


def run_sweep(sweep, out_dir, scheduler=None, workers=None, log=print):
    """Run every case of ``sweep`` under ``out_dir`` on Dask (a running ``scheduler`` address,
    else a LocalCluster of ``workers`` processes, default 2); write ``summary.csv`` (rewritten
    as cases finish) and ``summary.nc``; return ``(rows, dataset)``."""
    from dask.distributed import as_completed

    out_dir = pathlib.Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output directory {str(out_dir)!r} exists and is not a directory")
    out_dir.mkdir(parents=True, exist_ok=True)
    client, cluster = _client(scheduler, workers)
    rows = {}
    try:
        futures = {client.submit(run_case, case.config, str(out_dir / case.name), pure=False, key=f"case-{i}"): case
                   for i, case in enumerate(sweep.cases)}
        for future in as_completed(futures):
            case = futures[future]
            try:
                summary = future.result()
            except Exception as err:  # noqa: BLE001  (the worker died: killed, out of memory)
                summary = {"status": "failed", "message": f"the worker running it was lost: {type(err).__name__}: {err}"}
            rows[case.name] = _row(case, summary)
            log(_line(rows[case.name]))
            write_table([rows[c.name] for c in sweep.cases if c.name in rows], out_dir / "summary.csv")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    ordered = [rows[c.name] for c in sweep.cases]
    dataset = table_dataset(sweep, ordered)
    part = out_dir / "summary.nc.part"
    dataset.to_netcdf(part, engine="h5netcdf")
    part.replace(out_dir / "summary.nc")
    return ordered, dataset


def _line(row):
    nuc = f"t_nuc = {row['t_nuc']:.3g} s" if row["t_nuc"] is not None else "no nucleation"
    extra = "reused" if row["reused"] else f"{row['wall_time'] or 0:.0f} s"
    tail = f": {row['message']}" if row["status"] != "completed" else ""
    return f"  {row['case']}: {row['status']} ({extra}), {nuc}{tail}"
