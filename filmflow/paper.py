"""The paper's dewetting cases (Langmuir 2020, Figs 5, 7, 8): their configurations and running them.

Every case is the paper's material and array (E = 1.365 MPa, nu = 0.499, eta = 0.2646 Pa s,
h_p = 1 um, r_p = 3.5 um, a chemical defect of theta_d = 90 deg, radius 5 um, at the origin) at
the paper's contact pressure p0 = 145 kPa (a/R = 0.125), for the periods :data:`PERIODS`
(inf = flat), with the wetting energetics of :data:`ISOTHERM` (W = 2.95 mJ/m^2 from
theta = 30 deg, exponents (4, 3), h* = 50 nm: chosen by the criteria of docs/calibration.md).
Three settings, all resolved (the paper's pillar edge s_p = 2.5 um over 4 cells of
dx = 0.625 um; the contact-line zone E* h*^2 / W = 1.54 um over 2.5 cells), quarter domain:

- ``small``: a contact radius a = 40 um (R = 0.32 mm), 100^2 to 160^2 cells on the quarter:
  minutes per case.
- ``medium``: a = 80 um (R = 0.64 mm), 205^2 cells on the quarter: 10-20 minutes per case.
- ``full``: the paper's a = 250 um (R = 2 mm, F = 18.9 mN): 410k cells on the quarter, 30-80
  minutes to nucleation per case on one core, hours to the edge. Its array ends inside the contact
  spot, at :data:`ARRAY_EXTENT` a, as the paper's does; the smaller settings' arrays cover the
  domain.

(The coarse ``quick`` setting of earlier versions widened the pillar edge to 6.7 um and put 0.9
cells across the contact-line zone; it is retired.)

A case runs in its own directory (``DIR/<name>``, see :func:`case_name`) and stops when the dry
spot reaches the contact-spot edge. The cases of a figure run as a Dask sweep
(:mod:`filmflow.sweep`): a directory that already holds a completed run of the same
configuration is reused, so the three figures share their runs, and a killed case resumes.
"""

import math

from elastic import reference as ref

from .config import Config
from .constants import (CONTACT_ANGLE, CONTACT_OVER_RADIUS, DEFECT_CONTACT_ANGLE, DEFECT_RADIUS, PILLAR_HEIGHT,
                        PILLAR_RADIUS, POISSON, SURFACE_TENSION, VISCOSITY, YOUNG)

PERIODS = (15e-6, 20e-6, 22e-6, 25e-6, 50e-6, 100e-6, math.inf)
"""Pillar periods d_p (m) of the paper's simulations; inf is the flat substrate."""

FIGURE_PERIODS = {5: PERIODS[:-1], 7: PERIODS, 8: PERIODS[:-1]}
"""The cases each figure needs."""

# Fig. 5's moments r_cl_axis / h_p: the paper's, and smaller ones for the smaller contacts
# (a = 40 um: with the former isotherm the spot joined the contact's dried rim at r_cl_axis = 7-22 um)
FIGURE5_LEVELS = {"full": (20, 40, 60, 80, 100), "medium": (10, 20, 30, 40, 60), "small": (6, 8, 10, 15, 20)}

# The wetting energetics of every setting: spreading energy W (J/m^2; 0 = gamma_L (1 - cos 30 deg)),
# the exponents (n, m) of Pi and the precursor h* (m). The paper does not give them; they are
# chosen by the criteria of docs/calibration.md (with the former (3, 2) the spot at a = 250 um did
# not outgrow the defect: its largest attraction, 0.30 W/h*, cannot pull the elastomer into a film
# thicker than the spinodal from a 5 um spot; (4, 3) has 0.63 W/h*).
ISOTHERM = {"adhesion_energy": 0.0, "exponents": (4.0, 3.0), "precursor": 50e-9}

