"""The ``elastic`` console script: a thin layer over the library.

Each subcommand is added by one function in ``COMMANDS`` (it returns its parser and sets
``func``, which maps the parsed arguments to a result dictionary); ``--json`` prints that
dictionary on stdout.
"""

import argparse
import json
import pathlib
import sys

import numpy as np

from . import reference
from .operators import FreeHalfSpace


def _demo(args):
    """Hertz pressure on the free half-space operator against the analytic displacement."""
    n, length = args.cells, args.width
    op = FreeHalfSpace((n, n), (length, length), args.young, args.poisson)
    x = (np.arange(n) + 0.5 - n / 2) * length / n
    X, Y = np.meshgrid(x, x, indexing="ij")
    r = np.hypot(X, Y)
    a = length / 4
    p0 = reference.hertz_peak_pressure(a, args.sphere_radius, op.contact_modulus)
    w = op.displacement(reference.hertz_pressure(r, p0, a))
    exact = reference.hertz_displacement(r, p0, a, op.contact_modulus)
    result = {
        "cells": n,
        "contact_radius": a,
        "peak_pressure": p0,
        "w_centre": float(w[n // 2 - 1:n // 2 + 1, n // 2 - 1:n // 2 + 1].mean()),
        "w_centre_exact": float(reference.hertz_displacement(0.0, p0, a, op.contact_modulus)),
        "max_rel_error": float(np.abs(w - exact).max() / exact.max()),
    }
    if args.out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(5, 3.5))
        i = n // 2
        ax.plot(x * 1e6, 0.5 * (w[:, i - 1] + w[:, i]) * 1e6, "o", ms=3, label="FreeHalfSpace (FFT)")
        ax.plot(x * 1e6, exact[:, i] * 1e6, "-", label="Hertz (analytic)")
        ax.set_xlabel("x (um)")
        ax.set_ylabel("w (um)")
        ax.set_title(f"Hertz load, {n}^2 cells, max error {result['max_rel_error']:.1e}")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "hertz_displacement.png", dpi=120)
        plt.close(fig)
        result["figure"] = str(out / "hertz_displacement.png")
    return result


def _add_demo(sub):
    p = sub.add_parser("demo", help="Hertz pressure on the free half-space: FFT operator vs analytic")
    p.add_argument("--cells", type=int, default=256, help="grid cells per side (default 256)")
    p.add_argument("--width", type=float, default=1e-3, help="domain side in m (default 1e-3)")
    p.add_argument("--young", type=float, default=1.365e6, help="Young's modulus E in Pa (default 1.365e6)")
    p.add_argument("--poisson", type=float, default=0.499, help="Poisson ratio (default 0.499)")
    p.add_argument("--sphere-radius", type=float, default=2e-3, help="sphere radius R in m (default 2e-3)")
    p.add_argument("--out", help="directory for the figure")
    p.set_defaults(func=_demo)
    return p


COMMANDS = [_add_demo]


def _print_human(result):
    for key, value in result.items():
        print(f"{key:>28s}: {value}")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="elastic", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in COMMANDS:
        add(sub).add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except ValueError as err:
        parser.exit(2, f"elastic {args.command}: error: {err}\n")
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        _print_human(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
