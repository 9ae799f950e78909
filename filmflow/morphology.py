"""The morphology map: the dry spot's shape and growth over the pillar period and the contact pressure.

The paper classifies its arrays by the force per pillar ``F_p`` against the unit
cell's critical forces ``F1`` (the elastomer first touches the base plane between pillars) and
``F2`` (the base contacts of neighbouring cells merge; :func:`elastic.unitcell.critical_forces`):
below F1 the elastomer rests on the pillar tops, above F2 every cell's centre is pressed to
the base plane and drains on its own. It shows the diamond-shaped, fast spot on the sparse
arrays and the irregular, slow one on the dense arrays at one pressure. This study runs the
paper's case (the chosen isotherm, the 5 um defect, the pillars of the paper) over pillar periods
``d_p / h_p`` = 10 ... 70 at three contact pressures around the paper's 145 kPa, at one contact
radius (the sphere's radius and the load are set so that the Hertz contact keeps its radius
``a`` and has the peak pressure ``p0``), and reduces each run to

- ``anisotropy_40``: ``r_cl_axis / r_cl_diagonal`` when ``r_cl_axis`` first reaches 40 h_p
  (1 round, sqrt(2) a diamond with its corners on the axes;
  :func:`filmflow.diagnostics.anisotropy`); where the spot passed 40 h_p by joining dry film
  outside it (the dense arrays' cells or the contact's rim that dried by themselves) it is the
  merged region's ratio at the first step past 40 h_p, and ``merged_40`` is 1; the same at
  20 h_p (``anisotropy_20``, ``merged_20``), the paper's first Fig. 5 moment, which a small
  contact's spot reaches before its rim (0.6 a) has dried;
- ``growth_exponent``: beta of ``sqrt(A_dry) ~ (t - t_nuc)^beta`` fitted while the dry
  area's equivalent radius grows from 2 defect radii to half the contact radius (beta > 1: the
  dry area accelerates, as on the paper's flat substrate and sparse arrays; beta < 1: it
  decelerates, as on its dense arrays, its Fig. 7b);
- ``F_p = p_m d_p^2`` (N, at the mean contact pressure ``p_m = 2 p0 / 3``), ``F1``, ``F2`` (N)
  and ``F_p / F1``, ``F_p / F2``.

``study(out_dir)`` runs the table as a Dask sweep (each case in its own folder, reused when
complete, resumed when killed), keeps a small record of each case (its diagnostics rows and
configuration, :func:`record_case`) and rebuilds ``morphology.csv`` from the records
(:func:`table`), so that the map can be redrawn from a repository and grown over several
sittings; :func:`figure` draws it. ``python -m filmflow.morphology --out DIR`` is the command.
"""

import argparse
import functools
import math
import pathlib
import warnings

import numpy as np

from elastic import reference as ref
from elastic.unitcell import critical_forces

from .diagnostics import anisotropy, merged, nucleation_time
from .paper import case_config

PERIODS = (25e-6, 50e-6, 15e-6, 20e-6, 35e-6, 70e-6, 10e-6)
"""Pillar periods d_p (m) of the map at the ``medium`` contact (a = 80 um): d_p / h_p = 10 ... 70
at the paper's h_p = 1 um, in the order they run (the paper's two regimes first). At 100 um no
pillar lies within 0.6 a of the defect there (the nearest at 71 um), so the map's sparse end is
70 um (its first diagonal pillar at 49.5 um)."""
PRESSURES = (100e3, 145e3, 210e3)
"""Hertz peak pressures p0 (Pa): the paper's 145 kPa and a factor ~1.45 either side."""
LEVELS = (20, 40)
"""The moments of the anisotropy: ``r_cl_axis = level h_p``."""
END = 4.0
"""End time (s) of a case that has not reached the contact edge: at a = 80 um the 25 um array's
spot reaches it at 2.3 s (about 9 times sooner than at 250 um)."""


def case(period, pressure, setting="medium"):
    """The paper case of pillar period ``period`` (m) at the :data:`filmflow.paper.SETTINGS`
    ``setting`` with the sphere's radius R and load F changed so that the Hertz contact keeps the
    setting's radius a and has the peak pressure ``pressure`` (Pa):
    ``F = 2 pi a^2 p0 / 3``, ``R = 4 E* a^3 / (3 F)``."""
    if not (pressure > 0 and math.isfinite(pressure)):
        raise ValueError(f"pressure = {pressure!r} Pa must be finite and > 0")
    base = case_config(period, setting)
    e_star = base.elastomer.contact_modulus
    a = ref.hertz_contact_radius(base.load.force, base.elastomer.radius, e_star)
    force = 2 * math.pi * a**2 * pressure / 3
    radius = 4 * e_star * a**3 / (3 * force)
    return base.updated({"elastomer": {"radius": radius}, "load": {"force": force}, "time": {"end": END}})