ARRAY_EXTENT = 0.5
"""Half width of the pillar array of the ``full`` setting over the contact radius a. The paper's
array ends inside the contact spot (its Fig. 8 shows film outside the array but inside the
spot) but the paper does not give its extent; the criteria (docs/calibration.md section 7): the
array holds the spot to the paper's last Fig. 5 moment, r_cl = 100 h_p = 0.4 a on the axis, and
ends inside r = 0.61 a, the innermost film that dries by itself on the flat substrate (the
drained rim of the contact, section 4); 0.5 a is the middle."""

SETTINGS = {
    # contact radius a (m), pillar edge s_p (m), cell size (m), end time (s) (a dict setting may
    # also give adhesion_energy, exponents and precursor in place of ISOTHERM's); the largest
    # step (s), high enough that the error control, not the cap, sets the step; the film
    # increment's GMRES tolerance (the Config default: an increment only has to point the right
    # way, and a tighter solve costs GMRES iterations without saving fixed-point ones); the fixed
    # point's tolerance, a tenth of the local time error time.tolerance = 1e-3 (the ratio of
    # CVODE's nonlinear test, config.NONLINEAR_OVER_LOCAL_ERROR). The runs that chose them:
    # docs/numerics.md section 2 and docs/benchmarks.md section 3
    # array_extent: the pillar array's half width over a (None: the array covers the domain).
    # The smaller contacts cannot meet both criteria of ARRAY_EXTENT (their Fig. 5 moments reach
    # beyond 0.61 a), so their arrays cover the domain and their drained rims dry between pillars
    "small": {"contact_radius": 40e-6, "edge_width": 2.5e-6, "dx": 0.625e-6, "end": 5.0,
              "dt_max": 0.1, "linear_tolerance": 1e-1, "solver_tolerance": 1e-4, "array_extent": None},
    "medium": {"contact_radius": 80e-6, "edge_width": 2.5e-6, "dx": 0.625e-6, "end": 20.0,
               "dt_max": 0.3, "linear_tolerance": 1e-1, "solver_tolerance": 1e-4, "array_extent": None},
    "full": {"contact_radius": 250e-6, "edge_width": 2.5e-6, "dx": 0.625e-6, "end": 60.0,
             "dt_max": 1.0, "linear_tolerance": 1e-1, "solver_tolerance": 1e-4, "array_extent": ARRAY_EXTENT},
}


def case_name(period):
    """Directory name of a case: ``dp015`` (d_p in um) or ``flat``."""
    return "flat" if math.isinf(period) else f"dp{round(period * 1e6):03d}"


def _settings(setting):
    if isinstance(setting, dict):
        return setting
    if setting not in SETTINGS:
        raise ValueError(f"setting must be one of {sorted(SETTINGS)} or a dict of their keys, got {setting!r}")
    return SETTINGS[setting]


def array_rows(period, contact_radius, extent=ARRAY_EXTENT):
    """Pillar rows of the paper's array of period ``period`` (m) under a contact of radius
    ``contact_radius`` (m): the largest even number whose half width ``rows * period / 2`` is at
    most ``extent * contact_radius``, and at least 2 (one unit cell round the origin)."""
    return max(2, 2 * math.floor(extent * contact_radius / period + 1e-9))


