"""Issue 10's target 4: the soft sphere drained to the Hertz contact, 30 s of simulated time.

    python benchmarks/bench_hertz.py [--cells 128 256] [--end 30] [--order 2]

The squeeze contact of bench_step.py (R = 2 mm, F = 5 mN, E = 1.365 MPa, nu = 0.499,
eta = 0.2646 Pa s, +-400 um, flat, no wetting, Hertz start under 0.3 um, quarter domain), run by
the production driver (filmflow.driver.run: error-controlled steps at time.tolerance = 1e-3, the
predictor, retries; ``--order`` 1 backward Euler, 2 BDF2) from t = 0 to ``--end``. Reports accepted and rejected steps, fixed-point
iterations, wall time and the central film thickness at the end (the two grids should agree).
"""

import argparse
import json
import time

from bench_step import squeeze_config

from filmflow import coupling
from filmflow.driver import run


def measure(cells, end, order=2):
    cfg = squeeze_config(cells).updated({"time": {"end": end, "order": order}})
    model = coupling.CoupledFilm.from_config(cfg)
    t0 = time.perf_counter()
    summary = run(model)
    wall = time.perf_counter() - t0
    return dict(cells=cells, order=order, status=summary.status, steps=summary.steps, rejected=summary.rejected,
                iterations=summary.iterations, wall=wall, h_center=float(summary.rows[-1]["h_center"]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", type=int, nargs="+", default=[128, 256])
    ap.add_argument("--end", type=float, default=30.0)
    ap.add_argument("--order", type=int, default=2, choices=[1, 2])
    args = ap.parse_args(argv)
    print("| cells | steps (rejected) | iterations | wall (s) | h_center at the end (nm) |")
    print("|---|---|---|---|---|")
    for cells in args.cells:
        r = measure(cells, args.end, args.order)
        print(f"| {cells}^2 | {r['steps']} ({r['rejected']}) | {r['iterations']} | {r['wall']:.0f} "
              f"| {1e9 * r['h_center']:.1f} |", flush=True)
        print(json.dumps(r), flush=True)


if __name__ == "__main__":
    main()
