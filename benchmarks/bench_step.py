"""The coupled step's cost and iteration count against the grid (issue 10's targets 2 and 3).

    python benchmarks/bench_step.py [--cells 128 256 512 1024] [--steps 8] [--phase squeeze dewetting]
                                    [--order 2] [--set NAME=VALUE ...] [--linear-tolerance 1e-2]
                                    [--json out.json]

Each case runs the driver's loop (error-controlled steps of ``--order``, predictor, the production fixed point)
for ``--steps`` accepted steps and reports fixed-point iterations per accepted step,
rejected steps, and the wall time per iteration split into the traction solves (elastic),
the FiPy increment solves (assembly, AMG, GMRES), the residual (fluxes, tangential
displacement) and the rest, and the GMRES iterations per solve of each increment form.
Cells are per side of the full domain (quarter symmetry: half as many per side are solved).

Phases:
- ``squeeze``: the soft sphere draining to the Hertz contact (R = 2 mm, F = 5 mN,
  +-400 um, flat, no wetting, Hertz start under 0.3 um), from t = 0;
- ``dewetting``: the same contact pressure at a 35 um contact (R = 0.28 mm) over a 6 um
  90-degree defect, h* = 50 nm (filmflow.paper.small_flat_case, +-60 um), from a state just
  before nucleation (the first run to t_start is not timed).
Prints a Markdown table and one JSON line per case.
"""

import argparse
import json
import math
import time

import numpy as np

from filmflow import config as fconfig
from filmflow import coupling, paper
from filmflow.stepcontrol import StepController


