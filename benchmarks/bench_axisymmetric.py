"""The axisymmetric flat-substrate solver: cost per Newton iteration against the number of rings,
and the paper's flat case at a = 250 um run to its end.

    python benchmarks/bench_axisymmetric.py [--rings 160 320 640 1280] [--full]

Per ring count: the paper setting's flat case (filmflow.paper.case_config(inf, "full")) on
``rings`` rings of the same 400 um radius, 20 Newton iterations timed from its Hertz start
(the residual, the dense Jacobian and its LU, one BLAS thread). ``--full``: the whole run on
640 rings (dx = 0.625 um) to the edge, through the production driver.
"""

import argparse
import math
import time

from filmflow.api import model_for
from filmflow.driver import run
from filmflow.paper import case_config


def config(rings):
    base = case_config(math.inf, "full")
    return base.updated({"domain": {"symmetry": "axisymmetric", "cells": 2 * rings}})


def per_iteration(rings, count=20):
    model = model_for(config(rings))
    state = model.initial_state()
    t0 = time.perf_counter()
    iterations = 0
    dt = 1e-3
    while iterations < count:
        result = model.step(state, dt)
        iterations += result.iterations
        if result.converged:
            state = result.state
    return (time.perf_counter() - t0) / iterations


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rings", type=int, nargs="+", default=[160, 320, 640, 1280])
    ap.add_argument("--full", action="store_true", help="also run the 640-ring case to its end")
    args = ap.parse_args(argv)
    print("| rings | ms per Newton iteration | growth per doubling |")
    print("|---|---|---|")
    last = None
    for n in args.rings:
        ms = 1e3 * per_iteration(n)
        growth = "" if last is None else f"{ms / last:.2f}x"
        print(f"| {n} | {ms:.1f} | {growth} |")
        last = ms
    if args.full:
        model = model_for(config(640))
        t0 = time.perf_counter()
        s = run(model)
        wall = time.perf_counter() - t0
        print(f"\nfull flat case, 640 rings: {s.status}, {s.steps} steps ({s.rejected} rejected), "
              f"{s.iterations} Newton iterations, {wall:.1f} s wall, t_nuc {s.dewetting['t_nuc']}, "
              f"t_edge {s.dewetting['t_edge']}")


if __name__ == "__main__":
    main()
