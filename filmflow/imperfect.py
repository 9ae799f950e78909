"""Imperfect arrays: how much the pillars' scatter moves the dry spot's growth and shape.

The paper explains the irregular spots of its dense arrays (its Fig. 4b) by the arrays'
imperfections: where the pillars stand a little further apart, the elastomer presses the film
in that cell harder, the cell drains first, and the spot grows by taking the cells that dry
first. This study runs the morphology map's case (:func:`filmflow.morphology.case`: the paper's
pillars, the chosen isotherm, the 5 um defect, a = 80 um at p0 = 145 kPa) on the full plane
(no mirror planes, since the jitter breaks them) with every pillar's centre moved by up to
``+-amplitude d_p`` in x and y, its radius by up to ``+-amplitude r_p`` and its height by up to
``+-amplitude h_p`` (independent uniform draws, :func:`elastic.topography.jittered_square_array`),
over amplitudes and seeds, on a dense and a sparse period. Each case is reduced to the
morphology map's quantities (:func:`filmflow.morphology.metrics`: t_nuc, the anisotropy at 20
and 40 h_p, beta of ``sqrt(A_dry) ~ (t - t_nuc)^beta``) and t_edge, the time the dry region
reaches the contact edge; the perfect array's values are the map's (the full plane and the
quarter agree on the perfect array to 0.4% in t_edge, docs/reproduction.md section 5).

The anisotropy of a full-plane run is measured along +x and the +x = +y diagonal only (the
diagnostics' rays); :func:`spot_extents` gives the dry spot's extent along all four half-axes
and four half-diagonals of a record's snapshot, whose spread says how far one ray speaks for
the spot.

``study(out_dir)`` runs the cases as a Dask sweep (completed cases reused, killed ones
resumed), keeps each case's record (its diagnostics rows and configuration,
:func:`filmflow.morphology.record_case`, and the fields at the Fig. 5 moments,
:func:`filmflow.records.reduce_run`) and rebuilds ``imperfect.csv``; ``python -m
filmflow.imperfect --out DIR`` is the command.
"""

import math
import pathlib

import numpy as np

from . import morphology

PERIODS = (15e-6, 50e-6)
"""Pillar periods d_p (m): the map's densest array with a spot (dense regime) and its sparse one."""
AMPLITUDES = (0.1, 0.05)
"""Jitter amplitudes (fraction of d_p, r_p and h_p), the larger first. At 0.1 the 15 um array's
widest pillar foot plus its shift, 6.6 um, stays inside the half period, 7.5 um."""
SEEDS = (1, 2, 3)
PRESSURE = 145e3
"""Hertz peak pressure p0 (Pa), the paper's."""
OUTPUT_EVERY = 5
"""Steps between field snapshots (the records keep a few of them)."""


def case(period, amplitude, seed, pressure=PRESSURE, setting="medium"):
    """The morphology map's case of period ``period`` (m) and peak pressure ``pressure`` (Pa) on
    the full plane, its pillars jittered by ``amplitude`` (module docstring; 0 <= amplitude < 1)
    with the random ``seed``."""
    if not (0 <= amplitude < 1):
        raise ValueError(f"amplitude = {amplitude!r} must be in [0, 1) (a fraction of d_p, r_p and h_p)")
    base = morphology.case(period, pressure, setting)
    sub = base.substrate
    return base.updated({
        "domain": {"symmetry": "none"},
        "substrate": {"jitter_position": amplitude * sub.period, "jitter_radius": amplitude * sub.pillar_radius,
                      "jitter_height": amplitude * sub.pillar_height, "seed": seed},
        "output": {"every": OUTPUT_EVERY},
    })


def case_name(period, amplitude, seed, pressure=PRESSURE):
    """``dp015_p145_j10_s1``: d_p in um, p0 in kPa, the amplitude in percent, the seed."""
    return f"{morphology.case_name(period, pressure)}_j{round(amplitude * 100):02d}_s{seed}"


def sweep(periods=PERIODS, amplitudes=AMPLITUDES, seeds=SEEDS, pressure=PRESSURE, setting="medium"):
    """The study's cases as a :class:`filmflow.sweep.Sweep`, ordered amplitude, seed, period (a
    sweep stopped early has the larger amplitude on both periods)."""
    from .sweep import Case, Sweep

    cases = tuple(Case(case_name(d, a, s, pressure), {"amplitude": a, "seed": s, "substrate.period": d},
                       case(d, a, s, pressure, setting))
                  for a in amplitudes for s in seeds for d in periods)
    return Sweep(cases, ("amplitude", "seed", "substrate.period"), "product",
                 {"amplitude": list(amplitudes), "seed": list(seeds), "substrate.period": list(periods)})


