"""Time one ``displacement`` call of each elastic operator against the bare forward +
inverse real FFT of the same (for FreeHalfSpace: zero-padded, doubled) size.

    python benchmarks/bench_operators.py [--sizes 128 256 512 1024 2048] [--repeat 5]

Prints a Markdown table (best of ``--repeat`` runs, milliseconds). Target: every
operator within 1.5x of its bare FFT pair.
"""

import argparse
import time

import numpy as np
import scipy.fft

import elastic


def best_time(fn, repeat):
    fn()  # warm-up (plans, caches)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bare_fft(shape, padded):
    a = np.random.default_rng(0).normal(size=shape)
    return lambda: scipy.fft.irfft2(scipy.fft.rfft2(a, s=padded), s=padded)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512, 1024, 2048])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print("| cells | periodic (ms) | bare FFT n^2 (ms) | ratio | layer (ms) | ratio "
          "| free (ms) | bare FFT (2n)^2 (ms) | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        shape, lengths = (n, n), (1e-3, 1e-3)
        q = np.random.default_rng(1).normal(size=shape)
        ops = {
            "periodic": elastic.PeriodicHalfSpace(shape, lengths, 1.365e6, 0.499),
            "layer": elastic.BondedLayer(shape, lengths, 1.365e6, 0.499, thickness=1e-4),
            "free": elastic.FreeHalfSpace(shape, lengths, 1.365e6, 0.499),
        }
        t = {name: best_time(lambda op=op: op.displacement(q), args.repeat) for name, op in ops.items()}
        fft_n = best_time(bare_fft(shape, shape), args.repeat)
        fft_2n = best_time(bare_fft(shape, (2 * n, 2 * n)), args.repeat)
        print(f"| {n}^2 | {1e3 * t['periodic']:.2f} | {1e3 * fft_n:.2f} | {t['periodic'] / fft_n:.2f} "
              f"| {1e3 * t['layer']:.2f} | {t['layer'] / fft_n:.2f} "
              f"| {1e3 * t['free']:.2f} | {1e3 * fft_2n:.2f} | {t['free'] / fft_2n:.2f} |", flush=True)


if __name__ == "__main__":
    main()
