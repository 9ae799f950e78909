"""The unknown wetting energetics (W, the isotherm's exponents, h*) mapped at the paper's scale.

The paper gives its contact angle (30 +- 10 deg) but neither its disjoining-pressure parameters
nor its interfacial energies, which it says are not accurately known. This module runs the
flat-substrate case at the paper's contact (a = 250 um, R = 2 mm, F = 18.9 mN, the paper
setting's defect and start) on the axisymmetric solver (filmflow.axisymmetric) over a table of
isotherms, and reduces each run to the quantities the choice is made by
(docs/calibration.md states the criteria):

- ``t_nuc``: the first dry ring (s); ``t_edge``: the spot's edge reaches the contact edge (s);
- ``t_outside``: the first dry film that is not part of the spot grown from the defect (s),
  with the spot's radius ``r_spot_outside`` (m) and the radius ``r_outside`` (m) where it
  opened;
- ``t_merge`` (s): the spot first reaches dry film that formed outside it (a dry band the
  front's collected liquid wets again before the front arrives does not count);
  ``r_own`` (m) the radius it reached by its own growth before that (or the contact radius a, if
  it reached the edge first), ``own_fraction = r_own / a``;
- ``ahead_fraction``: the innermost dry film outside the spot while it grew by itself, over a
  (about 1: only the contact's drained rim; below 0.9: rings opened in the film ahead);
- ``speed``: the spot's mean growth rate dr_cl/dt (m/s) over its own growth, from twice the
  defect radius to ``r_own``, and ``growth_exponent`` beta of ``r_cl ~ (t - t_nuc)^beta`` fitted
  over the same range (beta > 1: the spot accelerates, as the paper's flat case in its Fig. 7b);
- ``zone_cells``: the contact-line zone ``E* h*^2 / W`` in cells of the plane grid.

``study(out_dir)`` runs a table (each case in its own folder, reused when already complete)
and writes ``calibration.csv``; ``python -m filmflow.calibration --out DIR`` is the command.
"""

import argparse
import math
import pathlib

import numpy as np

from .paper import case_config

# The isotherms of the study: W (J/m^2) from the single-interface value at 30 deg
# (gamma_L (1 - cos 30 deg) = 2.95 mJ/m^2) to three times it (above 8.85 mJ/m^2 no precursor up to
# 100 nm keeps the contact-line zone over two plane cells: E* h*^2 / W < 1.25 um), the exponent
# pairs of the thin-film literature, and precursors from 50 nm (the paper setting's) to 100 nm
# (a tenth of the pillar height).
ENERGIES = (2.95e-3, 5.9e-3, 8.85e-3)
EXPONENTS = ((3.0, 2.0), (4.0, 3.0), (9.0, 3.0))
PRECURSORS = (50e-9, 70e-9, 100e-9)
# The plane grid the chosen isotherm must be resolved on (the paper setting's dx).
PLANE_DX = 0.625e-6
END = 40.0


def case(energy, exponents, precursor, dx=PLANE_DX, defect_radius=5e-6, end=END):
    """The paper's flat case at a = 250 um on rings of ``dx`` (m), with spreading energy
    ``energy`` (J/m^2), ``exponents`` (n, m) and precursor ``precursor`` (m); the defect keeps
    the paper setting's contact angle (90 deg: W_d = gamma_L = 22 mJ/m^2) unless that is below
    the background W, where it is raised to 1.5 W."""
    base = case_config(math.inf, "full")
    half_width = base.domain.half_width
    defect_energy = max(base.defect.spreading_energy(base.wetting.surface_tension), 1.5 * energy)
    return base.updated({
        "domain": {"symmetry": "axisymmetric", "cells": 2 * round(half_width / dx)},
        "time": {"end": end},
        "output": {"every": 1},
        "wetting": {"adhesion_energy": energy, "exponents": list(exponents), "precursor": precursor},
        "defect": {"radius": defect_radius, "adhesion_energy": defect_energy},
    })


def case_name(energy, exponents, precursor, dx=PLANE_DX, defect_radius=5e-6):
    """Folder name: ``W2.95_n3m2_h50_dx0.625_d5`` (mJ/m^2, nm, um)."""
    n, m = exponents
    return (f"W{energy * 1e3:.2f}_n{n:g}m{m:g}_h{precursor * 1e9:g}_dx{dx * 1e6:g}"
            f"_d{defect_radius * 1e6:g}")