def case_name(period, pressure):
    """``dp025_p145``: d_p in um, p0 in kPa."""
    return f"dp{round(period * 1e6):03d}_p{round(pressure / 1e3):03d}"


def sweep(periods=PERIODS, pressures=PRESSURES, setting="medium"):
    """The map's cases as a :class:`filmflow.sweep.Sweep` (product of ``pressures`` and
    ``periods``; the paper's pressure first, so that a sweep stopped early has its row)."""
    from .sweep import Case, Sweep

    order = sorted(pressures, key=lambda p: abs(math.log(p / 145e3)))
    cases = tuple(Case(case_name(d, p), {"pressure": p, "substrate.period": d}, case(d, p, setting))
                  for p in order for d in periods)
    return Sweep(cases, ("pressure", "substrate.period"), "product",
                 {"pressure": list(order), "substrate.period": list(periods)})


def growth_exponent(rows, defect_radius, contact_radius):
    """beta of ``sqrt(A_dry) ~ (t - t_nuc)^beta``, fitted in log-log over the rows whose dry
    area's equivalent radius ``sqrt(A_dry / pi)`` lies within ``[2 defect_radius,
    contact_radius / 2]`` (m): the growth of the dry area, by the spot or by cells drying on
    their own (a dense array's spot grows by joining them); None with fewer than 4 rows."""
    t_nuc = nucleation_time(rows)
    if t_nuc is None:
        return None
    pts = [(r["time"] - t_nuc, math.sqrt(r["A_dry"])) for r in rows
           if r["time"] > t_nuc and 2 * defect_radius <= math.sqrt(r["A_dry"] / math.pi) <= contact_radius / 2]
    if len(pts) < 4:
        return None
    tt, s = np.log(np.array(pts)).T
    return float(np.polyfit(tt, s, 1)[0])


def shape_at(rows, radius):
    """``(r_cl_axis / r_cl_diagonal, merged)`` when ``r_cl_axis`` first reaches ``radius`` (m):
    interpolated in time as :func:`filmflow.diagnostics.anisotropy` if the spot grew there,
    else (it jumped there by joining dry film outside it) the ratio at the first row past it
    with ``merged = True``; ``(None, False)`` if never reached or the diagonal is still dry-free."""
    for prev, row in zip(rows, rows[1:]):
        if prev["r_cl_axis"] < radius <= row["r_cl_axis"]:
            if merged(prev, row):
                ratio = row["r_cl_axis"] / row["r_cl_diagonal"] if row["r_cl_diagonal"] > 0 else None
                return ratio, ratio is not None
            return anisotropy([prev, row], radius, levels=(1,))["1"], False
    return None, False


@functools.lru_cache(maxsize=None)
def _critical_forces(period, radius, height, young, poisson, edge_width):
    # a property of the cell alone: the map's pressures share it
    return critical_forces(period=period, radius=radius, height=height, young=young, poisson=poisson,
                           edge_width=edge_width)


def metrics(rows, config):
    """The map's quantities (module docstring) of one run's diagnostics ``rows``."""
    sub = config.substrate
    a = ref.hertz_contact_radius(config.load.force, config.elastomer.radius, config.elastomer.contact_modulus)
    p0 = ref.hertz_peak_pressure(a, config.elastomer.radius, config.elastomer.contact_modulus)
    out = {}
    for level in LEVELS:
        ratio, joined = shape_at(rows, level * sub.pillar_height)
        out.update({f"anisotropy_{level}": ratio, f"merged_{level}": int(joined)})
    out.update(growth_exponent=growth_exponent(rows, config.defect.radius, a), t_nuc=nucleation_time(rows),
               contact_radius=a, pressure=p0)
    if math.isfinite(sub.period):
        try:
            cf = _critical_forces(sub.period, sub.pillar_radius, sub.pillar_height, config.elastomer.young,
                                  config.elastomer.poisson, sub.edge_width)
        except RuntimeError as err:  # a unit-cell solve that does not converge: no forces, said so
            warnings.warn(f"critical forces of d_p = {sub.period:g} m not found: {err}", stacklevel=2)
            cf = {"F1": None, "F2": None}
        f_p = 2 * p0 / 3 * sub.period**2
        out.update(F_p=f_p, F1=cf["F1"], F2=cf["F2"],
                   F_p_over_F1=f_p / cf["F1"] if cf["F1"] else None,
                   F_p_over_F2=f_p / cf["F2"] if cf["F2"] else None)
    return out


