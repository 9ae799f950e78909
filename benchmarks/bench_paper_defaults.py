"""The paper's d_p = 25 um case at a = 250 um written as a user would: the physics and the
grid of ``filmflow.paper.case_config(25e-6, "full")`` (1280^2 full cells of 0.625 um, the
quarter solved, the chosen isotherm, a 5 um 90-degree defect, a Hertz start under 0.3 um),
the ``[solver]`` section left out and ``time.dt_initial = 1e-6 s``: every solver and
step-control key at its default. Run to the contact edge in DIR (about an hour on one core),
resumable after a kill:

    python benchmarks/bench_paper_defaults.py DIR [--resume] [--period 25e-6]

Prints one JSON line: status, steps (rejected), fixed-point iterations (in rejected attempts),
wall time, t_nuc and t_edge.
"""

import argparse
import json
import pathlib
import time

import filmflow
from filmflow.config import Config
from filmflow.driver import RunError
from filmflow.paper import case_config


def by_hand(period=25e-6):
    """The paper case's physics and grid with every [solver] key and the first step at their defaults."""
    data = case_config(period, "full").to_dict()
    data.pop("solver")
    data["time"]["dt_initial"] = 1e-6
    return Config.from_dict(data)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="run directory")
    ap.add_argument("--resume", action="store_true", help="continue the killed run in DIR")
    ap.add_argument("--period", type=float, default=25e-6, help="pillar period (m; inf = flat)")
    args = ap.parse_args(argv)
    cfg = by_hand(args.period)
    t0 = time.perf_counter()
    try:
        result = filmflow.run(cfg, out=args.dir, progress=True, resume=args.resume)
        s = result.summary
    except RunError as err:
        s = json.loads((pathlib.Path(args.dir) / "summary.json").read_text())
        print(f"run failed: {err}")
    rejected = s.get("rejections", [])
    print(json.dumps({"status": s["status"], "t": s.get("final_time"), "steps": s["steps"], "rejected": len(rejected),
                      "iterations": s.get("iterations"),
                      "in_rejected": sum(r.get("iterations", 0) for r in rejected),
                      "wall_s": round(time.perf_counter() - t0, 1), "t_nuc": s.get("t_nuc"),
                      "t_edge": s.get("t_edge")}))


if __name__ == "__main__":
    main()
