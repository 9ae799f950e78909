"""The filmflow console script: run a configuration, print configurations, run the demo.

    filmflow run CONFIG.toml --out DIR [--quiet] [--overwrite]
    filmflow config --print-defaults | --check CONFIG.toml
    filmflow demo --out DIR [--quiet] [--overwrite] | --print-config
    filmflow figures DIR
    filmflow paper --figure 5|7|8 --out DIR [--quick] [--jobs N]
    filmflow compare CONFIG.toml --out DIR [--json] [--tolerances 1e-4,1e-6,1e-8]

Bad input (configuration, output directory) is reported on stderr with exit code 2 before
any work starts; a run that fails part-way exits with 1, keeps its files and says why.
"""

import argparse
import pathlib
import signal
import sys
from types import SimpleNamespace

from .config import Config, demo_config, load_config


def _check_out(path):
    """``--out`` is a directory that exists or can be created, and takes files (creates nothing)."""
    from elastic._checks import output_dir  # the elastic package loads its FFT operators

    return output_dir("--out", path)


def _log(args, *text):
    if not getattr(args, "quiet", False):
        print(*text)


def _execute(args, config):
    """Check the output directory, build the model, run with a writer, print the summary."""
    from .driver import RunError, run
    from .io import RunWriter, check_output_dir

    _check_out(args.out)
    check_output_dir(args.out, args.overwrite)
    # FiPy and the kernels: only once the input is known good
    from .coupling import build_model

    model = build_model(config)
    with RunWriter(args.out, config, overwrite=args.overwrite) as writer:
        try:
            summary = run(model, writer, progress=not args.quiet)
        except RunError as err:
            print(f"filmflow {args.command}: run failed: {err}\n  files kept in {args.out}", file=sys.stderr)
            return 1, err.summary
    _log(args, f"{summary.message}; {summary.iterations} fixed-point iterations, "
               f"{summary.wall_time:.1f} s wall time; output in {args.out}")
    return 0, summary


def _run(args):
    config = load_config(args.config)
    return _execute(args, config)[0]


def _config(args):
    if args.check:
        cfg = load_config(args.check)
        print(f"{args.check}: valid; Hertz contact radius {cfg.hertz_contact_radius:.4g} m, "
              f"peak pressure {cfg.hertz_peak_pressure:.4g} Pa, dx {cfg.domain.dx:.4g} m")
    else:
        sys.stdout.write(Config().to_toml(header="filmflow configuration: the defaults"))
    return 0


def _demo(args):
    config = demo_config()
    if args.print_config:
        sys.stdout.write(config.to_toml(header="filmflow demo configuration (filmflow run accepts it)"))
        return 0
    if not args.out:
        raise ValueError("demo needs --out DIR (or --print-config)")
    code, summary = _execute(args, config)
    if summary.steps:
        for path in write_figures(args.out):
            _log(args, f"wrote {path}")
    return code


def _figures(args):
    for path in write_figures(args.dir):
        print(f"wrote {path}")
    return 0


def _compare(args):
    """Both schemes on one configuration: DIR/compare.json and the two comparison plots."""
    import json

    from .compare import check_tolerance

    config = load_config(args.config)
    # every option checked before the expensive run, so that nothing computed is lost
    tolerances = ([check_tolerance("--tolerances", t.strip()) for t in args.tolerances.split(",")]
                  if args.tolerances is not None else None)
    if args.reference_tolerance is not None:
        check_tolerance("--reference-tolerance", args.reference_tolerance)
    report_path = _check_out(args.out) / "compare.json"
    if report_path.exists() and not args.overwrite:
        raise ValueError(f"{str(report_path)!r} exists; choose another --out or pass --overwrite")
    from .compare import compare  # FiPy: only once the input is known good

    report = compare(config, args.out, tolerances=tolerances, reference_tolerance=args.reference_tolerance)
    if args.json:
        print(json.dumps(report, indent=2))
    elif not report["steps"]:
        print(f"no step to compare: {report['sequential_status']}; {report['monolithic_status']}")
    else:
        print(f"{report['steps']} steps: max |dh|/h = {report['max_rel_diff_h']:.2e}, "
              f"load {report['max_rel_diff_load']:.2e}; iterations {report['iterations_sequential']} "
              f"fixed-point / {report['iterations_monolithic']} Newton; wall {report['wall_sequential']:.1f} s / "
              f"{report['wall_monolithic']:.1f} s; output in {args.out}")
    failed = report["monolithic_status"] != "completed" or report["sequential_status"] != "completed"
    return 1 if failed else 0