def case_config(period, setting="small"):
    """The :class:`Config` of the paper case with pillar period ``period`` (m, inf = flat), at
    the ``small`` or ``full`` :data:`SETTINGS`, or at ``setting`` (a dict with the same keys)."""
    s = _settings(setting)
    young, poisson = YOUNG, POISSON
    a = s["contact_radius"]
    radius = a / CONTACT_OVER_RADIUS
    force = ref.hertz_force(a, radius, ref.contact_modulus(young, poisson))
    half_width = 1.6 * a
    substrate = {"pillar_radius": PILLAR_RADIUS, "pillar_height": PILLAR_HEIGHT, "edge_width": s["edge_width"]}
    if math.isfinite(period):
        extent = s.get("array_extent")
        # None: the array covers the domain (at least one unit cell, 2 rows, round the origin)
        rows = max(2, 2 * math.ceil(half_width / period - 1e-9)) if extent is None else array_rows(period, a, extent)
        half_width = max(half_width, rows * period / 2)
        substrate.update(period=period, rows=rows)
    cells = 2 * math.ceil(half_width / s["dx"])
    return Config.from_dict({
        "elastomer": {"young": young, "poisson": poisson, "radius": radius},
        "liquid": {"viscosity": VISCOSITY},
        "substrate": substrate,
        "load": {"force": force},
        "domain": {"half_width": half_width, "cells": cells, "symmetry": "quarter"},
        "time": {"end": s["end"], "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": s["dt_max"],
                 "stop_at_edge": True},
        "output": {"every": 1},
        "solver": {"max_iterations": 80, "linear_tolerance": s["linear_tolerance"],
                   "tolerance": s.get("solver_tolerance", 0.0)},
        "wetting": {"enabled": True, "contact_angle": CONTACT_ANGLE, "surface_tension": SURFACE_TENSION,
                    "adhesion_energy": s.get("adhesion_energy", ISOTHERM["adhesion_energy"]),
                    "exponents": list(s.get("exponents", ISOTHERM["exponents"])),
                    "precursor": s.get("precursor", ISOTHERM["precursor"])},
        "defect": {"enabled": True, "radius": DEFECT_RADIUS, "contact_angle": DEFECT_CONTACT_ANGLE, "edge_width": 2e-6},
    })


def small_flat_case(cells=160, end=0.6):
    """A small dewetting case on a flat substrate, a minute on a laptop: the demo's contact
    (a = 35 um, R = 0.28 mm, p0 = 145 kPa), h* = 50 nm, a 6 um defect of theta_d = 90 deg
    (W_d = 22 mJ/m^2), ``cells`` across the full 120 um square (quarter domain). At the default
    160 cells (dx = 0.75 um) the contact-line zone E* h*^2 / W = 1.54 um spans 2.05 cells
    (resolved); below 156 cells it is not (a ResolutionWarning). The tests and the
    grid-convergence benchmark use it."""
    return Config.from_dict({
        "elastomer": {"radius": 0.28e-3},
        "load": {"force": 3.7e-4},
        "domain": {"half_width": 60e-6, "cells": cells, "symmetry": "quarter"},
        "time": {"end": end, "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 0.05},
        "solver": {"max_iterations": 80},
        "wetting": {"enabled": True, "precursor": 50e-9},
        "defect": {"enabled": True, "radius": 6e-6, "edge_width": 2e-6, "contact_angle": 90.0},
    })


def run_case(config, out_dir):
    """Run ``config`` into ``out_dir`` (reusing a completed run of it, resuming a killed one);
    return the summary dict, ``status = "failed"`` with a ``message`` if it failed
    (:func:`filmflow.sweep.run_case`)."""
    from .sweep import run_case as run_one

    return run_one(config, out_dir)


def figure_sweep(periods, setting="small"):
    """The paper cases of ``periods`` as a :class:`filmflow.sweep.Sweep` over
    ``substrate.period`` (zip mode), each in the folder :func:`case_name`."""
    from .sweep import Case, Sweep

    cases = tuple(Case(case_name(p), {"substrate.period": p}, case_config(p, setting)) for p in periods)
    return Sweep(cases, ("substrate.period",), "zip", {"substrate.period": list(periods)})


def run_cases(periods, out_dir, setting="small", workers=2, scheduler=None, log=print):
    """Run the cases of ``periods`` under ``out_dir`` as a Dask sweep (:func:`filmflow.sweep.run_sweep`:
    ``workers`` local processes or the ``scheduler`` at an address); return ``{name: row}``
    of ``summary.csv`` (``status``, ``message``, ``t_nuc``, ...)."""
    from .sweep import run_sweep

    rows, _ = run_sweep(figure_sweep(periods, setting), out_dir, scheduler=scheduler, workers=workers, log=log)
    return {row["case"]: row for row in rows}
