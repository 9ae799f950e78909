"""The 3D finite-element check of case 1 (flat punch on the unit cell) against the spectral
bonded layer: agreement for several H/d_p and the FEM error under refinement.

    python benchmarks/bench_fem.py [--ratios 0.5 1 4] [--divisions 4 8 12 16 24] [--cells 2048]

``--ratios``: H/d_p at the mesh ``d_p/--mesh`` (default 16); ``--divisions``: the refinement
at H = d_p (mesh size d_p/N). Prints two Markdown tables (relative errors in %, FEM minus
spectral, spectral = ``elastic.solve_unitcell`` on ``--cells``^2). Takes ~6 minutes.
"""

import argparse

from elastic.fem import fem_check

KEYS = ("delta", "protrusion_alpha", "protrusion_beta")


def row(label, out):
    e = out["rel_error"]
    return (f"| {label} | d/{out['period_over_mesh']} | {out['dofs']} | "
            f"{out['wall_time']:.1f} | " + " | ".join(f"{100 * e[k]:+.2f}" for k in KEYS) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--period", type=float, default=17e-6)
    ap.add_argument("--ratios", type=float, nargs="+", default=[0.5, 1.0, 4.0])
    ap.add_argument("--mesh", type=int, default=16, help="mesh size d_p/MESH for the H/d_p table")
    ap.add_argument("--divisions", type=int, nargs="+", default=[4, 8, 12, 16, 24])
    ap.add_argument("--cells", type=int, default=2048)
    args = ap.parse_args()
    d = args.period
    head = ("| {} | mesh size | dofs | FEM wall time (s) | delta error (%) | protrusion alpha "
            "error (%) | protrusion beta error (%) |\n|---|---|---|---|---|---|---|")
    print(head.format("H/d_p"))
    for ratio in args.ratios:
        out = fem_check(period=d, thickness=ratio * d, mesh_size=d / args.mesh, cells=args.cells)
        out["period_over_mesh"] = args.mesh
        print(row(f"{ratio:g}", out), flush=True)
        print(f"<!-- spectral {out['spectral']} fem {out['fem']} -->", flush=True)
    print()
    print(head.format("H/d_p = 1, refinement"))
    for n in args.divisions:
        out = fem_check(period=d, thickness=d, mesh_size=d / n, cells=args.cells)
        out["period_over_mesh"] = n
        print(row("1", out), flush=True)


if __name__ == "__main__":
    main()