def write_figures(out_dir, count=4):
    """Figures of a run directory (PNG, matplotlib Agg), from its files: ``profiles.png`` (h and
    p along y = 0 at ``count`` times spread in log time), ``h_center.png`` (h at the origin
    against time, log axes), ``h_map.png`` (h at the last snapshot). Returns the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .diagnostics import axis_profile
    from .io import list_snapshots, read_diagnostics, read_snapshot

    out = pathlib.Path(out_dir)
    paths = list_snapshots(out)
    if not paths:
        raise ValueError(f"no snapshots in {str(out)!r}")
    snaps = [read_snapshot(p) for p in paths]
    times = np.array([s["time"] for s in snaps])
    # the start, the end, and snapshots evenly spaced in log time between them
    positive = times[times > 0]
    pick = {0, len(snaps) - 1}
    if positive.size > 1:
        for target in np.geomspace(positive[0], positive[-1], max(count - 1, 1)):
            pick.add(int(np.argmin(np.abs(np.log(np.maximum(times, positive[0] * 1e-3)) - np.log(target)))))
    written = []

    fig, (ax_h, ax_p) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    for i in sorted(pick):
        s = snaps[i]
        geometry = SimpleNamespace(x=s["x"], y=s["y"])
        r, h = axis_profile(geometry, s["h"])
        _, p = axis_profile(geometry, s["p"])
        label = f"t = {s['time']:.3g} s"
        ax_h.plot(r * 1e6, h * 1e6, label=label)
        ax_p.plot(r * 1e6, p * 1e-3, label=label)
    _, z = axis_profile(geometry, snaps[-1]["topography"])
    if np.any(z > 0):  # pillars as grey bands (h is measured from the base plane or a pillar top)
        ax_h.fill_between(r * 1e6, 0, 1, where=z > 0.01 * z.max(), color="0.85", label="pillars",
                          transform=ax_h.get_xaxis_transform())
    ax_h.set_ylabel("h (um)")
    ax_h.set_yscale("log")
    ax_p.set_ylabel("p_f (kPa)")
    ax_p.set_xlabel("x (um), along y = 0")
    ax_h.legend(fontsize=7)
    fig.tight_layout()
    written.append(out / "profiles.png")
    fig.savefig(written[-1], dpi=120)
    plt.close(fig)

    d = read_diagnostics(out)
    keep = d["time"] > 0
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.loglog(d["time"][keep], d["h_center"][keep] * 1e6, "-")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("h at the origin (um)")
    fig.tight_layout()
    written.append(out / "h_center.png")
    fig.savefig(written[-1], dpi=120)
    plt.close(fig)

    s = snaps[-1]
    x, y, h = s["x"], s["y"], s["h"]
    if x[0] > 0:  # quarter domain: mirror onto the full square for the picture
        x, y = np.concatenate([-x[::-1], x]), np.concatenate([-y[::-1], y])
        h = np.concatenate([h[::-1], h], axis=0)
        h = np.concatenate([h[:, ::-1], h], axis=1)
    fig, ax = plt.subplots(figsize=(5, 4.2))
    mesh = ax.pcolormesh(x * 1e6, y * 1e6, h.T * 1e6, shading="auto", cmap="viridis",
                         norm=matplotlib.colors.LogNorm())
    fig.colorbar(mesh, ax=ax, label="h (um)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (um)")
    ax.set_ylabel("y (um)")
    ax.set_title(f"film thickness at t = {s['time']:.3g} s")
    fig.tight_layout()
    written.append(out / "h_map.png")
    fig.savefig(written[-1], dpi=120)
    plt.close(fig)
    return written


def _paper(args):
    """Run the cases a paper figure needs (reusing completed ones) and draw it."""
    import time

    from .paper import FIGURE5_LEVELS, FIGURE_PERIODS, run_cases
    from .plots import FIGURES

    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    out = _check_out(args.out)
    periods = FIGURE_PERIODS[args.figure]
    _log(args, f"figure {args.figure}: {len(periods)} cases ({'quick' if args.quick else 'full'} settings) "
               f"in {out}, {args.jobs} process(es)")
    start = time.perf_counter()
    results = run_cases(periods, out, quick=args.quick, jobs=args.jobs, log=lambda line: _log(args, line))
    good = [name for name, r in results.items() if r.get("status") == "completed"]
    options = {"levels": FIGURE5_LEVELS["quick" if args.quick else "full"]} if args.figure == 5 else {}
    for path in FIGURES[args.figure](out, good, **options):
        _log(args, f"wrote {path}")
    _log(args, f"{time.perf_counter() - start:.0f} s wall time")
    failed = sorted(set(results) - set(good))
    if failed:
        print(f"filmflow paper: cases failed: {', '.join(failed)} (files kept in {out})", file=sys.stderr)
        return 1
    return 0


def _parser():
    parser = argparse.ArgumentParser(prog="filmflow", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run a configuration file")
    p.add_argument("config", help="TOML configuration (see: filmflow config --print-defaults)")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_run)
    runs = [p]

    p = sub.add_parser("config", help="print the default configuration or check a file")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--print-defaults", action="store_true", help="print the complete default TOML")
    g.add_argument("--check", metavar="CONFIG.toml", help="validate a configuration file")
    p.set_defaults(func=_config)

    p = sub.add_parser("demo", help="squeeze-out onto a pillar array from a Hertz start, with figures")
    p.add_argument("--out", help="output directory")
    p.add_argument("--print-config", action="store_true", help="print the demo configuration and exit")
    p.set_defaults(func=_demo)
    runs.append(p)

    p = sub.add_parser("figures", help="draw the figures of a run directory")
    p.add_argument("dir", help="run directory")
    p.set_defaults(func=_figures)

    p = sub.add_parser("paper", help="run the paper's cases for Fig. 5, 7 or 8 and draw the figure")
    p.add_argument("--figure", type=int, choices=(5, 7, 8), required=True, help="paper figure")
    p.add_argument("--out", required=True, help="output directory (one sub-directory per case, reused)")
    p.add_argument("--quick", action="store_true", help="coarse settings: minutes instead of hours per case")
    p.add_argument("--jobs", type=int, default=2, help="cases run in parallel (processes; default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_paper)

    p = sub.add_parser("compare", help="sequential fixed point against the monolithic Newton reference")
    p.add_argument("config", help="TOML configuration")
    p.add_argument("--out", required=True, help="output directory (compare.json and plots)")
    p.add_argument("--json", action="store_true", help="print compare.json to stdout")
    p.add_argument("--overwrite", action="store_true", help="replace a compare.json already in --out")
    p.add_argument("--tolerances", help="comma-separated fixed-point tolerances to sweep, e.g. 1e-4,1e-6,1e-8")
    p.add_argument("--reference-tolerance", type=float, default=None,
                   help="Newton tolerance (default: the smallest of solver.tolerance and --tolerances)")
    p.set_defaults(func=_compare)

    for p in runs:
        p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
        p.add_argument("--overwrite", action="store_true", help="replace a run already in the output directory")
    return parser


class _Terminated(KeyboardInterrupt):
    """SIGTERM (a batch system's time limit, ``kill``), raised like Ctrl-C so that the driver
    writes the last good state and summary.json before the process ends."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv=None):
    parser = _parser()
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"filmflow {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(f"filmflow {args.command}: {'terminated' if isinstance(err, _Terminated) else 'interrupted'}; "
              f"files kept", file=sys.stderr)
        return 143 if isinstance(err, _Terminated) else 130
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
