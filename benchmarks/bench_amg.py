"""The film form's AMG preconditioner against the grid: pyamg options, GMRES count and cost.

    python benchmarks/bench_amg.py [--cells 256 512 1280] [--json out.json]

The film-form increment operator of the fixed point (filmflow.increments.increment_equation:
``dh/dt + div(dh u) - div(M c grad dh) + div(M grad(b lap dh))``, FiPy-assembled) of the
squeeze contact of bench_step.py (R = 2 mm, F = 5 mN, +-400 um, Hertz start under 0.3 um) at
dt = 1 ms, with the right-hand side the residual of the Hertz state against an old film 0.1%
thicker. For each pyamg smoothed-aggregation variant: the hierarchy's setup time, levels and
operator complexity, and GMRES (restart 50, preconditioned by one V-cycle) to the production
relative tolerance 1e-2: iterations and solve time. Cells per side of the full domain
(quarter symmetry: half as many per side are solved).
"""

import argparse
import json
import time

import pyamg
import scipy.sparse.linalg as spla

from bench_step import squeeze_config

from filmflow import coupling
from filmflow.amg import _seeded

VARIANTS = {
    "default (Jacobi-smoothed P)": {},
    "energy-smoothed P (production)": {"smooth": "energy"},
    "Jacobi-smoothed P, 3 levels": {"max_levels": 3, "coarse_solver": "splu"},
    "evolution strength": {"strength": "evolution"},
}


def operator(cells, dt=1e-3):
    model = coupling.CoupledFilm.from_config(squeeze_config(cells))
    state = model.initial_state()
    e, scheme = model.equations, model.scheme
    _, dpi = e.disjoining_pressure(state.h)
    scheme.assemble(state.h, dpi, dt, state.p, True)
    u_old = e.tangential_displacement(state.q) if e.surface_velocity else None
    r, _ = e.residual(state.h, state.p, state.q, 1.001 * state.h, u_old, dt)
    return scheme.film.linear.matrix, -scheme.film.volumes * e.grid.to_fipy(r)


def measure(A, b, options, rtol=1e-2):
    t0 = time.perf_counter()
    hierarchy = _seeded(pyamg.smoothed_aggregation_solver, A, **options)
    t1 = time.perf_counter()
    count = [0]
    _, info = spla.gmres(A, b, rtol=rtol, atol=0.0, restart=50, maxiter=4, M=hierarchy.aspreconditioner(cycle="V"),
                         callback=lambda _: count.__setitem__(0, count[0] + 1), callback_type="pr_norm")
    t2 = time.perf_counter()
    return dict(setup=t1 - t0, solve=t2 - t1, gmres=count[0], converged=info == 0, levels=len(hierarchy.levels),
                complexity=hierarchy.operator_complexity())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", type=int, nargs="+", default=[256, 512, 1280])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    print("| cells (solved) | variant | setup (s) | GMRES iterations | solve (s) | levels | operator complexity |")
    print("|---|---|---|---|---|---|---|")
    for cells in args.cells:
        A, b = operator(cells)
        for name, options in VARIANTS.items():
            r = dict(cells=cells, solved=A.shape[0], variant=name, **measure(A, b, options))
            rows.append(r)
            print(f"| {cells}^2 ({A.shape[0]}) | {name} | {r['setup']:.3f} | {r['gmres']}{'' if r['converged'] else ' (failed)'} "
                  f"| {r['solve']:.3f} | {r['levels']} | {r['complexity']:.2f} |", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