COLUMNS = ("case", "period", "amplitude", "seed", "pressure", "status", "t_nuc", "t_spot", "t_edge", "anisotropy_20",
           "merged_20", "anisotropy_40", "merged_40", "rays_anisotropy_20", "rays_spread_20", "rays_anisotropy_40",
           "rays_spread_40", "growth_exponent", "steps", "wall_time", "message")
"""The columns of ``imperfect.csv`` (SI units; amplitude a fraction; the perfect array's rows
have amplitude 0 and seed 0). ``t_nuc``: the first dry cell anywhere; ``t_spot``: the first
at the defect (the dry spot grown from the origin). ``rays_*`` from the record's fields (:func:`extents_at`, at the
first snapshot past the level, every :data:`OUTPUT_EVERY` steps): ``rays_anisotropy`` the mean
extent along the four half-axes over that along the four half-diagonals, ``rays_spread``
``(max - min) / mean`` of the four half-axes' extents (0 on a perfect array)."""


def case_row(record_dir, name):
    """The study's row of the case ``name`` recorded in ``record_dir`` (a morphology-map record
    is a perfect array's row)."""
    from .config import Config

    record_dir = pathlib.Path(record_dir)
    sub = Config.from_toml(record_dir / f"{name}.toml").substrate
    row = morphology.case_row(record_dir, name)
    row.update(amplitude=sub.jitter_position / sub.period, seed=sub.seed if sub.jittered else 0,
               t_spot=next((r["time"] for r in morphology.read(record_dir / f"{name}.csv") if r["A_spot"] > 0), None))
    fields = record_dir / f"{name}_fields"
    for level in morphology.LEVELS:
        found = extents_at(fields, level * sub.pillar_height) if fields.exists() else None
        if found is not None:
            axes, diagonals = found[1][0::2], found[1][1::2]
            row[f"rays_anisotropy_{level}"] = float(axes.mean() / diagonals.mean())
            row[f"rays_spread_{level}"] = float(np.ptp(axes) / axes.mean())
    return {k: row.get(k) for k in COLUMNS}


def table(record_dir, perfect_dir=None):
    """Every case recorded in ``record_dir``, and the perfect arrays of the same periods and
    pressures recorded in ``perfect_dir`` (the morphology map's records), as the study's rows,
    written to ``record_dir/imperfect.csv``; returns the rows."""
    from .sweep import write_table

    record_dir = pathlib.Path(record_dir)
    rows = [case_row(record_dir, p.stem) for p in sorted(record_dir.glob("*.toml"))]
    if perfect_dir is not None:
        wanted = {morphology.case_name(r["period"], r["pressure"]) for r in rows}
        rows += [case_row(perfect_dir, n) for n in sorted(wanted) if pathlib.Path(perfect_dir, f"{n}.toml").exists()]
    rows.sort(key=lambda r: (r["period"], r["amplitude"], r["seed"]))
    if rows:
        write_table(rows, record_dir / "imperfect.csv")
    return rows


def study(out_dir, record_dir=None, perfect_dir=None, periods=PERIODS, amplitudes=AMPLITUDES, seeds=SEEDS,
          workers=2, log=print):
    """Run the study (:func:`sweep`) under ``out_dir`` with ``workers`` processes, record each
    case into ``record_dir`` (default ``out_dir/records``): its diagnostics and configuration
    (:func:`filmflow.morphology.record_case`) and its reduced fields in ``<name>_fields``
    (:func:`filmflow.records.reduce_run`); write ``imperfect.csv`` (:func:`table`, with the
    perfect arrays from ``perfect_dir``); return the rows."""
    sw = sweep(periods, amplitudes, seeds)
    return table(morphology.run_recorded(sw, out_dir, record_dir, workers, log, fields=True), perfect_dir)


def spot_extents(x, y, spot):
    """The extent (m) of the boolean ``spot`` mask (indexed ``[x, y]`` on the cell centres
    ``x``, ``y``, m) from the origin along the rays at 0, 45, ..., 315 degrees: the distance
    of the farthest sample on the ray, connected to the origin through the spot. An array of 8."""
    from scipy.interpolate import RegularGridInterpolator

    step = min(np.diff(x).min(), np.diff(y).min()) / 2
    reach = min(-x[0], x[-1], -y[0], y[-1])
    r = np.arange(0.0, reach, step)
    inside = RegularGridInterpolator((x, y), spot.astype(float), method="nearest", bounds_error=False,
                                     fill_value=0.0)
    out = []
    for k in range(8):
        phi = k * math.pi / 4
        on = inside(np.column_stack([r * math.cos(phi), r * math.sin(phi)])) > 0.5
        out.append(r[np.argmin(on)] if not on.all() else r[-1])
    return np.array(out)


