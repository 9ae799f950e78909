"""The filmflow console script: run a configuration, print configurations, run the demo.

    filmflow run CONFIG.toml --out DIR [--quiet] [--overwrite | --resume]
    filmflow config --print-defaults | --check CONFIG.toml
    filmflow demo [--case squeeze|dewetting] --out DIR [--quiet] [--overwrite] | --print-config
    filmflow plot DIR [--time T]            (figures also works)
    filmflow movie DIR [--out FILE.mp4|FILE.gif] [--fps N]
    filmflow sweep SWEEP.toml --out DIR [--scheduler ADDRESS] [--workers N]
    filmflow paper --figure 5|7|8 --out DIR [--setting small|full] [--jobs N] [--scheduler ADDRESS]
    filmflow compare CONFIG.toml --out DIR [--json] [--quiet] [--tolerances 1e-4,1e-6,1e-8]

Bad input (configuration, output directory) is reported on stderr with exit code 2 before
any work starts; a run that fails part-way exits with 1, keeps its files and says why.
"""

import argparse
import pathlib
import sys

from .config import Config, load_config
from .io import Terminated, sigterm_as_interrupt


def _check_out(path):
    """``--out`` is a directory that exists or can be created, and takes files (creates nothing)."""
    from elastic.validation import output_dir  # here: only the commands that write files need it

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
    from .api import model_for

    model = model_for(config)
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
    if args.resume:
        return _resume(args, config)
    return _execute(args, config)[0]


def _resume(args, config):
    """Continue the killed run in ``args.out`` from its checkpoint (refused unless it is a
    checkpoint of ``config`` written by this version)."""
    if args.overwrite:
        raise ValueError("--resume continues the run in --out; it cannot be combined with --overwrite")
    from .api import run
    from .driver import RunError

    try:
        result = run(config, args.out, progress=not args.quiet, resume=True)
    except RunError as err:
        print(f"filmflow {args.command}: run failed: {err}\n  files kept in {args.out}", file=sys.stderr)
        return 1
    s = result.summary
    _log(args, f"{s['message']} (resumed after step {s['resumed_after']}); {s['iterations']} fixed-point "
               f"iterations; output in {args.out}")
    return 0


def _config(args):
    if args.check:
        cfg = load_config(args.check)
        print(f"{args.check}: valid; Hertz contact radius {cfg.hertz_contact_radius:.4g} m, "
              f"peak pressure {cfg.hertz_peak_pressure:.4g} Pa, dx {cfg.domain.dx:.4g} m")
    else:
        sys.stdout.write(Config().to_toml(header="filmflow configuration: the defaults"))
    return 0


def _demo(args):
    from .demos import DEMOS

    config = DEMOS[args.case]()
    if args.print_config:
        sys.stdout.write(config.to_toml(header="filmflow demo configuration (filmflow run accepts it)"))
        return 0
    if not args.out:
        raise ValueError("demo needs --out DIR (or --print-config)")
    code, summary = _execute(args, config)
    if summary.steps:
        for path in write_figures(args.out):
            _log(args, f"wrote {path}")
        _log(args, f"a movie of it: filmflow movie {args.out}")
    return code


def _plot(args):
    from .plots import plot_run

    for path in plot_run(args.dir, time=args.time):
        print(f"wrote {path}")
    return 0


def _movie(args):
    if args.fps <= 0:
        raise ValueError(f"--fps must be > 0, got {args.fps}")
    if args.out and pathlib.Path(args.out).suffix not in (".mp4", ".gif"):
        raise ValueError(f"--out must end in .mp4 or .gif, got {args.out!r}")
    from .plots import movie

    print(f"wrote {movie(args.dir, args.out, fps=args.fps)}")
    return 0


def _sweep(args):
    from .sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    out = pathlib.Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output directory {str(out)!r} exists and is not a directory")
    where = args.scheduler or f"a local cluster of {args.workers or 2} worker processes"
    _log(args, f"{len(sweep.cases)} cases ({sweep.mode} of {', '.join(sweep.keys)}) in {out}, on {where}")
    rows, _ = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                        log=lambda line: _log(args, line))
    failed = [r["case"] for r in rows if r["status"] != "completed"]
    _log(args, f"table: {out / 'summary.csv'} and {out / 'summary.nc'}")
    if failed:
        print(f"filmflow sweep: {len(failed)} of {len(rows)} cases failed: {', '.join(failed)} "
              f"(see {out / 'summary.csv'})", file=sys.stderr)
        return 1
    return 0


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

    log = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    report = compare(config, args.out, tolerances=tolerances, reference_tolerance=args.reference_tolerance, log=log)
    if args.json:
        print(json.dumps(report, indent=2))
    elif not report["steps"]:
        print(f"no step to compare: {report['sequential_status']}; {report['monolithic_status']}")
    else:
        print(f"{report['steps']} steps: max |dh|/h = {report['max_rel_diff_h']:.2e}, "
              f"RMS dh/h {report['max_rms_rel_diff_h']:.2e} ({report['rms_over_bound_h']:.2f} of "
              f"steps x tolerance), load {report['max_rel_diff_load']:.2e}; iterations {report['iterations_sequential']} "
              f"fixed-point / {report['iterations_monolithic']} Newton; wall {report['wall_sequential']:.1f} s / "
              f"{report['wall_monolithic']:.1f} s; output in {args.out}")
        local = report["local"]
        if local and local["steps"]:
            print(f"each step from the fixed point's own state: RMS dh/h up to {local['max_over_tolerance']:.2f} x "
                  f"(median {local['median_over_tolerance']:.2f} x) the two tolerances; {local['status']}")
    failed = report["monolithic_status"] != "completed" or report["sequential_status"] != "completed"
    return 1 if failed else 0