COLUMNS = ("case", "pressure", "period", "pillar_height", "status", "t_nuc", "t_edge", "anisotropy_20", "merged_20",
           "anisotropy_40", "merged_40", "growth_exponent", "F_p", "F1", "F2", "F_p_over_F1", "F_p_over_F2",
           "contact_radius", "steps", "wall_time", "message")
"""The columns of ``morphology.csv`` (SI units; ``pressure`` the Hertz peak pressure p0 of the
case's load and sphere; ``merged_*`` 0 or 1)."""


def _rows(diagnostics):
    """``{column: array}`` (:func:`filmflow.io.read_diagnostics`) as one dict per accepted step."""
    names = list(diagnostics)
    return [dict(zip(names, map(float, values))) for values in zip(*diagnostics.values())]


def record_case(run_dir, record_dir, name):
    """Write the committed record of one case: ``record_dir/<name>.csv`` (its diagnostics rows,
    one per accepted step, SI units), ``<name>.toml`` (its configuration) and ``<name>.json``
    (status, steps, wall time, message). Returns the three paths; nothing if the run has no
    ``run.nc`` yet."""
    import json
    import shutil

    from .io import read_diagnostics
    from .sweep import write_table

    run_dir, record_dir = pathlib.Path(run_dir), pathlib.Path(record_dir)
    if not (run_dir / "run.nc").exists():
        return []
    record_dir.mkdir(parents=True, exist_ok=True)
    paths = [record_dir / f"{name}.{ext}" for ext in ("csv", "toml", "json")]
    rows = _rows(read_diagnostics(run_dir))
    write_table(rows, paths[0])
    shutil.copyfile(run_dir / "config.toml", paths[1])
    summary = _summary(run_dir)
    keep = {k: summary.get(k) for k in ("status", "message", "steps", "rejected", "iterations", "wall_time",
                                        "wall_time_total", "final_time", "t_nuc", "t_edge", "filmflow_version")}
    if keep["final_time"] is None:  # a run still going or killed: what its rows reached
        keep.update(final_time=rows[-1]["time"], steps=len(rows) - 1)
    paths[2].write_text(json.dumps(keep, indent=1) + "\n")
    return paths


def case_row(record_dir, name):
    """The map's row of the case ``name`` from its record in ``record_dir``
    (:func:`record_case`): the run's status and :func:`metrics` of its diagnostics rows."""
    import json

    from .config import Config

    record_dir = pathlib.Path(record_dir)
    config = Config.from_toml(record_dir / f"{name}.toml")
    summary = json.loads((record_dir / f"{name}.json").read_text())
    rows = read(record_dir / f"{name}.csv")
    row = {"case": name, "period": config.substrate.period, "pillar_height": config.substrate.pillar_height,
           "status": summary.get("status"), "t_edge": summary.get("t_edge"),
           "steps": summary.get("steps"), "wall_time": summary.get("wall_time_total") or summary.get("wall_time"),
           "message": summary.get("message", "")}
    row.update(metrics(rows, config))
    return row


def table(record_dir):
    """Every case recorded in ``record_dir`` as the map's rows (:data:`COLUMNS`), written to
    ``record_dir/morphology.csv``; returns the rows."""
    from .sweep import write_table

    record_dir = pathlib.Path(record_dir)
    names = sorted(p.stem for p in record_dir.glob("*.toml"))
    rows = [{k: r.get(k) for k in COLUMNS} for r in (case_row(record_dir, n) for n in names)]
    if rows:
        write_table(rows, record_dir / "morphology.csv")
    return rows


def study(out_dir, record_dir=None, periods=PERIODS, pressures=PRESSURES, setting="medium", workers=2, log=print):
    """Run the map (:func:`sweep`) under ``out_dir`` as a Dask sweep with ``workers`` processes
    (completed cases reused, killed ones resumed), record each case into ``record_dir``
    (default ``out_dir/records``; :func:`record_case`) and write its ``morphology.csv``
    (:func:`table`); return the rows."""
    return table(run_recorded(sweep(periods, pressures, setting), out_dir, record_dir, workers, log))