def _outside_bands(ds, r_cl, threshold):
    """(k_merge, r_inner): the first step at which the spot reaches dry film that lay outside it
    at the step before (its radius passes the inner edge of a dry band that was not part of it),
    or None; and, per step, the inner edge (m) of the innermost dry band outside the spot (inf
    when there is none). A band that the front's collected liquid wets again before the front
    arrives is not a merge (the plane code's area test, diagnostics.merged, would count it)."""
    r = ds.x.values
    inner = np.full(len(r_cl), np.inf)
    k_merge = None
    for k in range(len(r_cl)):
        h = ds.h.isel(time=k).values.ravel()
        if not np.isfinite(h).all():
            continue
        outside = (h < threshold) & (r > r_cl[k] + (r[1] - r[0]))
        if outside.any():
            inner[k] = r[outside][0]
        if k_merge is None and k + 1 < len(r_cl) and r_cl[k + 1] >= inner[k]:
            k_merge = k + 1
    return k_merge, inner


def metrics(ds, config):
    """The reduced quantities of one axisymmetric run (see the module docstring)."""
    from .diagnostics import dewetting_summary, dry_threshold

    t = ds.time.values
    rows = [{k: float(ds[k].values[i]) for k in ("time", "A_dry", "A_spot", "r_cl_axis", "r_cl_diagonal",
                                                 "contact_radius")} for i in range(len(t))]
    summary = dewetting_summary(rows, config.substrate.pillar_height)
    outside = ds.A_dry.values - ds.A_spot.values
    k_out = np.flatnonzero(outside > 0)
    r_out = r_spot_out = t_out = None
    if k_out.size:
        k = int(k_out[0])
        t_out, r_spot_out = float(t[k]), float(ds.r_cl_axis.values[k])
        # the snapshot at that step: where the film outside the spot first dried
        h = ds.h.isel(time=k).values.ravel()
        if np.isfinite(h).all():
            r = ds.x.values
            dry = h < dry_threshold(config)
            beyond = dry & (r > r_spot_out)
            r_out = float(r[beyond][0]) if beyond.any() else None
    r_cl = ds.r_cl_axis.values
    a = float(np.nanmedian(ds.contact_radius.values))
    # the spot's own growth: from twice the defect radius until it first merges with dry film
    # from outside (its radius then jumps) or reaches the edge
    k_merge, inner = _outside_bands(ds, r_cl, dry_threshold(config))
    t_merge = float(t[k_merge]) if k_merge is not None else None
    stop = k_merge - 1 if k_merge is not None else len(t) - 1
    r_own = float(min(r_cl[stop], a)) if summary["t_edge"] is not None or k_merge is not None else float(r_cl[-1])
    r0 = 2 * config.defect.radius
    grow = np.flatnonzero(r_cl[: stop + 1] >= r0)
    # the innermost dry film outside the spot while it grew by itself: ~a is the contact's rim
    ahead = float(np.min(inner[: stop + 1]) / a)
    speed = exponent = None
    if grow.size >= 2 and t[grow[-1]] > t[grow[0]]:
        speed = float((r_cl[grow[-1]] - r_cl[grow[0]]) / (t[grow[-1]] - t[grow[0]]))
    if grow.size >= 4 and summary["t_nuc"] is not None:
        # r_cl ~ (t - t_nuc)^beta over the own growth: beta > 1 accelerates (the paper's Fig. 7b)
        tt = t[grow] - summary["t_nuc"]
        ok = tt > 0
        if ok.sum() >= 4:
            exponent = float(np.polyfit(np.log(tt[ok]), np.log(r_cl[grow][ok]), 1)[0])
    w = config.wetting
    zone = config.elastomer.contact_modulus * w.precursor**2 / w.spreading_energy
    return dict(t_nuc=summary["t_nuc"], t_edge=summary["t_edge"], t_outside=t_out, r_spot_outside=r_spot_out,
                r_outside=r_out, t_merge=t_merge, r_own=r_own, own_fraction=r_own / a, speed=speed,
                growth_exponent=exponent, ahead_fraction=ahead if math.isfinite(ahead) else None,
                r_cl_end=float(r_cl[-1]), t_end=float(t[-1]),
                contact_radius=a, zone_cells=zone / PLANE_DX)


def table(energies=ENERGIES, exponents=EXPONENTS, precursors=PRECURSORS, dx=PLANE_DX, defect_radius=5e-6):
    """The product table of cases as ``[(name, values dict, Config)]``."""
    out = []
    for e in energies:
        for nm in exponents:
            for h in precursors:
                values = dict(energy=e, n=nm[0], m=nm[1], precursor=h, dx=dx, defect_radius=defect_radius)
                out.append((case_name(e, nm, h, dx, defect_radius), values, case(e, nm, h, dx, defect_radius)))
    return out


