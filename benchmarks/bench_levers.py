"""Speed levers of the coupled step, one at a time, on the dewetting phase of bench_step.py.

    python benchmarks/bench_levers.py --cells 512 --steps 3 --save warm512.pkl      # once: the start state
    python benchmarks/bench_levers.py --cells 512 --steps 3 --load warm512.pkl [LEVER ...]

``--save`` runs the phase's untimed start (filmflow.paper.small_flat_case from t = 0 to 0.04 s,
just before nucleation) and pickles the state, the step and the step controller; ``--load``
starts from that file, so that a timed run is the ``--steps`` accepted steps alone and two
variants start from the same state. Levers (default: the production settings):

- ``--bsr-coarse``: leave pyamg's coarse levels as it builds them (BSR with 1x1 blocks),
  instead of the CSR copies filmflow.amg makes;
- ``--fft-workers N``: scipy.fft workers of the elastic operator's transforms;
- ``--blas-threads N``: BLAS threads inside the step (production: 1, filmflow.coupling).

Prints one JSON line: accepted and rejected steps, fixed-point iterations, the wall time of
the steps (s), GMRES iterations per solve of both increment forms, assemblies, the end time
and max |h| (a check that two variants computed the same steps). Time the whole process from
outside (e.g. ``/usr/bin/time -v``) or read ``wall``.
"""

import argparse
import json
import pickle
import time

import numpy as np

import bench_step
from filmflow import amg, coupling


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", type=int, default=512)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--save", default=None, help="run the untimed start and pickle it here")
    ap.add_argument("--load", default=None, help="start from this pickle (from --save)")
    ap.add_argument("--bsr-coarse", action="store_true")
    ap.add_argument("--fft-workers", type=int, default=None)
    ap.add_argument("--blas-threads", type=int, default=None)
    args = ap.parse_args(argv)

    if args.bsr_coarse:
        amg._as_csr = lambda hierarchy: hierarchy
    if args.blas_threads is not None:
        from threadpoolctl import threadpool_limits

        n = args.blas_threads
        coupling.threadpool_limits = lambda limits, user_api: threadpool_limits(limits=n, user_api=user_api)
    cfg, t_start = bench_step.phase_config("dewetting", args.cells)
    model = coupling.CoupledFilm.from_config(cfg)
    if args.fft_workers is not None:
        model.equations.operator.workers = args.fft_workers
    if args.load:
        with open(args.load, "rb") as f:
            state, dt, control = pickle.load(f)
    else:
        from filmflow.stepcontrol import StepController

        state = model.initial_state()
        control = StepController(tolerance=cfg.time.tolerance, dt_max=cfg.time.dt_max, order=2)
        state, dt, _ = bench_step.advance(model, control, state, cfg.time.dt_initial, until=t_start)
        if args.save:
            with open(args.save, "wb") as f:
                pickle.dump((state, dt, control), f)
            return
    s = model.scheme
    t0 = time.perf_counter()
    state, dt, out = bench_step.advance(model, control, state, dt, n=args.steps)
    out["wall"] = time.perf_counter() - t0
    out.update(gmres_film=s.linear.iterations / max(s.linear.solves, 1),
               gmres_traction=s.linear_q.iterations / max(s.linear_q.solves, 1),
               assemblies=s.linear.assemblies, t=state.time, h_max=float(np.max(state.h)))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
