"""What the fixed point's stopping quantities say about the error of its iterates
(docs/numerics.md sections 2 and 6).

    python benchmarks/bench_criterion.py [--phase squeeze|dewetting] [--cells 128 256] [--steps 7]

Runs the driver's loop (bench_step.advance: error-controlled BDF2 steps, the predictor) for
``--steps`` accepted steps (after t = 0.04 s for the dewetting phase), then solves the next step
twice from the same base and predictor: once to 1e-11 (the reference) and once to 1e-9,
recording every iterate's film. Prints per iteration the RMS relative error of the iterate's h
against the reference, the cell RMS residual ``RMS(R dt / h)``, the patch guard (the relative
mass balance sum(R dt) / sum(h) over patches of L/64), its largest patch, and the change
``RMS(dh / h)``: the change tracks the error, the cell residual over-weights the grid-scale
modes by ``dt M E* k^3 / 2``.
"""

import argparse

import numpy as np

from bench_step import advance, phase_config
from filmflow import coupling
from filmflow.stepcontrol import StepController


def trace(phase, cells, steps):
    cfg, t_start = phase_config(phase, cells)
    model = coupling.CoupledFilm.from_config(cfg)
    state = model.initial_state()
    control = StepController(tolerance=cfg.time.tolerance, dt_max=cfg.time.dt_max, order=cfg.time.order)
    state, dt, _ = advance(model, control, state, cfg.time.dt_initial, until=t_start)
    state, dt, _ = advance(model, control, state, dt, n=steps)
    base, dt_solve = control.problem(state, dt)
    guess = control.predict(state, dt)
    scheme, e = model.scheme, model.equations
    scheme.tolerance, scheme.max_iterations = 1e-11, 80
    reference = scheme.step(base, dt_solve, guess)
    films = []
    thickness = e.thickness

    def recorded(q, apex):
        h, w = thickness(q, apex)
        films.append(h.copy())
        return h, w

    e.thickness = recorded
    scheme.tolerance = 1e-9
    scheme.step(base, dt_solve, guess)
    e.thickness = thickness
    print(f"\n{phase} {cells}^2: t = {state.time:.4g} s, dt = {dt:.3g} s, reference converged "
          f"{reference.converged} in {reference.iterations}; patch {scheme._patch} cells")
    print("| iteration | error of h | cell residual | patch guard | largest patch | change |")
    print("|---|---|---|---|---|---|")
    for k, (row, h) in enumerate(zip(scheme.last_stats["trace"], films), start=1):
        err = float(np.sqrt(np.mean(((h - reference.state.h) / reference.state.h) ** 2)))
        residual, guard, largest, change, _ = row
        print(f"| {k} | {err:.2e} | {residual:.2e} | {guard:.2e} | {largest:.2e} | {change:.2e} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--phase", default="squeeze", choices=["squeeze", "dewetting"])
    ap.add_argument("--cells", type=int, nargs="+", default=[128, 256])
    ap.add_argument("--steps", type=int, default=7)
    args = ap.parse_args(argv)
    for cells in args.cells:
        trace(args.phase, cells, args.steps)


if __name__ == "__main__":
    main()
