"""The paper's dewetting cases (Langmuir 2020, Figs 5, 7, 8): their configurations and running them.

Every case is the paper's material and array (E = 1.365 MPa, nu = 0.499, eta = 0.2646 Pa s,
h_p = 1 um, r_p = 3.5 um, W = 2.95 mJ/m^2 from theta = 30 deg, a chemical defect of
theta_d = 90 deg, radius 5 um, at the origin) at the paper's contact pressure p0 = 145 kPa (a/R = 0.125),
for the periods :data:`PERIODS` (inf = flat). Two settings:

- ``quick``: contact radius a = 40 um, pillar edge widened to s_p = 6.7 um, dx = 1.67 um
  (4 cells across the edge), h* = 50 nm (contact-line zone E* h*^2 / W = 1.5 um, 0.9 cells),
  quarter domain, steps up to 0.1 s. A few minutes per case.
- full: the paper's a = 250 um (R = 2 mm, F = 18.9 mN), s_p = 2.5 um, dx = 0.625 um
  (4 cells across the edge), h* = 50 nm, quarter domain: 410k cells, hours per case.

A case runs in its own directory (``DIR/<name>``, see :func:`case_name`) and stops when the dry
spot reaches the contact-spot edge; a directory that already holds a completed run of the same
configuration is reused, so the three figures share their runs. :func:`run_case` is a plain
function of (config, directory), so a sweep can map it over any executor.
"""

import concurrent.futures
import json
import math
import pathlib

from .config import Config

PERIODS = (15e-6, 20e-6, 22e-6, 25e-6, 50e-6, 100e-6, math.inf)
"""Pillar periods d_p (m) of the paper's simulations; inf is the flat substrate."""

FIGURE_PERIODS = {5: PERIODS[:-1], 7: PERIODS, 8: PERIODS[:-1]}
"""The cases each figure needs."""

# Fig. 5's moments r_cl_axis / h_p: the paper's, and smaller ones for the quick contact
# (a = 40 um: the spot cannot pass r_cl/h_p = 40)
FIGURE5_LEVELS = {"full": (20, 40, 60, 80, 100), "quick": (5, 10, 15, 20, 40)}

# a/R of the paper (a = 250 um, R = 2 mm): keeps p0 = 2 E* a / (pi R) = 145 kPa at any a
CONTACT_OVER_RADIUS = 0.125

SETTINGS = {
    # contact radius a (m), pillar edge s_p (m), cell size (m), precursor h* (m), end time (s)
    "quick": {"contact_radius": 40e-6, "edge_width": 20e-6 / 3, "dx": 5e-6 / 3, "precursor": 50e-9, "end": 5.0,
              "dt_max": 0.1, "linear_tolerance": 1e-6},
    "full": {"contact_radius": 250e-6, "edge_width": 2.5e-6, "dx": 0.625e-6, "precursor": 50e-9, "end": 60.0,
             "dt_max": 0.05, "linear_tolerance": 1e-6},
}


def case_name(period):
    """Directory name of a case: ``dp015`` (d_p in um) or ``flat``."""
    return "flat" if math.isinf(period) else f"dp{round(period * 1e6):03d}"


def case_config(period, quick=True):
    """The :class:`Config` of the paper case with pillar period ``period`` (m, inf = flat)."""
    s = SETTINGS["quick" if quick else "full"]
    young, poisson = 1.365e6, 0.499
    contact_modulus = young / (1 - poisson**2)
    a = s["contact_radius"]
    radius = a / CONTACT_OVER_RADIUS
    force = 4 * contact_modulus * a**3 / (3 * radius)
    half_width = 1.6 * a
    substrate = {"pillar_radius": 3.5e-6, "pillar_height": 1e-6, "edge_width": s["edge_width"]}
    if math.isfinite(period):
        # the array covers the domain; at least one unit cell (2 rows) round the origin
        rows = max(2, 2 * math.ceil(half_width / period - 1e-9))
        half_width = max(half_width, rows * period / 2)
        substrate.update(period=period, rows=rows)
    cells = 2 * math.ceil(half_width / s["dx"])
    return Config.from_dict({
        "elastomer": {"young": young, "poisson": poisson, "radius": radius},
        "liquid": {"viscosity": 0.2646},
        "substrate": substrate,
        "load": {"force": force},
        "domain": {"half_width": half_width, "cells": cells, "symmetry": "quarter"},
        "time": {"end": s["end"], "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": s["dt_max"],
                 "stop_at_edge": True},
        "output": {"every": 1},
        "solver": {"max_iterations": 80, "linear_tolerance": s["linear_tolerance"]},
        "wetting": {"enabled": True, "contact_angle": 30.0, "surface_tension": 0.022,
                    "precursor": s["precursor"]},
        "defect": {"enabled": True, "radius": 5e-6, "contact_angle": 90.0, "edge_width": 2e-6},
    })


