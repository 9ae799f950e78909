"""Time the coupled film solver (``filmflow.coupling``): model construction, wall time per
accepted step and per fixed-point iteration, fixed-point iterations per step (issue 4).

    python benchmarks/bench_film.py [--cases demo 256 512 1024] [--steps 3] [--dt 1e-3]
                                    [--max-iterations N] [--json out.json]

Cases: ``demo`` is ``filmflow.config.demo_config()`` stepped at its ``time.dt_initial``; a
number is the paper's 250 um contact spot (E = 1.365 MPa, nu = 0.499, R = 2 mm,
eta = 0.2646 Pa s, F = 4 E* a^3 / (3 R) with a = 250 um, about 18.9 mN) on a flat substrate,
Hertz start under a 0.3 um film, ``half_width = 2.5 a``, quarter symmetry, with that many
cells per side of the full domain (the solved quarter grid has half as many per side),
stepped at ``--dt``, solver tolerance 1e-6.

Each case: build the model (kernels, unit traction, FiPy terms), the initial state (one
traction solve), then ``--steps`` accepted steps at a fixed dt; a step that does not
converge is recorded and retried at dt/2. ``--max-iterations`` caps the fixed-point
iterations (for the largest grids: the step then usually "fails" and only the per-iteration
cost is meaningful). The time inside a step is split by wrapping, in this process only, the
model's elastic response (traction CG), the FiPy increment solve (assembly, AMG, GMRES), the
residual (pressure divergence, tangential displacement) and the Anderson mixing.
Prints a Markdown table and one JSON line per case.
"""

import argparse
import json
import math
import os
import time

import numpy as np

from filmflow import config as fconfig
from filmflow import coupling

PARTS = ("elastic_response", "_solve_increment", "_residual")


def _commit():
    try:
        import subprocess
        here = os.path.dirname(os.path.abspath(__file__))
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=here, capture_output=True, text=True)
        return out.stdout.strip()
    except OSError:
        return ""


def spot_config(cells, contact_radius=250e-6, dt=1e-3, tolerance=1e-6, max_iterations=None):
    """The paper's contact spot of radius ``contact_radius`` on a flat substrate."""
    young, poisson, radius = 1.365e6, 0.499, 2e-3
    e_star = young / (1 - poisson**2)
    force = 4 * e_star * contact_radius**3 / (3 * radius)
    solver = {"tolerance": tolerance}
    if max_iterations:
        solver["max_iterations"] = max_iterations
    return fconfig.Config().updated({
        "elastomer": {"young": young, "poisson": poisson, "radius": radius},
        "liquid": {"viscosity": 0.2646},
        "load": {"force": force},
        "substrate": {"period": math.inf},
        "domain": {"half_width": 2.5 * contact_radius, "cells": cells, "symmetry": "quarter"},
        "time": {"start": "hertz", "initial_gap": 0.3e-6, "dt_initial": dt, "dt_max": max(1.0, dt)},
        "solver": solver,
    })


class Timers:
    """Accumulated wall time of wrapped callables."""

    def __init__(self):
        self.total = {}
        self.calls = {}

    def wrap(self, name, fn):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total[name] = self.total.get(name, 0.0) + time.perf_counter() - t0
                self.calls[name] = self.calls.get(name, 0) + 1
        return timed

    def reset(self):
        self.total.clear()
        self.calls.clear()


def instrument(model, timers):
    """Time the step's pieces on this model instance (and Anderson mixing on the class)."""
    for name in PARTS:
        if hasattr(model, name):
            setattr(model, name, timers.wrap(name, getattr(model, name)))
    cg = []
    if hasattr(model, "operator") and hasattr(model.operator, "traction"):
        inner = model.operator.traction

        def traction(*args, **kwargs):
            out = inner(*args, **kwargs)
            cg.append(getattr(model.operator, "last_iterations", 0))
            return out
        model.operator.traction = traction
    return cg


