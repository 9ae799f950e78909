"""Sequential fixed point against the monolithic Newton reference, three cases.

    PYTHONPATH=. python benchmarks/bench_compare.py [rigid] [hertz] [dewetting] [--out DIR]
        [--cells N] [--tolerances 1e-4,1e-6] [--reference-tolerance 1e-10]

- ``rigid``: the rigid-sphere squeeze (Taylor), undeformed start, 1 um gap, 32^2 quarter
  cells; secant (sequential) against Newton on the apex equation (monolithic).
- ``hertz``: the soft Hertz squeeze of the demo scaled to a flat substrate, 32^2 quarter
  cells, adaptive steps 10 us -> ~1 ms over 10 ms; fixed-point tolerances 1e-4, 1e-6, 1e-8
  against the Newton reference at 1e-8.
- ``dewetting``: partial wetting (theta = 30 deg, h* = 50 nm, a 60 deg defect at the
  origin) on a pillar array (d_p = 25 um, a = 50 um, the paper's contact pressure), 32^2
  quarter cells (the pillar edge widened to 4 dx, 10 um, to be resolved), to 0.5 s: past
  nucleation. ``--cells N`` sets the full-domain cells of this case (edge width 4 dx).

``--tolerances`` replaces a case's fixed-point sweep, ``--reference-tolerance`` sets Newton's.

Each case writes DIR/<case>/compare.json and the two plots; a table is printed at the end.
Runs take ~1 min (rigid, hertz) and several minutes (dewetting) on one core.
"""

import argparse
import json
import pathlib
import sys

from filmflow.compare import compare, pillar_dewetting
from filmflow.config import Config


def rigid():
    return Config.from_dict({
        "elastomer": {"rigid": True, "radius": 1e-3},
        "load": {"force": 1e-3},
        "domain": {"half_width": 0.5e-3, "cells": 64, "symmetry": "quarter"},
        "time": {"start": "undeformed", "initial_gap": 1e-6, "end": 2e-2, "dt_initial": 1e-4, "dt_max": 5e-3},
        "solver": {"tolerance": 1e-10},
    }), []


def hertz():
    return Config.from_dict({
        "elastomer": {"radius": 0.28e-3},
        "load": {"force": 3.7e-4},
        "domain": {"half_width": 80e-6, "cells": 64, "symmetry": "quarter"},
        "time": {"end": 1e-2, "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-5, "dt_max": 0.1},
        "solver": {"tolerance": 1e-8, "max_iterations": 200},
    }), [1e-4, 1e-6, 1e-8]


def dewetting(cells=64):
    return pillar_dewetting(cells), []


CASES = {"rigid": rigid, "hertz": hertz, "dewetting": dewetting}


def _g(x, fmt=".2e"):
    return "-" if x is None else format(x, fmt)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", help=f"any of {', '.join(CASES)} (default: all)")
    parser.add_argument("--out", default="/tmp/bench_compare")
    parser.add_argument("--cells", type=int, default=64, help="full-domain cells of the dewetting case")
    parser.add_argument("--tolerances", help="fixed-point tolerances of the sweep, comma-separated")
    parser.add_argument("--reference-tolerance", type=float, help="Newton's tolerance")
    args = parser.parse_args(argv)
    unknown = set(args.cases) - set(CASES)
    if unknown:
        parser.error(f"unknown case(s) {sorted(unknown)}; choose from {list(CASES)}")
    reports = {}
    for name in args.cases or list(CASES):
        config, tolerances = CASES[name](args.cells) if name == "dewetting" else CASES[name]()
        if args.tolerances is not None:
            tolerances = [float(t) for t in args.tolerances.split(",") if t.strip()]
        report = compare(config, pathlib.Path(args.out) / name, tolerances=tolerances,
                         reference_tolerance=args.reference_tolerance)
        reports[name] = report
        print(f"{name}: {report['sequential_status']}; {report['monolithic_status']}", file=sys.stderr)
    print("| case | steps | max dh/h | RMS dh/h (/ steps x tol) | max dload/F | fixed-point it (max/step) | Newton it (max/step) "
          "| Krylov seq / Newton GMRES (precon) | wall seq / mono (s) | t_nuc seq / mono (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, r in reports.items():
        print(f"| {name} | {r['steps']} | {_g(r['max_rel_diff_h'])} "
              f"| {_g(r['max_rms_rel_diff_h'])} ({_g(r['rms_over_bound_h'], '.2f')}) | {_g(r['max_rel_diff_load'])} "
              f"| {r['iterations_sequential']} ({r['max_iterations_sequential']}) "
              f"| {r['iterations_monolithic']} ({r['max_iterations_monolithic']}) "
              f"| {r['linear_iterations_sequential']} / {r['linear_iterations_monolithic']} "
              f"({r['preconditioner_iterations_monolithic']}) "
              f"| {r['wall_sequential']:.1f} / {r['wall_monolithic']:.1f} "
              f"| {_g(r['t_nuc_sequential'], '.4g')} / {_g(r['t_nuc_monolithic'], '.4g')} |")
        for s in r["tolerance_sweep"]:
            print(f"|   fixed point tol {s['tolerance']:.0e} | {s['steps']} | {_g(s['max_rel_diff_h'])} "
                  f"| {_g(s['max_rms_rel_diff_h'])} ({_g(s['rms_over_bound_h'], '.2f')}) "
                  f"| {_g(s['max_rel_diff_load'])} | {s['iterations']} | | {s['linear_iterations']} / | "
                  f"{s['wall']:.1f} / | |")
    print(json.dumps({k: {key: v for key, v in r.items() if key != "per_step"} for k, r in reports.items()},
                     indent=1), file=sys.stderr)


if __name__ == "__main__":
    main()
