"""Cases that no shipped setting uses, run with every [solver] key and every step-control key
at its default: do the defaults work on a case a user writes?

    python benchmarks/bench_defaults.py [--only NAME ...] [--json out.jsonl]

Each case changes only the physics and the grid of one base case (the paper's elastomer,
liquid and pillars at a 25 um contact, the configuration's default isotherm (exponents (3, 2)), a 5 um 90-degree defect, the paper's pillar edge over
4 cells of 0.625 um) and is run by ``filmflow.run`` from a Hertz start under a 0.3 um film
until the dry spot reaches the contact edge or ``time.end``. Reports the outcome, the steps
(rejected), the fixed-point iterations (and the share spent in rejected attempts), the wall
time, t_nuc and t_edge. Prints a Markdown table and one JSON line per case.
"""

import argparse
import json
import math
import time

import filmflow
from elastic import constants
from elastic.reference import contact_modulus, hertz_force
from filmflow.config import Config

E_STAR_PAPER = contact_modulus(constants.YOUNG, constants.POISSON)  # Pa, the paper's elastomer


def base(contact_radius=25e-6, radius=0.2e-3, half_width=None, dx=0.625e-6, symmetry="quarter"):
    """The paper's material and pillars at a small contact, wetting on, physics and grid only."""
    half_width = half_width or 1.6 * contact_radius
    cells = 2 * math.ceil(half_width / dx - 1e-9)
    return Config.default().updated({
        "elastomer": {"radius": radius},
        "load": {"force": hertz_force(contact_radius, radius, E_STAR_PAPER)},
        "substrate": {"period": math.inf, "edge_width": 2.5e-6},
        "domain": {"half_width": half_width, "cells": cells, "symmetry": symmetry},
        "time": {"start": "hertz", "initial_gap": 0.3e-6, "end": 1.0, "stop_at_edge": True},
        "wetting": {"enabled": True, "precursor": 50e-9},
        "defect": {"enabled": True, "radius": 5e-6, "contact_angle": 90.0},
        "output": {"every": 1000},
    })


def _pillars(cfg, period):
    rows = 2 * int(cfg.domain.half_width // period)
    return {"substrate": {"period": period, "rows": max(rows, 2)}}


def cases():
    b = base()
    return {
        "flat, h* = 50 nm": b,
        "flat, h* = 70 nm": b.updated({"wetting": {"precursor": 70e-9}}),
        "flat, h* = 100 nm": b.updated({"wetting": {"precursor": 100e-9}}),
        "d_p = 18 um": b.updated(_pillars(b, 18e-6)),
        "d_p = 40 um, twice the load": base(half_width=52e-6).updated(
            {**_pillars(base(half_width=52e-6), 40e-6), "load": {"force": 2 * b.load.force}}),
        "d_p = 30 um, R = 1 mm (p0 = 29 kPa)": base(radius=1e-3).updated(_pillars(b, 30e-6)),
        "d_p = 20 um, jittered, full plane": base(symmetry="none").updated(
            {**_pillars(b, 20e-6), "substrate": {**_pillars(b, 20e-6)["substrate"], "jitter_position": 1e-6,
                                                 "jitter_height": 0.2e-6, "seed": 3}}),
        "flat, a = 40 um, coarser (dx = 1 um)": base(contact_radius=40e-6, radius=0.32e-3, dx=1e-6).updated(
            {"wetting": {"precursor": 70e-9}}),
    }


def measure(name, cfg):
    t0 = time.perf_counter()
    result = filmflow.run(cfg, out=None, progress=False)
    wall = time.perf_counter() - t0
    s = result.summary
    rejected_iterations = sum(r.get("iterations", 0) for r in s.get("rejections", []))
    return dict(case=name, cells=cfg.domain.cells, symmetry=cfg.domain.symmetry, status=s["status"],
                message=s["message"], steps=s["steps"], rejected=s.get("rejected", len(s.get("rejections", []))),
                iterations=s.get("iterations"), rejected_iterations=rejected_iterations, wall=wall,
                t_nuc=s.get("t_nuc"), t_edge=s.get("t_edge"))


def _fmt(x, spec):
    return "-" if x is None else format(x, spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="+", help="run only the cases whose name starts with one of these")
    ap.add_argument("--json", help="append one JSON line per case to this file")
    args = ap.parse_args(argv)
    rows = []
    for name, cfg in cases().items():
        if args.only and not any(name.startswith(o) for o in args.only):
            continue
        row = measure(name, cfg)
        rows.append(row)
        print(json.dumps(row), flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(row) + "\n")
    print("| case | cells | outcome | steps (rejected) | iterations (in rejected) | wall (s) | t_nuc (s) | t_edge (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        share = r["rejected_iterations"] / r["iterations"] if r["iterations"] else 0.0
        print(f"| {r['case']} | {r['cells']}^2 {r['symmetry']} | {r['status']} | {r['steps']} ({r['rejected']}) | "
              f"{r['iterations']} ({share:.0%}) | {r['wall']:.0f} | {_fmt(r['t_nuc'], '.3f')} | {_fmt(r['t_edge'], '.3f')} |")


if __name__ == "__main__":
    main()