def extents_at(run_dir, radius):
    """``(time, extents)`` at the first field snapshot of the run (or record) in ``run_dir``
    with ``r_cl_axis >= radius`` (m): :func:`spot_extents` of its dry spot (the dry base plane
    connected to the origin, :func:`filmflow.diagnostics.spot_mask`, with the pillar tops it
    surrounds filled in, so that a ray does not stop at a pillar inside the spot); None if no
    snapshot reached ``radius``."""
    from types import SimpleNamespace

    import scipy.ndimage

    from .config import Config
    from .diagnostics import dry_threshold, spot_mask
    from .io import snapshot_at_radius

    frame = snapshot_at_radius(run_dir, radius)
    if frame is None:
        return None
    config = Config.from_toml(pathlib.Path(run_dir) / "config.toml")
    x, y = frame["x"].values, frame["y"].values
    h = frame["h"].transpose("x", "y").values
    topography = frame["topography"].transpose("x", "y").values
    spot = spot_mask(SimpleNamespace(x=x, y=y), h, topography, dry_threshold(config))
    return float(frame["time"]), spot_extents(x, y, scipy.ndimage.binary_fill_holes(spot))


def figure(rows, path):
    """(a) t_edge, (b) the anisotropy at 20 h_p (along +x and the +x = +y diagonal), (c) the
    spread of the spot's reach over the four half-axes at 20 h_p (``rays_spread_20``) and (d)
    the growth exponent against the jitter amplitude, one colour per period, every seed a
    marker (amplitude 0: the perfect array, from the quarter). Returns ``[path]``."""
    from .plots import _save, new_figure

    keys = ("t_edge", "anisotropy_20", "rays_spread_20", "growth_exponent")
    labels = ("t_edge (s)", "r_cl_axis / r_cl_diagonal at 20 h_p", "(max - min) / mean of the half-axes' reach at 20 h_p",
              "beta: sqrt(A_dry) ~ (t - t_nuc)^beta")
    fig = new_figure(15.0, 3.6)
    axes = [fig.add_subplot(1, len(keys), k + 1) for k in range(len(keys))]
    for i, d in enumerate(sorted({r["period"] for r in rows})):
        mine = [r for r in rows if r["period"] == d]
        for ax, key in zip(axes, keys):
            pts = np.array([(r["amplitude"], r[key]) for r in mine if r.get(key) is not None]).reshape(-1, 2)
            ax.plot(pts[:, 0] * 100, pts[:, 1], "o", color=f"C{i}", alpha=0.8,
                    label=f"d_p = {d * 1e6:.0f} um" if key == keys[0] else None)
    for ax, label, tag in zip(axes, labels, "abcd"):
        ax.set_xlabel("jitter amplitude (% of d_p, r_p, h_p)")
        ax.set_ylabel(label, fontsize=8)
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    axes[1].axhline(math.sqrt(2), color="grey", lw=0.8, ls="--")
    axes[3].axhline(1.0, color="grey", lw=0.8, ls="--")
    axes[0].legend(fontsize=8)
    return _save(fig, path)


def shapes(record_dir, names, path):
    """The film thickness at r_cl_axis = 20 and 40 h_p of the recorded cases ``names`` (their
    ``<name>_fields`` records in ``record_dir``), one row each
    (:func:`filmflow.plots.figure5`), written to ``path``; returns ``[path]``."""
    import shutil

    from .config import Config
    from .plots import figure5

    record_dir = pathlib.Path(record_dir)
    labels = []
    for name in names:
        sub = Config.from_toml(record_dir / f"{name}.toml").substrate
        labels.append(f"{sub.period * 1e6:.0f} um, jitter {sub.jitter_position / sub.period:.0%}, "
                      f"seed {sub.seed}")
    (drawn,) = figure5(record_dir, [f"{n}_fields" for n in names], levels=morphology.LEVELS, labels=labels)
    return [pathlib.Path(shutil.move(drawn, path))]


def main(argv=None):
    parser = morphology.study_parser("python -m filmflow.imperfect", "Run the paper's case at a = 80 um on "
                                     "jittered pillar arrays (full plane) and tabulate the spread of t_edge and "
                                     "the shape.", "imperfect")
    parser.add_argument("--perfect", help="folder of the morphology map's records (the perfect arrays' rows)")
    args = parser.parse_args(argv)
    rows = study(args.out, args.records, args.perfect, workers=args.workers)
    figure(rows, pathlib.Path(args.records or pathlib.Path(args.out) / "records") / "imperfect.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