def write_figures(out_dir):
    """The figures of a run directory (:func:`filmflow.plots.plot_run`); returns the paths."""
    from .plots import plot_run

    return plot_run(out_dir)


def _paper(args):
    """Run the cases a paper figure needs (reusing completed ones) and draw it."""
    import time

    from .paper import FIGURE5_LEVELS, FIGURE_PERIODS, run_cases
    from .plots import FIGURES

    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    out = _check_out(args.out)
    periods = FIGURE_PERIODS[args.figure]
    _log(args, f"figure {args.figure}: {len(periods)} cases ({args.setting} settings) "
               f"in {out}, {args.jobs} process(es)")
    start = time.perf_counter()
    results = run_cases(periods, out, setting=args.setting, workers=args.jobs, scheduler=args.scheduler,
                        log=lambda line: _log(args, line))
    good = [name for name, r in results.items() if r.get("status") == "completed"]
    options = {"levels": FIGURE5_LEVELS[args.setting]} if args.figure == 5 else {}
    for path in FIGURES[args.figure](out, good, **options):
        _log(args, f"wrote {path}")
    _log(args, f"{time.perf_counter() - start:.0f} s wall time")
    failed = sorted(set(results) - set(good))
    if failed:
        print(f"filmflow paper: cases failed: {', '.join(failed)} (files kept in {out})", file=sys.stderr)
        return 1
    return 0


def _parser():
    from . import __version__

    parser = argparse.ArgumentParser(prog="filmflow", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"filmflow {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run a configuration file")
    p.add_argument("config", help="TOML configuration (see: filmflow config --print-defaults)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--resume", action="store_true", help="continue the killed run in --out from its checkpoint")
    p.set_defaults(func=_run)
    runs = [p]

    p = sub.add_parser("config", help="print the default configuration or check a file")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--print-defaults", action="store_true", help="print the complete default TOML")
    g.add_argument("--check", metavar="CONFIG.toml", help="validate a configuration file")
    p.set_defaults(func=_config)

    p = sub.add_parser("demo", help="a built-in case with figures: squeeze-out (default) or dewetting")
    p.add_argument("--case", choices=("squeeze", "dewetting"), default="squeeze",
                   help="squeeze: squeeze-out onto a pillar array (about 15 s); dewetting: a dry spot growing "
                        "on a pillar array (under a minute)")
    p.add_argument("--out", help="output directory")
    p.add_argument("--print-config", action="store_true", help="print the demo configuration and exit")
    p.set_defaults(func=_demo)
    runs.append(p)

    p = sub.add_parser("figures", help="draw the figures of a run directory")
    p.add_argument("dir", help="run directory")
    p.set_defaults(func=_figures)

    p = sub.add_parser("plot", help="figures of a run directory: maps, dry-spot growth, profiles (PNG)")
    p.add_argument("dir", help="run directory")
    p.add_argument("--time", type=float, default=None, help="time (s) of the maps (default: the last snapshot)")
    p.set_defaults(func=_plot)

    p = sub.add_parser("movie", help="movie of the film thickness over the snapshots of a run (MP4 or GIF)")
    p.add_argument("dir", help="run directory")
    p.add_argument("--out", help="file to write, .mp4 or .gif (default DIR/movie.mp4)")
    p.add_argument("--fps", type=float, default=8, help="frames per second (default 8)")
    p.set_defaults(func=_movie)

    p = sub.add_parser("sweep", help="run a parameter sweep on Dask; one table of the cases' summaries")
    p.add_argument("sweep", help="sweep TOML: base = \"case.toml\", mode = \"product\"|\"zip\", [sweep] keys")
    p.add_argument("--out", required=True, help="output directory (one run directory per case, reused)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="worker processes of the local cluster (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_sweep)

    p = sub.add_parser("paper", help="run the paper's cases for Fig. 5, 7 or 8 and draw the figure")
    p.add_argument("--figure", type=int, choices=(5, 7, 8), required=True, help="paper figure")
    p.add_argument("--out", required=True, help="output directory (one sub-directory per case, reused)")
    p.add_argument("--setting", choices=("small", "medium", "full"), default="full",
                   help="full: the paper's 250 um contact (about an hour per case); medium: an 80 um contact and "
                        "small: a 40 um contact at the same resolution and contact pressure (minutes per case)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes of the local Dask cluster (default 2)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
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
    p.add_argument("--quiet", action="store_true", help="no progress bar, no line per replayed step")
    p.set_defaults(func=_compare)

    for p in runs:
        p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
        p.add_argument("--overwrite", action="store_true", help="replace a run already in the output directory")
    return parser


def main(argv=None):
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        with sigterm_as_interrupt():
            return args.func(args)
    except ValueError as err:
        print(f"filmflow {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(f"filmflow {args.command}: {'terminated' if isinstance(err, Terminated) else 'interrupted'}; "
              f"files kept", file=sys.stderr)
        return 143 if isinstance(err, Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())
