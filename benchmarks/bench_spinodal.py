"""The spinodal limit (``time.spinodal_limit``) on a dry spot's nucleation: steps, rejections,
fixed-point iterations (and those in rejected attempts), wall time, t_nuc and t_edge.

    python benchmarks/bench_spinodal.py prepare DIR            # run to t = 0.25 s, keep the checkpoint
    python benchmarks/bench_spinodal.py window DIR --limit 0   # from it over nucleation, to t = 0.34 s
    python benchmarks/bench_spinodal.py edge --limit 0.5       # the whole case, to the contact edge
    python benchmarks/bench_spinodal.py edge --growth cell     # the limit from the cell-local rate
    python benchmarks/bench_spinodal.py window --start CKPT --setting full --period 20e-6 --end 4.1
                                                               # from a paper-scale run's checkpoint

The case: ``filmflow.paper.case_config(25e-6, "medium")`` with 4 pillar rows (an 80 um contact,
240^2 solved cells of 0.625 um on the quarter; nucleation at t ~ 0.30 s, the edge at ~2.3 s).
``window`` runs start from the same checkpoint, so that ``farm-bench --vs`` can time two limits
side by side. Prints one JSON line.
"""

import argparse
import json
import pathlib
import time

import numpy as np

from filmflow import api, checkpoint
from filmflow.coupling import CoupledFilm
from filmflow.equations import mobility
from filmflow.io import CHECKPOINT
from filmflow.wetting import fastest_growth_rate
from filmflow.driver import RunError, run
from filmflow.paper import case_config

WINDOW = (0.25, 0.34)  # s: from before the nucleation (t ~ 0.30 s) to after it


def config(end=None, limit=None, period=25e-6, setting="medium"):
    cfg = case_config(period, setting)
    if setting == "medium":
        cfg = cfg.updated({"substrate": {"rows": 4}})
    if end is not None:
        cfg = cfg.updated({"time": {"end": end}})
    if limit is not None:
        cfg = cfg.updated({"time": {"spinodal_limit": limit}})
    return cfg


def cell_local_growth(model, state):
    """The largest cell-local rate: each cell a flat film of its own thickness (no packet size)."""
    e = model.equations
    if e.disjoining is None or e.rigid:
        return 0.0
    _, dpi = e.disjoining_pressure(state.h)
    return float(np.max(fastest_growth_rate(dpi, mobility(state.h, e.viscosity), e.contact_modulus, np.pi / e.grid.dx)))


def report(summary, start, wall):
    """One JSON line: this leg's counts (after ``start``: steps, rejected, iterations before it)."""
    steps0, rejected0, iterations0 = start
    rejected = summary.rejections[rejected0:]
    d = summary.dewetting or {}
    return {"status": summary.status, "t": summary.final_state.time, "steps": summary.steps - steps0,
            "rejected": len(rejected), "iterations": summary.iterations - iterations0,
            "in_rejected": sum(r["iterations"] for r in rejected), "wall_s": round(wall, 1),
            "t_nuc": d.get("t_nuc"), "t_edge": d.get("t_edge")}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("prepare", "window", "edge"))
    parser.add_argument("dir", nargs="?", help="the directory of the prepared checkpoint (prepare, window)")
    parser.add_argument("--limit", type=float, default=None, help="time.spinodal_limit (default: the config's)")
    parser.add_argument("--growth", choices=("packet", "cell"), default="packet",
                        help="the growth rate the limit uses: the wave packets' (production) or the "
                             "largest cell-local one (wetting.fastest_growth_rate: the lever's baseline)")
    parser.add_argument("--start", help="window: start from this checkpoint file instead of DIR/prepare's")
    parser.add_argument("--setting", default="medium", help="window --start: the paper setting of its case")
    parser.add_argument("--period", type=float, default=25e-6, help="window --start: the pillar period (m)")
    parser.add_argument("--end", type=float, default=None, help=f"window: end time (s; default {WINDOW[1]})")
    args = parser.parse_args(argv)
    if args.growth == "cell":
        CoupledFilm.fastest_growth = cell_local_growth
    t0 = time.perf_counter()
    if args.what == "prepare":
        api.run(config(end=WINDOW[0]), out=pathlib.Path(args.dir) / "prepare", progress=False, overwrite=True,
                checkpoint_every=1)
        print(json.dumps({"prepared": str(pathlib.Path(args.dir) / "prepare"), "wall_s": time.perf_counter() - t0}))
        return
    if args.what == "window":
        cfg = config(end=args.end or WINDOW[1], limit=args.limit, period=args.period, setting=args.setting)
        saved = checkpoint.load(args.start or pathlib.Path(args.dir) / "prepare" / CHECKPOINT)
        saved["config"] = cfg
        start = (saved["steps"], len(saved["rejections"]), saved["iterations"])
    else:
        cfg, saved, start = config(limit=args.limit), None, (0, 0, 0)
    try:
        summary = run(api.model_for(cfg), None, checkpoint=saved)
    except RunError as err:
        summary = err.summary
    print(json.dumps({"what": args.what, "limit": cfg.time.spinodal_limit, "growth": args.growth,
                      **report(summary, start, time.perf_counter() - t0)}))


if __name__ == "__main__":
    main()