def run_recorded(sw, out_dir, record_dir=None, workers=2, log=print, fields=False):
    """Run the sweep ``sw`` under ``out_dir`` and record each case, finished or not, into
    ``record_dir`` (default ``out_dir/records``; :func:`record_case`; with ``fields`` also its
    reduced fields at the :data:`LEVELS` in ``<name>_fields``, :func:`filmflow.records.reduce_run`);
    return ``record_dir``."""
    from .records import reduce_run
    from .sweep import run_sweep

    out_dir = pathlib.Path(out_dir)
    record_dir = out_dir / "records" if record_dir is None else pathlib.Path(record_dir)
    try:
        run_sweep(sw, out_dir, workers=workers, log=log)
    finally:  # a stopped sweep keeps what its cases reached
        for c in sw.cases:
            if record_case(out_dir / c.name, record_dir, c.name) and fields:
                reduce_run(out_dir / c.name, record_dir / f"{c.name}_fields", levels=LEVELS)
    return record_dir


def _summary(run_dir):
    import json

    path = pathlib.Path(run_dir, "summary.json")
    return json.loads(path.read_text()) if path.exists() else {"status": "running or killed"}


def read(path):
    """The rows of a morphology.csv or a case record's CSV (numbers as floats, empty cells as None)."""
    from .sweep import read_table

    return read_table(path)


def figure(rows, path):
    """The map as a figure: (a, b) the anisotropy at r_cl_axis = 20 and 40 h_p and (c) the
    growth exponent of sqrt(A_dry) against d_p / h_p, one line per contact pressure (open
    markers: the level was passed by joining dry film outside the spot); (d) the anisotropy at
    20 h_p and (e) the growth exponent against F_p / F2, where the pressures fall on one curve
    if the force per pillar against the cell's critical force decides the quantity. Returns
    ``[path]``."""
    from .plots import _save, new_figure

    def value(r, key):
        return np.nan if r.get(key) is None else r[key]

    def points(ax, x, y, colour, joined=None, label=None):
        ax.plot(x, y, "o-", color=colour, label=label)
        if joined is not None:
            ax.plot(x[joined], y[joined], "o", mfc="white", color=colour)

    fig = new_figure(18.0, 3.8)
    axes = [fig.add_subplot(1, 5, k + 1) for k in range(5)]
    for i, p in enumerate(sorted({r["pressure"] for r in rows})):
        mine = sorted((r for r in rows if r["pressure"] == p), key=lambda r: r["period"])
        colour, label = f"C{i}", f"p0 = {p / 1e3:.0f} kPa"
        d = np.array([r["period"] / r["pillar_height"] for r in mine])
        f = np.array([value(r, "F_p_over_F2") for r in mine])
        beta = np.array([value(r, "growth_exponent") for r in mine])
        for ax, level in zip(axes[:2], LEVELS):
            y = np.array([value(r, f"anisotropy_{level}") for r in mine])
            joined = np.array([bool(r.get(f"merged_{level}")) for r in mine])
            points(ax, d, y, colour, joined, label=label)
            if level == LEVELS[0]:
                points(axes[3], f, y, colour, joined)
        points(axes[2], d, beta, colour, label=label)
        points(axes[4], f, beta, colour)
    for ax, level in zip(axes[:2], LEVELS):
        ax.axhline(math.sqrt(2), color="grey", lw=0.8, ls="--")
        ax.set_ylabel(f"r_cl_axis / r_cl_diagonal at r_cl_axis = {level} h_p")
    axes[0].text(0.02, math.sqrt(2), " diamond", va="bottom", fontsize=8, transform=axes[0].get_yaxis_transform())
    axes[3].axhline(math.sqrt(2), color="grey", lw=0.8, ls="--")
    axes[3].set_ylabel(f"anisotropy at {LEVELS[0]} h_p")
    for ax in axes[2::2]:
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_ylabel("beta: sqrt(A_dry) ~ (t - t_nuc)^beta")
    for ax in axes[3:]:
        ax.axvline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("F_p / F2")
    ticks = sorted({round(r["period"] / r["pillar_height"]) for r in rows})
    for ax in axes:
        ax.set_xscale("log")
    for ax in axes[:3]:
        ax.set_xlabel("d_p / h_p")
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.minorticks_off()
    for ax, tag in zip(axes, "abcde"):
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    axes[0].legend(fontsize=8)
    return _save(fig, path)


def study_parser(prog, description, table_name):
    """The command line of a study over recorded cases: ``--out``, ``--records``, ``--workers``."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--out", required=True, help="folder of the case runs")
    parser.add_argument("--records", help=f"folder of the per-case records, {table_name}.csv and {table_name}.png "
                                          "(default OUT/records)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    return parser


def main(argv=None):
    args = study_parser("python -m filmflow.morphology", "Map the dry spot's shape and growth over the pillar "
                        "period and the contact pressure at a = 80 um.", "morphology").parse_args(argv)
    rows = study(args.out, args.records, workers=args.workers)
    figure(rows, pathlib.Path(args.records or pathlib.Path(args.out) / "records") / "morphology.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