def small_flat_case(cells=64, end=0.6):
    """A small dewetting case on a flat substrate, a minute on a laptop: the demo's contact
    (a = 35 um, R = 0.28 mm, p0 = 145 kPa), h* = 50 nm, a 6 um defect of theta_d = 90 deg
    (W_d = 22 mJ/m^2), ``cells`` across the full 120 um square (quarter domain). The tests and
    the grid-convergence benchmark use it."""
    return Config.from_dict({
        "elastomer": {"radius": 0.28e-3},
        "load": {"force": 3.7e-4},
        "domain": {"half_width": 60e-6, "cells": cells, "symmetry": "quarter"},
        "time": {"end": end, "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 0.05},
        "solver": {"max_iterations": 80},
        "wetting": {"enabled": True, "precursor": 50e-9},
        "defect": {"enabled": True, "radius": 6e-6, "edge_width": 2e-6, "contact_angle": 90.0},
    })


def _completed(out_dir, config):
    """The summary of a completed run of ``config`` in ``out_dir``, or None."""
    out_dir = pathlib.Path(out_dir)
    try:
        summary = json.loads((out_dir / "summary.json").read_text())
        same = Config.from_toml(out_dir / "config.toml") == config
    except (OSError, ValueError):
        return None
    return summary if same and summary.get("status") == "completed" else None


def run_case(config, out_dir, progress=False):
    """Run ``config`` into ``out_dir`` unless it holds a completed run of it; return the
    summary dict (summary.json). A failed run raises :class:`filmflow.driver.RunError` and
    keeps its files."""
    import warnings

    from .coupling import ResolutionWarning, build_model
    from .driver import run
    from .io import RunWriter

    done = _completed(out_dir, config)
    if done is not None:
        return done
    with warnings.catch_warnings():
        # the quick settings resolve the contact-line zone with ~1.2 cells, on purpose
        warnings.simplefilter("ignore", ResolutionWarning)
        model = build_model(config)
    with RunWriter(out_dir, config, overwrite=True) as writer:
        return run(model, writer, progress=progress).to_dict()


def run_cases(periods, out_dir, quick=True, jobs=1, log=print):
    """Run the cases of ``periods`` under ``out_dir`` with ``jobs`` processes; return
    ``{name: summary dict}`` (a failed case: ``{"status": "failed", "message": ...}``)."""
    out_dir = pathlib.Path(out_dir)
    configs = {case_name(p): case_config(p, quick) for p in periods}
    results = {}
    if jobs <= 1:
        for name, cfg in configs.items():
            results[name] = _guarded(cfg, out_dir / name)
            log(_line(name, results[name]))
        return results
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(_guarded, cfg, out_dir / name): name for name, cfg in configs.items()}
        for future in concurrent.futures.as_completed(futures):
            name = futures[future]
            results[name] = future.result()
            log(_line(name, results[name]))
    return {name: results[name] for name in configs}


def _guarded(config, out_dir):
    from .driver import RunError

    try:
        return run_case(config, out_dir)
    except RunError as err:
        return {**err.summary.to_dict(), "status": "failed", "message": str(err)}


def _line(name, summary):
    t_nuc = summary.get("t_nuc")
    nuc = f"t_nuc = {t_nuc:.3g} s" if t_nuc is not None else "no nucleation"
    return (f"  {name}: {summary.get('status')}, {summary.get('steps')} steps, {summary.get('iterations')} "
            f"fixed-point iterations, {summary.get('wall_time', 0):.0f} s; {nuc}")
