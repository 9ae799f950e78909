"""The elastic console script: a thin layer over the library.

Each subcommand is added by one function in ``COMMANDS`` (it returns its parser and sets
``func``, which maps the parsed arguments to a result dictionary); ``--json`` prints that
dictionary on stdout.
"""

import argparse
import json
import pathlib
import sys

import numpy as np

from . import constants, reference, unitcell, validation
from .operators import FreeHalfSpace


# demo grid: the contact diameter spans cells/2; 16 cells put 8 across it (centre error 0.9%,
# measured: 6% at 8 cells); 4096 keeps the doubled FFT grid (8192^2 complex) within 1 GB
DEMO_CELLS = (16, 4096)


def _check_demo(args):
    """Every demo option in range, named as on the command line, before any work."""
    lo, hi = DEMO_CELLS
    if not (lo <= args.cells <= hi and args.cells % 2 == 0):
        raise ValueError(f"--cells must be an even integer in [{lo}, {hi}] (the contact diameter spans "
                         f"cells/2), got {args.cells}")
    for option, value in (("--width", args.width), ("--young", args.young), ("--sphere-radius", args.sphere_radius)):
        validation.positive(option, value)
    if not -1 < args.poisson <= 0.5:
        raise ValueError(f"--poisson must lie in (-1, 0.5], got {args.poisson!r}")
    if args.out:
        validation.output_dir("--out", args.out)


def _demo(args):
    """Hertz pressure on the free half-space operator against the analytic displacement."""
    _check_demo(args)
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
        from matplotlib.figure import Figure  # no pyplot, no backend switch

        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        fig = Figure(figsize=(5, 3.5))
        ax = fig.add_subplot()
        i = n // 2
        ax.plot(x * 1e6, 0.5 * (w[:, i - 1] + w[:, i]) * 1e6, "o", ms=3, label="FreeHalfSpace (FFT)")
        ax.plot(x * 1e6, exact[:, i] * 1e6, "-", label="Hertz (analytic)")
        ax.set_xlabel("x (um)")
        ax.set_ylabel("w (um)")
        ax.set_title(f"Hertz load, {n}^2 cells, max error {result['max_rel_error']:.1e}")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "hertz_displacement.png", dpi=120)
        result["figure"] = str(out / "hertz_displacement.png")
    return result


def _add_demo(sub):
    p = sub.add_parser("demo", help="Hertz pressure on the free half-space: FFT operator vs analytic")
    p.add_argument("--cells", type=int, default=256,
                   help=f"grid cells per side, even, in [{DEMO_CELLS[0]}, {DEMO_CELLS[1]}] (default 256)")
    p.add_argument("--width", type=float, default=1e-3, help="domain side in m (default 1e-3)")
    p.add_argument("--young", type=float, default=constants.YOUNG,
                   help="Young's modulus E in Pa (default: the paper's, %(default)g)")
    p.add_argument("--poisson", type=float, default=constants.POISSON,
                   help="Poisson ratio (default: the paper's, %(default)g)")
    p.add_argument("--sphere-radius", type=float, default=2e-3, help="sphere radius R in m (default 2e-3)")
    p.add_argument("--out", help="directory for the figure")
    p.set_defaults(func=_demo)
    return p


def _add_pillar_args(p, period_required=True, pressure=True):
    """The unit-cell arguments shared by unitcell, critical-forces and figures (paper defaults)."""
    d = unitcell.PAPER
    if period_required:
        p.add_argument("--period", type=float, required=True, help="pillar period d_p in m")
    if pressure:
        p.add_argument("--pressure", type=float, required=True, help="average pressure p_av in Pa")
    p.add_argument("--radius", type=float, default=d["radius"], help=f"pillar radius r_p in m (default {d['radius']})")
    p.add_argument("--height", type=float, default=d["height"],
                   help=f"pillar height h_p in m; inf = tall pillars, tops only (default {d['height']})")
    p.add_argument("--edge-width", type=float, default=d["edge_width"],
                   help=f"smooth pillar edge width s_p in m (default {d['edge_width']})")
    p.add_argument("--young", type=float, default=d["young"], help=f"Young's modulus E in Pa (default {d['young']})")
    p.add_argument("--poisson", type=float, default=d["poisson"], help=f"Poisson ratio (default {d['poisson']})")
    p.add_argument("--contact", choices=("penalty", "hard"), default="penalty",
                   help="base/pillar contact law: paper eq 5 penalty or hard wall (default penalty)")
    p.add_argument("--stiffness", type=float, default=d["stiffness"],
                   help=f"penalty C_f in Pa m^-3/2 (default {d['stiffness']:g})")
    p.add_argument("--thickness", type=float, default=None,
                   help="elastomer layer thickness H in m on a rigid support (default: half-space)")
    p.add_argument("--cells", type=int, default=None,
                   help="grid cells per period, even (default: a power of two >= 64 with 8 cells "
                        "across s_p, 16 across r_p for tall pillars; 64 at d_p = 17 um)")


