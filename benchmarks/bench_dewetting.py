"""Dewetting benchmarks: grid convergence of the dry spot, and the cost of the paper's cases.

    python benchmarks/bench_dewetting.py convergence [--cells 64,128]
    python benchmarks/bench_dewetting.py full-step [--steps 1]
    python benchmarks/bench_dewetting.py cases DIR
    python benchmarks/bench_dewetting.py solver-tolerance [--tolerances 1e-5,1e-4] [--cases 25,flat]

``convergence`` runs :func:`filmflow.paper.small_flat_case` at each resolution and prints
sqrt(A_spot) and r_cl_axis at common times (interpolated) with the wall time, steps and
fixed-point iterations. ``full-step`` times the first steps of the full-settings d_p = 25 um
case (the paper's a = 250 um; 410k cells on the quarter) to estimate what a full run costs.
The wall time of ``filmflow paper --figure 7 --setting small`` is measured with the command itself
(it prints it); ``cases DIR`` prints the table of docs/benchmarks.md section 4 from the runs that
command left in DIR. ``solver-tolerance`` runs paper cases at the small setting with each
fixed-point tolerance (``solver.tolerance``) and prints t_nuc, t_edge, the cost, and how far
sqrt(A_spot) lies from the first tolerance's run (interpolated to that run's times): the
largest difference over the largest sqrt(A_spot), and the median relative difference once the
spot has a tenth of its largest size. Resolution warnings are shown (small_flat_case at fewer
than 160 cells under-resolves the contact-line zone).
"""

import argparse
import json
import math
import pathlib
import time

import numpy as np

from filmflow.coupling import CoupledFilm
from filmflow.driver import run
from filmflow.paper import case_config, small_flat_case


def convergence(cells_list, times=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6)):
    table = {}
    for cells in cells_list:
        model = CoupledFilm.from_config(small_flat_case(cells))
        summary = run(model)
        t = np.array([r["time"] for r in summary.rows])
        spot = np.sqrt(np.array([r["A_spot"] for r in summary.rows]))
        axis = np.array([r["r_cl_axis"] for r in summary.rows])
        table[cells] = (np.interp(times, t, spot), np.interp(times, t, axis))
        t_nuc = next((r["time"] for r in summary.rows if r["A_dry"] > 0), None)
        print(f"cells {cells}: dx = {model.grid.dx * 1e6:.2f} um, {summary.steps} steps, "
              f"{summary.iterations} fixed-point iterations, {summary.wall_time:.0f} s, t_nuc = {t_nuc:.3f} s")
    print("t (s) | " + " | ".join(f"sqrt(A_spot) {c} (um)" for c in cells_list) + " | "
          + " | ".join(f"r_cl_axis {c} (um)" for c in cells_list))
    for i, t in enumerate(times):
        print(f"{t:.2f} | " + " | ".join(f"{table[c][0][i] * 1e6:.2f}" for c in cells_list) + " | "
              + " | ".join(f"{table[c][1][i] * 1e6:.2f}" for c in cells_list))


def full_step(steps):
    cfg = case_config(25e-6, "full")
    start = time.perf_counter()
    model = CoupledFilm.from_config(cfg)
    state = model.initial_state()
    print(f"full d_p = 25 um: {model.grid.shape[0]}^2 cells (quarter), set-up {time.perf_counter() - start:.0f} s")
    dt = cfg.time.dt_initial
    for _ in range(steps):
        start = time.perf_counter()
        result = model.step(state, dt)
        print(f"  step dt = {dt:.1e} s: converged {result.converged}, {result.iterations} iterations, "
              f"{time.perf_counter() - start:.0f} s")
        state = result.state if result.converged else state


def _label(period):
    return "flat" if math.isinf(period) else f"d_p = {period * 1e6:.0f} um"


def cases(directory, after=0.4):
    """The docs table of the paper's cases in ``directory`` (one folder per case)."""
    from filmflow import open_run
    from filmflow.paper import PERIODS, case_name

    print("| case | steps (rejected) | fixed-point iterations | wall (s) | t_nuc (s) | t_edge (s) "
          f"| anisotropy at r_cl/h_p = 20 / 40 | r_cl axis, diagonal {after} s after t_nuc (um) |")
    print("|---|---|---|---|---|---|---|---|")
    for period in PERIODS:
        folder = pathlib.Path(directory) / case_name(period)
        if not (folder / "summary.json").exists():
            continue
        s = json.loads((folder / "summary.json").read_text())
        a = s.get("anisotropy") or {}
        ds = open_run(folder)
        t = ds["time"].values
        at = (s["t_nuc"] or math.nan) + after
        axis, diagonal = (1e6 * np.interp(at, t, ds[v].values) for v in ("r_cl_axis", "r_cl_diagonal"))
        name = _label(period)

        def num(x, fmt=".3g"):
            return "-" if x is None else format(x, fmt)

        print(f"| {name} | {s['steps']} ({s['rejected']}) | {s['iterations']} | {s['wall_time']:.0f} "
              f"| {num(s['t_nuc'])} | {num(s['t_edge'])} | {num(a.get('20'), '.2f')} / {num(a.get('40'), '.2f')} "
              f"| {axis:.1f}, {diagonal:.1f} |")


def solver_tolerance(tolerances, periods):
    from filmflow.paper import SETTINGS

    print("| case | solver.tolerance | steps (rejected) | iterations | wall (s) | t_nuc (s) | t_edge (s) "
          "| largest difference of sqrt(A_spot) / its largest value | median relative difference |")
    print("|---|---|---|---|---|---|---|---|---|")
    for period in periods:
        first = None
        for tol in tolerances:
            summary = run(CoupledFilm.from_config(case_config(period, dict(SETTINGS["small"], solver_tolerance=tol))))
            d = summary.dewetting
            t = np.array([r["time"] for r in summary.rows])
            spot = np.sqrt(np.array([r["A_spot"] for r in summary.rows]))
            if first is None:
                first, diff = (t, spot), "- | -"
            else:
                # at the first run's times before either run's end; where the spot has grown
                # to a tenth of its largest size for the median (a dry spot of a few cells
                # changes by whole cells)
                ref_t, ref = first
                inside = ref_t <= min(ref_t[-1], t[-1])
                delta = np.abs(np.interp(ref_t[inside], t, spot) - ref[inside])
                grown = ref[inside] > 0.1 * ref.max()
                diff = f"{delta.max() / ref.max():.3f} | {np.median(delta[grown] / ref[inside][grown]):.4f}"
            print(f"| {_label(period)} | {tol:g} | {summary.steps} ({summary.rejected}) | {summary.iterations} "
                  f"| {summary.wall_time:.0f} | {d['t_nuc']:.4f} | {d['t_edge']:.4f} | {diff} |", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("convergence")
    p.add_argument("--cells", default="64,128")
    p = sub.add_parser("full-step")
    p.add_argument("--steps", type=int, default=1)
    p = sub.add_parser("cases")
    p.add_argument("directory")
    p = sub.add_parser("solver-tolerance")
    p.add_argument("--tolerances", default="1e-5,1e-4")
    p.add_argument("--cases", default="25,flat", help="pillar periods in um, or flat")
    args = parser.parse_args()
    if args.what == "solver-tolerance":
        solver_tolerance([float(x) for x in args.tolerances.split(",")],
                         [math.inf if c == "flat" else float(c) * 1e-6 for c in args.cases.split(",")])
    elif args.what == "convergence":
        convergence([int(c) for c in args.cells.split(",")])
    elif args.what == "cases":
        cases(args.directory)
    else:
        full_step(args.steps)


if __name__ == "__main__":
    main()
