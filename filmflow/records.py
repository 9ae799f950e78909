"""Reduced records of runs: what the paper's figures need, small enough to commit.

A paper-scale run writes ~13 MB of fields per snapshot; its figures need every diagnostics
row and the fields at a handful of moments. :func:`reduce_run` writes a run directory of the
same layout (``config.toml``, ``summary.json``, ``run.nc``), so that every reader of runs
(filmflow.open_run, filmflow.plots) reads a record as it reads a run, holding:

- every diagnostics row of the run, as computed on the full grid;
- the film thickness h and pressure p_f (float32, zlib) at the snapshots the figures use: the
  initial state, the last one before nucleation (Fig. 8), the first ones with
  ``r_cl_axis >= level * h_p`` for each Fig. 5 level, and the last one, averaged over
  ``coarsen x coarsen`` cells (``w`` and ``q`` are not kept: NaN);
- the topography on the same coarse grid.

The record's ``summary.json`` is the run's, with ``record`` saying what was reduced and how (a run
still going or killed has none: its record's summary says so, with t_nuc from its rows).
"""

import json
import pathlib
import shutil

import numpy as np

from .io import DATASET, open_run

RECORD_FIELDS = ("h", "p")


def _pick(ds, summary, levels, pillar_height):
    """Time indices of the snapshots a record keeps."""
    snap = np.flatnonzero(ds["snapshot"].values == 1)
    if snap.size == 0:
        raise ValueError("the run has no field snapshot to reduce")
    times = ds["time"].values[snap]
    keep = {int(snap[0]), int(snap[-1])}
    t_nuc = summary.get("t_nuc")
    if t_nuc is not None:
        before = snap[times < t_nuc]
        if before.size:
            keep.add(int(before[-1]))
    r_axis = ds["r_cl_axis"].values[snap]
    for level in levels:
        hits = snap[r_axis >= level * pillar_height]
        if hits.size:
            keep.add(int(hits[0]))
    return sorted(keep)


def reduce_run(run_dir, out_dir, levels=(20, 40, 60, 80, 100), coarsen=2, pillar_height=None):
    """Write the reduced record of the run in ``run_dir`` into ``out_dir`` (see the module
    docstring); ``levels`` the Fig. 5 moments ``r_cl_axis / h_p``; returns the record's size in
    bytes."""
    import xarray as xr

    from .config import Config

    run_dir, out_dir = pathlib.Path(run_dir), pathlib.Path(out_dir)
    if not isinstance(coarsen, int) or coarsen < 1:
        raise ValueError(f"coarsen must be an integer >= 1, got {coarsen!r}")
    config = Config.from_toml(run_dir / "config.toml")
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except FileNotFoundError:  # a run still going, or killed: what its rows say
        summary = {"status": "running or killed (no summary.json)"}
    h_p = config.substrate.pillar_height if pillar_height is None else pillar_height
    ds = open_run(run_dir, lazy=True)
    try:
        if "t_nuc" not in summary:
            dry = np.flatnonzero(ds["A_dry"].values > 0)
            summary["t_nuc"] = float(ds["time"].values[dry[0]]) if dry.size else None
        keep = _pick(ds, summary, levels, h_p)
        n = ds.sizes["time"]
        coarse = ds[["topography", *RECORD_FIELDS]].isel(time=keep)
        if coarsen > 1:
            coarse = coarse.coarsen(x=coarsen, y=coarsen, boundary="trim").mean()
        coarse = coarse.load()
        rest = ds.drop_vars([v for v in ds.data_vars if "x" in ds[v].dims or "y" in ds[v].dims]).load()
    finally:
        ds.close()
    ny, nx = coarse.sizes["y"], coarse.sizes["x"]
    out = rest.assign_coords(x=coarse.x.values, y=coarse.y.values)
    out["topography"] = (("y", "x"), coarse["topography"].values, ds["topography"].attrs)
    for name in ("h", "p", "w", "q"):
        full = np.full((n, ny, nx), np.nan, dtype=np.float32)
        if name in RECORD_FIELDS:
            full[keep] = coarse[name].values.astype(np.float32)
        out[name] = (("time", "y", "x"), full, ds[name].attrs)
    flag = np.zeros(n, dtype=np.int8)
    flag[keep] = 1
    out["snapshot"] = (("time",), flag, ds["snapshot"].attrs)
    for dim in ("x", "y"):
        out[dim].attrs.update(ds[dim].attrs)
    out.attrs.update(ds.attrs, record=f"reduced from {n} steps: fields at {len(keep)} snapshots, "
                                      f"{coarsen}x{coarsen} cell averages, float32")
    out_dir.mkdir(parents=True, exist_ok=True)
    enc = {name: {"zlib": True, "complevel": 6, "chunksizes": (1, ny, nx)} for name in ("h", "p", "w", "q")}
    out.to_netcdf(out_dir / DATASET, engine="h5netcdf", encoding=enc)
    shutil.copyfile(run_dir / "config.toml", out_dir / "config.toml")
    summary["record"] = {"source_steps": n, "snapshots": [int(k) for k in keep], "coarsen": coarsen,
                         "fields": list(RECORD_FIELDS)}
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return sum(p.stat().st_size for p in out_dir.iterdir())