def run_case(name, cfg, steps, dt, max_attempts):
    timers = Timers()
    if not getattr(coupling.Anderson.__call__, "_timed", False):
        original = coupling.Anderson.__call__
        wrapped = timers.wrap("anderson", original)

        def call(self, x, f):
            return wrapped(self, x, f)
        call._timed = True
        call.timers = timers
        coupling.Anderson.__call__ = call
    else:
        coupling.Anderson.__call__.timers.reset()
        timers = coupling.Anderson.__call__.timers

    t0 = time.perf_counter()
    model = coupling.build_model(cfg)
    t_build = time.perf_counter() - t0
    cg = instrument(model, timers)
    t0 = time.perf_counter()
    state = model.initial_state()
    t_init = time.perf_counter() - t0
    timers.reset()
    cg.clear()
    builds0 = model.precon.builds

    accepted, failures, records = [], [], []
    attempts = 0
    while len(accepted) < steps and attempts < max_attempts:
        attempts += 1
        gmres = []
        solve = model._solve_increment

        def counted(rhs, _solve=solve):
            out = _solve(rhs)
            gmres.append(model.precon.last_iterations)
            return out
        model._solve_increment = counted
        t0 = time.perf_counter()
        result = model.step(state, dt)
        wall = time.perf_counter() - t0
        model._solve_increment = solve
        rec = dict(dt=dt, converged=bool(result.converged), iterations=int(result.iterations),
                   residual=float(result.residual), wall=wall,
                   gmres_mean=float(np.mean(gmres)) if gmres else 0.0, message=result.message,
                   history=[float(x) for x in result.history[::10]])
        records.append(rec)
        print(f"  [{name}] step {attempts}: dt {dt:.3g} s, converged {result.converged}, "
              f"{result.iterations} it, residual {result.residual:.2e}, {wall:.1f} s", flush=True)
        if result.converged:
            accepted.append(rec)
            state = result.state
        else:
            failures.append(rec)
            if not getattr(run_case, "keep_dt", False):
                dt = dt / 2

    all_wall = sum(r["wall"] for r in records)
    all_it = sum(r["iterations"] for r in records)
    acc_wall = sum(r["wall"] for r in accepted)
    acc_it = sum(r["iterations"] for r in accepted)
    parts = {k: v / max(all_it, 1) for k, v in timers.total.items()}
    g = model.grid
    return dict(
        case=name, cells=cfg.domain.cells, solved=f"{g.shape[0]}x{g.shape[1]}", symmetry=g.symmetry,
        dx=g.dx, build=t_build, initial_state=t_init, attempts=attempts, accepted=len(accepted),
        failed=len(failures), step_wall=acc_wall / len(accepted) if accepted else math.nan,
        iterations_per_step=acc_it / len(accepted) if accepted else math.nan,
        iteration_wall=all_wall / max(all_it, 1), parts_per_iteration=parts,
        cg_per_traction=float(np.mean(cg)) if cg else 0.0, amg_builds=model.precon.builds - builds0,
        gmres_per_solve=float(np.mean([r["gmres_mean"] for r in records])) if records else 0.0,
        steps=records, load=os.getloadavg(), commit=_commit())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["demo", "256", "512", "1024"])
    parser.add_argument("--steps", type=int, default=3, help="accepted steps per case")
    parser.add_argument("--dt", type=float, default=1e-3, help="time step of the contact-spot cases (s)")
    parser.add_argument("--max-iterations", type=int, default=None,
                        help="cap of fixed-point iterations for the contact-spot cases")
    parser.add_argument("--max-attempts", type=int, default=None, help="attempted steps per case")
    parser.add_argument("--keep-dt", action="store_true", help="do not halve dt after a failed step")
    parser.add_argument("--json", default=None, help="append the results as JSON lines to this file")
    args = parser.parse_args()
    run_case.keep_dt = args.keep_dt
    results = []
    for case in args.cases:
        if case == "demo":
            cfg = fconfig.demo_config()
            dt = cfg.time.dt_initial
        else:
            cfg = spot_config(int(case), dt=args.dt, max_iterations=args.max_iterations)
            dt = args.dt
        attempts = args.max_attempts or 2 * args.steps + 2
        print(f"{case}: cells {cfg.domain.cells}, dx {cfg.domain.dx:.3g} m, F {cfg.load.force:.4g} N, "
              f"a_Hertz {cfg.hertz_contact_radius:.4g} m, load {os.getloadavg()[0]:.2f}", flush=True)
        r = run_case(case, cfg, args.steps, dt, attempts)
        results.append(r)
        print(json.dumps(r), flush=True)
        if args.json:
            with open(args.json, "a") as f:
                f.write(json.dumps(r) + "\n")

    print()
    print("| case | cells (full) | solved grid | build (s) | accepted / attempted | s / step | "
          "iterations / step | s / iteration | traction | increment | residual | Anderson | "
          "CG / traction | GMRES / solve | load (1 min) |")
    print("|" + "---|" * 15)
    for r in results:
        p = r["parts_per_iteration"]
        print(f"| {r['case']} | {r['cells']}^2 | {r['solved']} | {r['build'] + r['initial_state']:.1f} | "
              f"{r['accepted']} / {r['attempts']} | {r['step_wall']:.2f} | {r['iterations_per_step']:.1f} | "
              f"{r['iteration_wall']:.3f} | {p.get('elastic_response', 0):.3f} | "
              f"{p.get('_solve_increment', 0):.3f} | {p.get('_residual', 0):.3f} | {p.get('anderson', 0):.4f} | "
              f"{r['cg_per_traction']:.1f} | {r['gmres_per_solve']:.1f} | {r['load'][0]:.2f} |")


if __name__ == "__main__":
    main()