def _pillar_kwargs(args):
    return dict(period=args.period, radius=args.radius, height=args.height, edge_width=args.edge_width,
                young=args.young, poisson=args.poisson, contact=args.contact, stiffness=args.stiffness,
                thickness=args.thickness, cells=args.cells)


def _unitcell(args):
    """Steady unit-cell contact of the pillar array (issue 3)."""
    result = unitcell.solve_unitcell(pressure=args.pressure, **_pillar_kwargs(args)).summary()
    if not result["converged"]:
        print(f"elastic unitcell: error: NOT converged (residual {result['residual']:.2e} after "
              f"{result['iterations']} iterations); the numbers below are not an answer", file=sys.stderr)
    return result


def _add_unitcell(sub):
    p = sub.add_parser("unitcell", help="steady contact of one pillar-array unit cell at average pressure p_av")
    _add_pillar_args(p)
    p.set_defaults(func=_unitcell)
    return p


def _critical_forces(args):
    """F1 (first base contact, beta) and F2 (contact reaches alpha), N, each to 1%."""
    return unitcell.critical_forces(**_pillar_kwargs(args))


def _add_critical_forces(sub):
    p = sub.add_parser("critical-forces", help="forces per pillar F1 (base contact at beta) and F2 (at alpha)")
    _add_pillar_args(p, pressure=False)
    p.set_defaults(func=_critical_forces)
    return p


def _fem_check(args):
    """The unit cell as a 3D finite element layer against the spectral answer."""
    from . import fem  # lazily: scikit-fem is only needed here

    # only the options given, so that fem_check's own defaults apply to the rest
    kwargs = {k: getattr(args, k) for k in ("period", "thickness", "pressure", "cells")
              if getattr(args, k) is not None}
    return fem.fem_check(**kwargs)


def _add_fem_check(sub):
    p = sub.add_parser("fem-check", help="3D finite element check of the unit cell (scikit-fem) "
                                         "against the spectral solve; keys spectral, fem, rel_error")
    p.add_argument("--period", type=float, default=None, help="pillar period d_p in m (default: fem_check's)")
    p.add_argument("--thickness", type=float, default=None, help="layer thickness H in m (default: fem_check's)")
    p.add_argument("--pressure", type=float, default=None, help="average pressure p_av in Pa (default: fem_check's)")
    p.add_argument("--cells", type=int, default=None, help="spectral grid cells per period (default: fem_check's)")
    p.set_defaults(func=_fem_check)
    return p


