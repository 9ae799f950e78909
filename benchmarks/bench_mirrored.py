"""Time the mirror-symmetric free operator (``elastic.MirroredFreeHalfSpace``, DCT on the
quarter) against what filmflow's quarter domain does without it: unfold the quarter to the
full square, apply ``elastic.FreeHalfSpace`` (real FFTs on the zero-padded (4n)^2 grid),
fold back.

    python benchmarks/bench_mirrored.py [--quarters 64 128 320 640] [--repeat 3] [--rtol 1e-13]

For each quarter of n^2 cells (full square (2n)^2): one ``displacement``, one
``tangential_displacement`` pair and one ``traction`` CG solve (cold start, ``--rtol``, the
tolerance filmflow uses) of the displacement of a Hertz pressure (contact radius L/2 on the
quarter [0, L]^2), E = 1.365 MPa, nu = 0.499. Best of ``--repeat`` runs after a warm-up,
single thread (scipy.fft workers=1, BLAS limited to 1 thread). Prints a Markdown table
(milliseconds, CG iterations) and the cost growth ``t / (N log N)`` with N = n^2, relative
to the smallest size.
"""

import argparse
import math

import numpy as np
from threadpoolctl import threadpool_limits

import elastic
from bench_operators import best_time  # the sibling script (benchmarks/ is on sys.path)
from elastic import reference as ref

E, NU, L = 1.365e6, 0.499, 1e-3


def unfold(a):
    top = np.concatenate([a[::-1, :], a], axis=0)
    return np.concatenate([top[:, ::-1], top], axis=1)


def fold(a):
    n = a.shape[0] // 2
    return a[n:, n:]


def case(n, repeat, rtol):
    mirrored = elastic.MirroredFreeHalfSpace((n, n), (L, L), E, NU, workers=1)
    full = elastic.FreeHalfSpace((2 * n, 2 * n), (2 * L, 2 * L), E, NU, workers=1)
    x = (np.arange(n) + 0.5) * L / n
    X, Y = np.meshgrid(x, x, indexing="ij")
    q = ref.hertz_pressure(np.hypot(X, Y), 1e4, L / 2)
    w = mirrored.displacement(q)
    t, it = {}, {}
    t["w full"] = best_time(lambda: fold(full.displacement(unfold(q))), repeat)
    t["w mirr"] = best_time(lambda: mirrored.displacement(q), repeat)
    t["u full"] = best_time(lambda: [fold(u) for u in full.tangential_displacement(unfold(q))], repeat)
    t["u mirr"] = best_time(lambda: mirrored.tangential_displacement(q), repeat)
    t["cg full"] = best_time(lambda: fold(full.traction(unfold(w), rtol=rtol)), repeat)
    it["full"] = full.last_iterations
    t["cg mirr"] = best_time(lambda: mirrored.traction(w, rtol=rtol), repeat)
    it["mirr"] = mirrored.last_iterations
    q_full = fold(full.traction(unfold(w), rtol=rtol))
    q_mirr = mirrored.traction(w, rtol=rtol)
    diff = np.abs(q_mirr - q_full).max() / np.abs(q_full).max()
    return t, it, diff


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quarters", type=int, nargs="+", default=[64, 128, 320, 640])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rtol", type=float, default=1e-13)
    args = parser.parse_args()
    print("| quarter (full) | w full (ms) | w mirrored (ms) | speed-up | (ux, uy) full (ms) "
          "| (ux, uy) mirrored (ms) | speed-up | CG full (ms, its) | CG mirrored (ms, its) | speed-up "
          "| traction difference |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    with threadpool_limits(limits=1):
        for n in args.quarters:
            t, it, diff = case(n, args.repeat, args.rtol)
            rows.append((n, t))
            print(f"| {n}^2 ({2 * n}^2) | {1e3 * t['w full']:.1f} | {1e3 * t['w mirr']:.1f} "
                  f"| {t['w full'] / t['w mirr']:.1f} | {1e3 * t['u full']:.1f} | {1e3 * t['u mirr']:.1f} "
                  f"| {t['u full'] / t['u mirr']:.1f} | {1e3 * t['cg full']:.0f} ({it['full']}) "
                  f"| {1e3 * t['cg mirr']:.0f} ({it['mirr']}) | {t['cg full'] / t['cg mirr']:.1f} "
                  f"| {diff:.1e} |", flush=True)
    print("\nCost growth t / (N log N), N = n^2, relative to the smallest quarter:\n")
    print("| quarter | w full | w mirrored | CG full | CG mirrored |")
    print("|---|---|---|---|---|")
    n0, t0 = rows[0]
    for n, t in rows:
        scale = (n**2 * math.log(n**2)) / (n0**2 * math.log(n0**2))
        print(f"| {n}^2 | " + " | ".join(f"{t[k] / t0[k] / scale:.2f}"
                                         for k in ("w full", "w mirr", "cg full", "cg mirr")) + " |")


if __name__ == "__main__":
    main()