def squeeze_config(cells):
    return fconfig.Config().updated({
        "elastomer": {"young": 1.365e6, "poisson": 0.499, "radius": 2e-3},
        "liquid": {"viscosity": 0.2646}, "load": {"force": 5e-3},
        "substrate": {"period": math.inf},
        "domain": {"half_width": 400e-6, "cells": cells, "symmetry": "quarter"},
        "time": {"start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 10.0, "end": 30.0},
    })


class Timers:
    """Wall time of wrapped methods (in this process only)."""

    def __init__(self):
        self.total = {}

    def wrap(self, obj, name, label):
        fn = getattr(obj, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total[label] = self.total.get(label, 0.0) + time.perf_counter() - t0

        setattr(obj, name, timed)


def phase_config(phase, cells, linear_tolerance=None):
    """The Config of a phase (see the module docstring) and the time (s) it is measured from;
    ``linear_tolerance`` (solver.linear_tolerance) if given."""
    if phase == "squeeze":
        cfg, t_start = squeeze_config(cells), 0.0
    else:
        cfg, t_start = paper.small_flat_case(cells=cells, end=1.0), 0.04
    if linear_tolerance is not None:
        cfg = cfg.updated({"solver": {"linear_tolerance": linear_tolerance}})
    return cfg, t_start


def advance(model, control, state, dt, n=None, until=None):
    """The driver's loop (error-controlled steps from the predictor, failures retried shorter)
    for ``n`` accepted steps or until ``until`` (s): (state, dt, counts and wall time)."""
    taken = rejected = iterations = 0
    t_wall = time.perf_counter()
    while (n is None or taken < n) and (until is None or state.time < until):
        base, dt_solve = control.problem(state, dt)
        r = model.step(base, dt_solve, control.predict(state, dt))
        iterations += r.iterations
        if not r.converged:
            rejected += 1
            dt = control.failed(dt)
            continue
        ok, dt_next = control.judge(state, r.state, dt)
        if not ok:
            rejected += 1
            dt = dt_next
            continue
        control.accept(state)
        state, dt, taken = r.state, dt_next, taken + 1
    return state, dt, dict(steps=taken, rejected=rejected, iterations=iterations,
                           wall=time.perf_counter() - t_wall)


def set_scheme(scheme, settings):
    """Set FixedPoint attributes from ``{name: value}`` (a lever to measure), each cast to the
    type of the attribute's default; an unknown name is an error."""
    for name, value in settings.items():
        if not hasattr(scheme, name):
            raise ValueError(f"--set: the fixed point has no setting {name!r}")
        setattr(scheme, name, type(getattr(scheme, name))(float(value)))


def measure(phase, cells, steps, order=2, settings=None, linear_tolerance=None):
    # a cost benchmark: a ResolutionWarning (the dewetting case's contact-line zone) is shown
    cfg, t_start = phase_config(phase, cells, linear_tolerance)
    model = coupling.CoupledFilm.from_config(cfg)
    set_scheme(model.scheme, settings or {})
    state = model.initial_state()
    control = StepController(tolerance=cfg.time.tolerance, dt_max=cfg.time.dt_max, order=order)
    dt = cfg.time.dt_initial

    if t_start > 0:
        state, dt, _ = advance(model, control, state, dt, until=t_start)
    timers = Timers()
    e, s = model.equations, model.scheme
    timers.wrap(e, "compliance", "elastic")
    timers.wrap(e, "traction_increment", "elastic")
    timers.wrap(e, "residual", "residual")
    timers.wrap(s.linear, "assemble", "assembly")
    timers.wrap(s.linear, "solve", "film_solve")
    if s.distributive:
        timers.wrap(s.linear_q, "assemble", "assembly")
        timers.wrap(s.linear_q, "solve", "film_solve")
    t0 = state.time
    state, dt, out = advance(model, control, state, dt, n=steps)
    per_it = out["wall"] / max(out["iterations"], 1)
    parts = {k: v / max(out["iterations"], 1) for k, v in timers.total.items()}
    parts["other"] = per_it - sum(parts.values())
    # GMRES iterations per solve of each increment form, over the whole run (the untimed start
    # of the dewetting phase included)
    solvers = [("film form", s.linear)] + ([("traction form", s.linear_q)] if s.distributive else [])
    gmres = {name: lin.iterations / max(lin.solves, 1) for name, lin in solvers}
    return dict(phase=phase, cells=cells, solved=int(np.prod(model.grid.shape)), t0=t0, t1=state.time, **out,
                iterations_per_step=out["iterations"] / max(out["steps"], 1), wall_per_iteration=per_it,
                parts=parts, gmres_per_solve=gmres)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", type=int, nargs="+", default=[128, 256, 512])
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--phase", nargs="+", default=["squeeze", "dewetting"], choices=["squeeze", "dewetting"])
    ap.add_argument("--order", type=int, default=2, choices=[1, 2], help="1 backward Euler, 2 BDF2")
    ap.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                    help="FixedPoint settings to change, e.g. residual_factor=5 thin_fraction=0.25")
    ap.add_argument("--linear-tolerance", type=float, default=None,
                    help="solver.linear_tolerance of both increment forms' GMRES (default: the Config's)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    settings = dict(item.split("=", 1) for item in args.set)
    rows = []
    print("| phase | cells (solved) | t (s) | steps (rejected) | iterations / step | ms / iteration | "
          "elastic | assembly | film solve | residual | other | GMRES / solve (film, traction form) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for phase in args.phase:
        for cells in args.cells:
            r = measure(phase, cells, args.steps, args.order, settings, args.linear_tolerance)
            rows.append(r)
            p = {k: 1e3 * v for k, v in r["parts"].items()}
            print(f"| {phase} | {cells}^2 ({r['solved']}) | {r['t0']:.3g}-{r['t1']:.3g} | {r['steps']} ({r['rejected']}) "
                  f"| {r['iterations_per_step']:.1f} | {1e3 * r['wall_per_iteration']:.0f} | {p.get('elastic', 0):.0f} "
                  f"| {p.get('assembly', 0):.0f} | {p.get('film_solve', 0):.0f} | {p.get('residual', 0):.0f} "
                  f"| {p['other']:.0f} | {' / '.join(f'{v:.1f}' for v in r['gmres_per_solve'].values())} |", flush=True)
            print(json.dumps(r), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