def _figures(args):
    """Paper Figs 9 and 10 as PNGs in ``args.out``."""
    from matplotlib.figure import Figure  # no pyplot, no backend switch

    out = validation.output_dir("--out", args.out)
    out.mkdir(parents=True, exist_ok=True)
    um = 1e6
    pressure = 1e5
    if args.quick:
        periods9, periods10, factors = [10e-6, 17e-6, 30e-6], [17e-6], (1.0, 1.5, 4.0)
    else:
        periods9 = [8e-6, 10e-6, 12e-6, 15e-6, 17e-6, 20e-6, 25e-6, 35e-6, 50e-6, 70e-6, 100e-6]
        periods10, factors = [15e-6, 17e-6, 20e-6, 25e-6], (1.0, 1.05, 1.15, 1.3, 1.6, 2.0, 3.0, 4.0, 6.0)
    result = {}

    f9 = unitcell.fig9_data(periods9, pressure=pressure, cells=args.cells)
    fig = Figure(figsize=(5, 4))
    ax = fig.add_subplot()
    gw = f9["gap_width"] * um
    ax.loglog(gw, f9["delta"] * um, "o-", label=r"$\delta$")
    ax.loglog(gw, f9["protrusion_alpha"] * um, "s-", label=r"$\delta + \Delta z$ at $\alpha$")
    ax.loglog(gw, f9["protrusion_beta"] * um, "^-", label=r"$\delta + \Delta z$ at $\beta$")
    # slope-2 triangle below the large-period end
    x0, x1 = gw[-3], gw[-1]
    y0 = 0.5 * f9["protrusion_beta"][-3] * um
    ax.loglog([x0, x1, x1, x0], [y0, y0, y0 * (x1 / x0) ** 2, y0], "k-", lw=0.8)
    ax.text(x1 * 1.05, y0 * (x1 / x0), "2", va="center")
    ax.set_xlabel(r"gap width $d_p - 2 r_p$ (um)")
    ax.set_ylabel("deformation (um)")
    ax.set_title(f"Fig. 9: tall pillars, $p_{{av}}$ = {pressure / 1e3:g} kPa, half-space")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig9_protrusion.png", dpi=120)
    result["fig9"] = str(out / "fig9_protrusion.png")

    f10 = unitcell.fig10_data(periods10, force_factors=factors, cells=args.cells)
    d = f10["map_period"]
    fig = Figure(figsize=(3 * len(f10["maps"]), 3.2))
    axes = fig.subplots(1, len(f10["maps"]))
    for ax, m in zip(axes, f10["maps"]):
        n = m["base_contact"].shape[0]
        # roll so that beta (index 0) is the centre of the picture, pillars in the corners
        contact = np.roll(m["base_contact"], (n // 2, n // 2), axis=(0, 1)).T
        pillar = np.roll(m["topography"] > unitcell.BASE_LEVEL * f10["height"], (n // 2, n // 2), axis=(0, 1)).T
        img = np.where(pillar, 0.35, np.where(contact, 1.0, 0.0))
        ax.imshow(img, origin="lower", extent=[-d / 2 * um, d / 2 * um, -d / 2 * um, d / 2 * um],
                  cmap="Greys", vmin=0, vmax=1.0, interpolation="nearest")
        ax.set_title(f"$F_p$ = {m['force'] * um:.1f} uN", fontsize=9)
        ax.set_xlabel("x (um)")
    axes[0].set_ylabel("y (um)")
    fig.suptitle(f"Fig. 10a: base contact (black), pillars (grey), d_p = {d * um:g} um; "
                 f"F1 = {f10['map_F1'] * um:.1f} uN, F2 = {f10['map_F2'] * um:.1f} uN", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig10a_contact_maps.png", dpi=120)
    fig = Figure(figsize=(5.5, 4))
    ax = fig.add_subplot()
    for i, c in enumerate(f10["curves"]):
        col = f"C{i}"
        ax.plot(c["force"] * um, c["s_cl_diagonal"] * um, "-", color=col, label=f"d_p = {c['period'] * um:g} um")
        ax.plot(c["force"] * um, c["s_cl_axis"] * um, "--", color=col)
        ax.axhline(c["period"] / 2 * um, color=col, ls=":", lw=0.8)
        ax.axhline((np.sqrt(2) / 2 * c["period"] - f10["radius"]) * um, color=col, ls="-.", lw=0.8)
    ax.set_xlim(0, None)
    ax.set_xlabel("force per pillar $F_p$ (uN)")
    ax.set_ylabel(r"$s_{cl}$ from $\beta$ (um)")
    ax.set_title("Fig. 10b: diagonal (solid), axis (dashed);\n"
                 r"limits $d_p/2$ (dotted), $\sqrt{2}/2\,d_p - r_p$ (dash-dot)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig10b_s_cl.png", dpi=120)
    result["fig10a"] = str(out / "fig10a_contact_maps.png")
    result["fig10b"] = str(out / "fig10b_s_cl.png")
    result["critical_forces"] = {f"{c['period'] * um:g} um": {"F1": c["F1"], "F2": c["F2"]} for c in f10["curves"]}
    return result


def _add_figures(sub):
    p = sub.add_parser("figures", help="write PNGs reproducing the paper's Figs 9 and 10")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--cells", type=int, default=None, help="grid cells per period (default: per period)")
    p.add_argument("--quick", action="store_true", help="fewer points (a smoke run)")
    p.set_defaults(func=_figures)
    return p


COMMANDS = [_add_demo, _add_unitcell, _add_critical_forces, _add_fem_check, _add_figures]


def _print_human(result):
    for key, value in result.items():
        print(f"{key:>28s}: {value}")


def main(argv=None):
    from importlib import metadata

    try:
        version = metadata.version("filmflow")  # elastic ships in the filmflow distribution
    except metadata.PackageNotFoundError:
        version = "0+unknown"
    parser = argparse.ArgumentParser(prog="elastic", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"elastic {version}")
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
    # an answer that did not reach its tolerance is a failure, whatever was printed
    return 1 if result.get("converged") is False else 0


if __name__ == "__main__":
    sys.exit(main())