def _run_one(args):
    name, values, config, out_dir = args
    from .io import open_run
    from .sweep import run_case

    summary = run_case(config, out_dir / name)
    row = {"case": name, **values, "status": summary.get("status"), "steps": summary.get("steps"),
           "iterations": summary.get("iterations"), "wall_time": summary.get("wall_time")}
    if summary.get("status") == "completed":
        with open_run(out_dir / name) as ds:
            row.update(metrics(ds.load(), config))
    else:
        row["message"] = summary.get("message", "")
    return row


COLUMNS = ("case", "energy", "n", "m", "precursor", "dx", "defect_radius", "status", "t_nuc", "t_outside",
           "r_spot_outside", "r_outside", "t_merge", "r_own", "own_fraction", "t_edge", "speed",
           "growth_exponent", "ahead_fraction",
           "r_cl_end", "t_end", "contact_radius", "zone_cells",
           "steps", "iterations", "wall_time", "message")


def study(out_dir, cases=None, workers=1, log=print):
    """Run ``cases`` (default :func:`table`) under ``out_dir`` with ``workers`` processes and
    write ``out_dir/calibration.csv`` (one row per case, :data:`COLUMNS`, SI units); returns
    the rows. A case already complete in its folder is reused."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = table() if cases is None else cases
    jobs = [(name, values, config, out_dir) for name, values, config in cases]
    rows = []
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers) as pool:
            for row in pool.map(_run_one, jobs):
                rows.append(row)
                log(_line(row))
                write(rows, out_dir / "calibration.csv")
    else:
        for job in jobs:
            rows.append(_run_one(job))
            log(_line(rows[-1]))
            write(rows, out_dir / "calibration.csv")
    return rows


def _line(row):
    def f(key, scale=1.0, fmt=".3g"):
        v = row.get(key)
        return "-" if v is None else format(v * scale, fmt)

    return (f"{row['case']}: {row['status']}, t_nuc {f('t_nuc')} s, t_outside {f('t_outside')} s at r_spot "
            f"{f('r_spot_outside', 1e6)} um, t_edge {f('t_edge')} s, speed {f('speed', 1e6)} um/s, "
            f"{row.get('wall_time') or 0:.0f} s wall")


def write(rows, path):
    """Rows as CSV in the order of :data:`COLUMNS` (None as an empty cell;
    :func:`filmflow.sweep.write_table`)."""
    from .sweep import write_table

    write_table([{k: row.get(k) for k in COLUMNS} for row in rows], path)


def read(path):
    """The rows of a calibration.csv (numbers as floats, empty cells as None)."""
    from .sweep import read_table

    return read_table(path)


def plot_map(rows, path):
    """The study as a figure: one panel per exponent pair, W (mJ/m^2) across, h* (nm) up; each
    case a square coloured by how far the spot grew by itself (``own_fraction``), labelled
    with t_edge (s) and its own speed (um/s); a cross where the contact-line zone spans fewer
    than 2 plane cells (the plane grid would pin the line). Returns ``[path]``."""
    from matplotlib import cm, colors
    from matplotlib.patches import Rectangle

    from .plots import _save, new_figure

    pairs = sorted({(r["n"], r["m"]) for r in rows})
    fig = new_figure(4.2 * len(pairs), 4.0)
    norm = colors.Normalize(0, 1)
    cmap = cm.viridis
    energies = sorted({r["energy"] for r in rows})
    precursors = sorted({r["precursor"] for r in rows})
    for i, (n, m) in enumerate(pairs):
        ax = fig.add_subplot(1, len(pairs), i + 1)
        for r in rows:
            if (r["n"], r["m"]) != (n, m):
                continue
            x, y = energies.index(r["energy"]), precursors.index(r["precursor"])
            own = r.get("own_fraction")
            face = "lightgrey" if own is None else cmap(norm(own))
            ax.add_patch(Rectangle((x - 0.45, y - 0.45), 0.9, 0.9, color=face))
            edge = "-" if r.get("t_edge") is None else f"{r['t_edge']:.3g} s"
            speed = "" if r.get("speed") is None else f"\n{r['speed'] * 1e6:.3g} um/s"
            dark = own is not None and own < 0.6
            ax.text(x, y, edge + speed, ha="center", va="center", fontsize=7, color="white" if dark else "black")
            if r.get("zone_cells") is not None and r["zone_cells"] < 2:
                ax.plot([x - 0.45, x + 0.45], [y - 0.45, y + 0.45], color="red", lw=0.8)
                ax.plot([x - 0.45, x + 0.45], [y + 0.45, y - 0.45], color="red", lw=0.8)
        ax.set_xlim(-0.5, len(energies) - 0.5)
        ax.set_ylim(-0.5, len(precursors) - 0.5)
        ax.set_xticks(range(len(energies)), [f"{e * 1e3:.3g}" for e in energies])
        ax.set_yticks(range(len(precursors)), [f"{h * 1e9:.0f}" for h in precursors])
        ax.set_xlabel("W (mJ/m$^2$)")
        if i == 0:
            ax.set_ylabel("h* (nm)")
        ax.set_title(f"exponents (n, m) = ({n:g}, {m:g})")
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=fig.axes, label="r_own / a: the spot's own growth", shrink=0.85)
    fig.suptitle("Flat substrate, a = 250 um (axisymmetric): t_edge and the spot's own speed; "
                 "x = contact-line zone under 2 cells", fontsize=9)
    return _save(fig, path, tight=False)


def plot_growth(out_dir, names, path, labels=None):
    """r_cl(t) of the runs ``names`` under ``out_dir``, the first dry film outside the spot
    marked (o) and the spot's first merge with it (x). Returns ``[path]``."""
    from .io import open_run
    from .plots import _save, new_figure

    fig = new_figure(6.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for k, name in enumerate(names):
        with open_run(pathlib.Path(out_dir) / name) as ds:
            t, r_cl = ds.time.values, ds.r_cl_axis.values
            outside = ds.A_dry.values - ds.A_spot.values
            a = float(np.nanmedian(ds.contact_radius.values))
        line, = ax.plot(t, r_cl / a, label=(labels or names)[k])
        k_out = np.flatnonzero(outside > 0)
        if k_out.size:
            ax.plot(t[k_out[0]], r_cl[k_out[0]] / a, "o", color=line.get_color())
    ax.axhline(1.0, color="grey", lw=0.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("r_cl / a")
    ax.legend(fontsize=7)
    ax.set_title("Flat substrate, a = 250 um: the spot's radius (o: first dry film outside it)", fontsize=9)
    return _save(fig, path)


def passes(row, dx=PLANE_DX):
    """Which of the criteria of docs/calibration.md a row meets: {"own", "speed", "zone"}
    (criterion 3, the film ahead, is reported, not scored: see the docs)."""
    out = set()
    if row.get("own_fraction") is not None and row["own_fraction"] >= 0.8:
        out.add("own")
    if row.get("speed") is not None and 10e-6 <= row["speed"] <= 40e-6:
        out.add("speed")
    if row.get("zone_cells") is not None and row["zone_cells"] * PLANE_DX / dx >= 2:
        out.add("zone")
    return out


def markdown(rows):
    """The rows as a Markdown table (mJ/m^2, nm, s, um/s)."""
    def f(v, scale=1.0, digits=3):
        return "-" if v is None else f"{v * scale:.{digits}g}"

    lines = ["| W (mJ/m^2) | (n, m) | h* (nm) | zone (cells) | t_nuc (s) | t_outside (s) | innermost dry "
             "outside / a | r_own / a | speed (um/s) | beta | t_edge (s) | criteria 1, 2, 4 |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ok = passes(r)
        mark = "".join("y" if k in ok else "n" for k in ("own", "speed", "zone"))
        lines.append(f"| {f(r['energy'], 1e3)} | ({r['n']:g}, {r['m']:g}) | {f(r['precursor'], 1e9)} | "
                     f"{f(r.get('zone_cells'))} | {f(r.get('t_nuc'))} | {f(r.get('t_outside'))} | "
                     f"{f(r.get('ahead_fraction'), 1, 2)} | {f(r.get('own_fraction'), 1, 2)} | "
                     f"{f(r.get('speed'), 1e6)} | {f(r.get('growth_exponent'), 1, 2)} | {f(r.get('t_edge'))} | "
                     f"{mark} |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m filmflow.calibration",
                                     description="Map the wetting energetics on the axisymmetric solver at a = 250 um.")
    parser.add_argument("--out", required=True, help="folder of the case runs and calibration.csv")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    args = parser.parse_args(argv)
    study(args.out, workers=args.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
