"""Time one hard-wall unit-cell solve (``elastic.solve_unitcell``) at d_p = 17 um,
p_av = 1e5 Pa, paper pillars (r_p 3.5 um, h_p 1 um, s_p 2.5 um), half-space, on several grids.

    python benchmarks/bench_unitcell.py [--sizes 128 256 512] [--repeat 3] [--contact hard]

Prints a Markdown table: best of ``--repeat`` wall-clock times, the conjugate-gradient
iterations and the ms per iteration (two FFT pairs each). Target: < 0.5 s at 256^2.
"""

import argparse
import time

import elastic


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--contact", choices=("hard", "penalty"), default="hard")
    args = parser.parse_args()
    print(f"| cells | {args.contact} solve (s) | iterations | ms / iteration | converged |")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        times = []
        for _ in range(args.repeat + 1):  # the first run warms the FFT plans
            t0 = time.perf_counter()
            r = elastic.solve_unitcell(period=17e-6, pressure=1e5, contact=args.contact, cells=n)
            times.append(time.perf_counter() - t0)
        best = min(times[1:])
        print(f"| {n}^2 | {best:.3f} | {r.iterations} | {1e3 * best / r.iterations:.2f} | {r.converged} |",
              flush=True)


if __name__ == "__main__":
    main()
