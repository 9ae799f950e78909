"""Sequential fixed point against the monolithic Newton reference on one configuration.

The sequential scheme (:class:`filmflow.coupling.CoupledFilm`) runs first under
:func:`filmflow.driver.run` with its adaptive step; the accepted step sizes are then replayed
by :class:`filmflow.monolithic.MonolithicFilm` from the same initial state, so the two
trajectories are compared step by step at equal times. ``DIR/compare.json`` holds (SI units)

- ``max_rel_diff_h``: ``max |h_seq - h_mono| / h_seq`` over all steps and cells;
- ``max_rel_diff_load``: ``max |integral q_seq dA - integral q_mono dA| / F`` over all steps;
- ``max_rms_rel_diff_h``: the largest over steps of ``RMS over cells of (h_seq - h_mono) / h_seq``,
  the norm both solvers converge in (the fixed point lets single cells reach 100 times its
  tolerance, so the max norm above is not bounded by it); ``rms_bound_h``: the accumulated
  bound after the last step, ``steps x (tolerance_sequential + tolerance_monolithic)``;
  ``rms_over_bound_h``: the largest over steps n of the RMS difference over ``n x`` that sum
  (agreement to steps x tolerance: <= 1; per step in ``per_step``);
- ``t_nuc_sequential``, ``t_nuc_monolithic``: first time (s) with a dry area, as in
  :func:`filmflow.diagnostics.nucleation_time` (base-plane film below the spinodal
  thickness; null without wetting, or if it never happens);
- ``steps``; ``iterations_sequential`` (fixed-point iterations), ``iterations_monolithic``
  (Newton iterations), totals over the replayed steps; ``linear_iterations_*`` (Krylov:
  the FiPy GMRES iterations of the sequential increment solves; the outer GMRES iterations of
  Newton and, separately, the FiPy GMRES iterations inside its preconditioner);
- ``wall_sequential``, ``wall_monolithic``: seconds spent in the accepted steps;
- ``tolerance_sweep`` (with ``tolerances``): the sequential scheme at each fixed-point
  tolerance replaying the same steps, against the same monolithic trajectory (both norms and the
  bound with that tolerance; a replay has no
  step control: it stops at its first failed step, named in ``failure``, and the entry's
  ``iterations_monolithic``/``wall_monolithic`` cover the same steps);
- ``local``: each accepted step solved by Newton from the fixed point's own state and history
  (independent steps): per step the RMS of (h_seq - h_mono) / h_seq over the two tolerances
  (``max_over_tolerance``, ``median_over_tolerance``: 1 means each step solved to its
  tolerance; a step the fixed point accepted after a stall may sit at 3), and
  ``growth_over_local_sum``, the trajectories' final difference over the sum of those local
  differences (> 1: the earlier steps' errors grew along the trajectory, as a perturbation
  of an unstable film does).

Plots (matplotlib figures, no pyplot): ``compare_diff.png`` (differences against time) and
``convergence.png`` (residual against iteration for the step the fixed point found hardest).
"""

import dataclasses
import json
import math
import pathlib
import time as _time

import numpy as np

from .diagnostics import model_diagnostics, nucleation_time


class _Recorder:
    """Wraps a model for :func:`filmflow.driver.run` and keeps every accepted step."""

    def __init__(self, model):
        self.model = model
        self.grid, self.topography, self.config = model.grid, model.topography, model.config
        self.steps = []
        self.rejected_wall = 0.0

    def initial_state(self):
        self.initial = self.model.initial_state()
        return self.initial

    def step(self, state, dt, guess=None):
        before = self.model.linear_iterations
        t0 = _time.perf_counter()
        result = self.model.step(state, dt, guess)
        wall = _time.perf_counter() - t0
        finite = all(np.isfinite(a).all() for a in (result.state.h, result.state.q))
        if result.converged and finite:
            self.steps.append({"dt": dt, "result": result, "wall": wall, "linear": self.model.linear_iterations - before})
        else:
            self.rejected_wall += wall
        return result


def pillar_dewetting(cells=64):
    """The comparison's dewetting case: a dry spot past nucleation on a pillar array at the
    paper's contact pressure (a = 50 um, R = 0.4 mm, d_p = 25 um, r_p = 3.5 um, h_p = 1 um,
    theta = 30 deg, h* = 50 nm, a 5 um defect of 60 deg), to t = 0.5 s, on ``cells`` full cells
    over +-80 um with the pillar edge widened to 4 cells. A check of the solvers: below 208
    cells the contact-line zone spans fewer than 2 cells (a ResolutionWarning), so it is not a
    physics claim."""
    from elastic import constants
    from elastic.reference import contact_modulus, hertz_force

    from .config import Config

    a = 50e-6
    radius = a / 0.125
    return Config.from_dict({
        "elastomer": {"radius": radius},
        "load": {"force": hertz_force(a, radius, contact_modulus(constants.YOUNG, constants.POISSON))},
        "substrate": {"period": 25e-6, "rows": 6, "pillar_radius": 3.5e-6, "pillar_height": 1e-6,
                      "edge_width": 4 * 160e-6 / cells},
        "domain": {"half_width": 80e-6, "cells": cells, "symmetry": "quarter"},
        "time": {"end": 0.5, "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 0.05},
        "solver": {"max_iterations": 80},
        "wetting": {"enabled": True, "contact_angle": 30.0, "surface_tension": 0.022, "precursor": 50e-9},
        "defect": {"enabled": True, "radius": 5e-6, "contact_angle": 60.0, "edge_width": 2e-6},
    })


def check_tolerance(name, value):
    """``value`` as a float in (0, 1) (a relative tolerance); ValueError naming ``name`` otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {value!r} is not a number; a tolerance lies in (0, 1)") from None
    if not 0 < v < 1:
        raise ValueError(f"{name} = {value!r} is out of range; a tolerance lies in (0, 1)")
    return v


def _with_tolerance(config, tolerance):
    return dataclasses.replace(config, solver=dataclasses.replace(config.solver, tolerance=float(tolerance)))


def _replay(model, initial, dts, order, stats=None, states=None, log=None, label=""):
    """Step ``model`` from ``initial`` through ``dts`` by the backward differences of ``order``
    (the driver's: the same base states, from this trajectory's own history); stops at the
    first failed step. With ``states`` (one per step), each step starts instead from the given
    trajectory's state and history: the steps are then independent (a local comparison).
    ``log``: called with a line per step (``label``, the step's time, dt, iterations, wall)."""
    from .stepcontrol import StepController

    out, state, failure = [], initial, None
    control = StepController(order=order)
    for k, dt in enumerate(dts):
        t0 = _time.perf_counter()
        base, dt_solve = control.problem(state, dt)
        result = model.step(base, dt_solve, state)
        wall = _time.perf_counter() - t0
        if log is not None:
            log(f"{label}: step {k + 1}/{len(dts)}, t = {state.time + dt:.6g} s, dt = {dt:.3g} s, "
                f"{result.iterations} iterations, {wall:.1f} s" + ("" if result.converged else ": failed"))
        if not result.converged:
            failure = f"t = {state.time:.6g} s, dt = {dt:.3g} s: {result.message}"
            break
        entry = {"dt": dt, "result": result, "wall": wall}
        if stats is not None:
            entry["stats"] = dict(stats())
        out.append(entry)
        control.accept(state)
        state = result.state if states is None else states[k]
    return out, failure


def _differences(grid, force, a, b):
    rel_h = [float(np.max(np.abs(x["result"].state.h - y["result"].state.h) / x["result"].state.h))
             for x, y in zip(a, b)]
    rel_load = [abs(grid.integral(x["result"].state.q) - grid.integral(y["result"].state.q)) / force
                for x, y in zip(a, b)]
    return rel_h, rel_load


def rms_differences(a, b):
    """Per step, ``RMS over cells of (h_a - h_b) / h_a``: the norm both solvers' tolerances
    bound (the fixed point's change, Newton's RMS(R dt / h); the solved cells have equal areas)."""
    return [float(np.sqrt(np.mean(((x["result"].state.h - y["result"].state.h) / x["result"].state.h) ** 2)))
            for x, y in zip(a, b)]


def _agreement(rms, tol_a, tol_b):
    """The accumulated bound after step n, ``n (tol_a + tol_b)`` (each solver leaves up to its
    tolerance per step, and a step's base state carries the earlier steps' errors on), and the
    largest ratio of the RMS difference to it over the steps."""
    bound = [(n + 1) * (tol_a + tol_b) for n in range(len(rms))]
    ratio = max((d / b for d, b in zip(rms, bound)), default=None)
    return bound, ratio


def compare(config, out=None, tolerances=None, reference_tolerance=None, monolithic_options=None, local=True,
            log=None):
    """Run both schemes on ``config`` (see the module docstring); returns the compare.json
    dictionary and, when ``out`` is given, writes it and the two plots there.

    ``reference_tolerance``: the monolithic solver's tolerance (default: the smallest of
    ``solver.tolerance`` and ``tolerances``). ``tolerances``: fixed-point tolerances for the
    sweep. ``monolithic_options``: keyword arguments of :class:`MonolithicFilm`. ``local``: also
    solve each accepted step by Newton from the fixed point's own state (``report["local"]``).
    ``log``: called with a line per phase and per replayed step (None: silent); the fixed
    point's run then draws the driver's progress bar.
    """
    from .coupling import CoupledFilm
    from .driver import RunError, run
    from .monolithic import MonolithicFilm

    tolerances = [check_tolerance("tolerances", t) for t in (tolerances or [])]
    if reference_tolerance is not None:
        reference_tolerance = check_tolerance("reference_tolerance", reference_tolerance)
    ref_tol = reference_tolerance or min([config.solver.fixed_point_tolerance(config.time)] + tolerances)

    # 1. the sequential scheme with its own step control
    seq_model = CoupledFilm.from_config(config)
    recorder = _Recorder(seq_model)
    seq_message = "completed"
    try:
        summary = run(recorder, progress=log is not None)
    except RunError as err:
        seq_message, summary = f"sequential run failed: {err}", err.summary
    rejected = summary.rejected
    # the steps the driver accepted: a step that converged can still be rejected by the step
    # controller (its local error too large), and the replay must follow the accepted chain
    accepted = [r["time"] for r in summary.rows[1:]]
    seq, k = [], 0
    for entry in recorder.steps:
        if k < len(accepted) and entry["result"].state.time == accepted[k]:
            seq.append(entry)
            k += 1
    # the true steps (the recorder saw the backward-Euler problems' dt_eff)
    dts = list(np.diff([summary.rows[0]["time"]] + [s["result"].state.time for s in seq]))
    for entry, dt in zip(seq, dts):
        entry["dt"] = dt

    # 2. the monolithic reference over the same steps
    mono = MonolithicFilm(CoupledFilm.from_config(config), tolerance=ref_tol, **(monolithic_options or {}))
    if log is not None:
        log(f"fixed point: {len(seq)} accepted steps ({seq_message}); Newton to {ref_tol:.3g} over the same steps")
    mono_steps, mono_failure = _replay(mono, mono.initial_state(), dts, config.time.order,
                                       stats=lambda: mono.last_stats, log=log, label="Newton trajectory")
    n = len(mono_steps)
    grid, force = seq_model.grid, seq_model.force
    rel_h, rel_load = _differences(grid, force, seq[:n], mono_steps)
    rms_h = rms_differences(seq[:n], mono_steps)
    tol_seq = float(config.solver.fixed_point_tolerance(config.time))
    bound_h, bound_ratio = _agreement(rms_h, tol_seq, ref_tol)

    def t_nuc(steps):
        # the project's definition (filmflow.diagnostics): the first state with a dry area
        states = [recorder.initial] + [s["result"].state for s in steps]
        return nucleation_time([model_diagnostics(seq_model, st) for st in states])

    mstats = [s.get("stats", {}) for s in mono_steps]
    report = {
        "max_rel_diff_h": max(rel_h) if rel_h else None,
        "max_rel_diff_load": max(rel_load) if rel_load else None,
        "max_rms_rel_diff_h": max(rms_h) if rms_h else None,
        "rms_bound_h": bound_h[-1] if bound_h else None,
        "rms_over_bound_h": bound_ratio,
        "t_nuc_sequential": t_nuc(seq[:n]),
        "t_nuc_monolithic": t_nuc(mono_steps),
        "steps": n,
        "steps_sequential": len(seq),
        "iterations_sequential": int(sum(s["result"].iterations for s in seq[:n])),
        "iterations_monolithic": int(sum(s["result"].iterations for s in mono_steps)),
        "linear_iterations_sequential": int(sum(s["linear"] for s in seq[:n])),
        "linear_iterations_monolithic": int(sum(st.get("krylov", 0) for st in mstats)),
        "preconditioner_iterations_monolithic": int(sum(st.get("precon_iterations", 0) for st in mstats)),
        "wall_sequential": float(sum(s["wall"] for s in seq[:n])),
        "wall_monolithic": float(sum(s["wall"] for s in mono_steps)),
        "wall_sequential_rejected": float(recorder.rejected_wall),
        "rejected_sequential": int(rejected),
        "max_iterations_sequential": max((s["result"].iterations for s in seq[:n]), default=0),
        "max_iterations_monolithic": max((s["result"].iterations for s in mono_steps), default=0),
        "max_load_error_monolithic": max((abs(grid.integral(s["result"].state.q) / force - 1) for s in mono_steps),
                                      default=None),
        "tolerance_sequential": tol_seq,
        "tolerance_monolithic": float(ref_tol),
        "sequential_status": seq_message,
        "monolithic_status": "completed" if mono_failure is None else f"monolithic step failed at {mono_failure}",
        "case": {"rigid": config.elastomer.rigid, "operator": config.elastomer.operator, "cells": config.domain.cells,
                  "symmetry": config.domain.symmetry, "wetting": config.wetting.enabled,
                  "flat": math.isinf(config.substrate.period), "end": config.time.end},
        "per_step": [{"time": s["result"].state.time, "dt": s["dt"], "fixed_point": int(s["result"].iterations),
                       "newton": int(m["result"].iterations), "krylov": int(m.get("stats", {}).get("krylov", 0)),
                       "rel_diff_h": dh, "rel_diff_load": dl, "rms_rel_diff_h": dr, "rms_bound_h": bd,
                       "wall_sequential": s["wall"], "wall_monolithic": m["wall"],
                       "newton_history": [float(x) for x in m["result"].history]}
                  for s, m, dh, dl, dr, bd in zip(seq, mono_steps, rel_h, rel_load, rms_h, bound_h)],
    }

    # 2b. the local comparison: Newton solves each accepted step from the fixed point's own
    # state and history, so the difference is that one step's solver error, not the earlier
    # steps' errors carried on (and amplified where the film is unstable) along the trajectory
    local_steps, local_failure = [], None
    if local:
        local_steps, local_failure = _replay(mono, recorder.initial, dts[:n], config.time.order,
                                             states=[s["result"].state for s in seq[:n]], log=log,
                                             label="Newton from the fixed point's states")
    rms_local = rms_differences(seq[:len(local_steps)], local_steps)
    step_tol = tol_seq + ref_tol
    report["local"] = {
        "steps": len(local_steps),
        "status": "completed" if local_failure is None else f"monolithic step failed at {local_failure}",
        "max_rms_rel_diff_h": max(rms_local) if rms_local else None,
        "max_over_tolerance": max(rms_local) / step_tol if rms_local else None,
        "median_over_tolerance": float(np.median(rms_local)) / step_tol if rms_local else None,
        "rms_rel_diff_h_per_step": rms_local,
        # how far the trajectories' difference outgrew the sum of the steps' own errors
        "growth_over_local_sum": (rms_h[len(rms_local) - 1] / sum(rms_local)
                                  if rms_local and sum(rms_local) > 0 else None),
    } if local else None

    # 3. the fixed-point tolerance sweep against the same reference trajectory
    sweep = []
    for tol in tolerances:
        model = CoupledFilm.from_config(_with_tolerance(config, tol))
        steps, failure = _replay(model, model.initial_state(), dts[:n], config.time.order, log=log,
                                 label=f"fixed point at {tol:.3g}")
        dh, dl = _differences(grid, force, steps, mono_steps)
        dr = rms_differences(steps, mono_steps)
        bound, ratio = _agreement(dr, tol, ref_tol)
        sweep.append({"tolerance": tol, "steps": len(steps), "failure": failure,
                          "max_rel_diff_h": max(dh) if dh else None, "max_rel_diff_load": max(dl) if dl else None,
                          "max_rms_rel_diff_h": max(dr) if dr else None, "rms_bound_h": bound[-1] if bound else None,
                          "rms_over_bound_h": ratio, "rms_rel_diff_h_per_step": dr,
                          "iterations": int(sum(s["result"].iterations for s in steps)),
                          "linear_iterations": int(model.linear_iterations), "wall": float(sum(s["wall"] for s in steps)),
                          # the reference's cost over the same steps (a replay can stop early)
                          "iterations_monolithic": int(sum(s["result"].iterations for s in mono_steps[:len(steps)])),
                          "wall_monolithic": float(sum(s["wall"] for s in mono_steps[:len(steps)]))})
    report["tolerance_sweep"] = sweep

    if out is not None:
        out = pathlib.Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "compare.json").write_text(json.dumps(report, indent=2) + "\n")
        write_plots(out, report, seq[:n], mono_steps)
    return report


def write_plots(out, report, seq, mono):
    """``compare_diff.png`` and ``convergence.png`` in ``out``; returns their paths."""
    from .plots import new_figure, readable_ticks

    out = pathlib.Path(out)
    paths = [out / "compare_diff.png", out / "convergence.png"]
    rows = report["per_step"]
    fig = new_figure(5.5, 3.8)
    ax = fig.add_subplot()
    if rows:
        t = [r["time"] for r in rows]
        tiny = 1e-17  # exact agreement (the rigid sphere) on a log axis
        ax.semilogy(t, [max(r["rel_diff_h"], tiny) for r in rows], "o-", ms=3, label="max |dh| / h")
        ax.semilogy(t, [max(r["rel_diff_load"], tiny) for r in rows], "s-", ms=3, label="|d load| / F")
        if len(t) > 1 and t[0] > 0 and t[-1] / t[0] > 20:
            ax.set_xscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("sequential - monolithic")
    ax.set_title(f"fixed-point tol {report['tolerance_sequential']:.0e}, "
                 f"Newton tol {report['tolerance_monolithic']:.0e}", fontsize=9)
    ax.legend(fontsize=8)
    readable_ticks(ax)
    fig.tight_layout()
    fig.savefig(paths[0], dpi=120)

    fig = new_figure(5.5, 3.8)
    ax = fig.add_subplot()
    if rows:
        k = int(np.argmax([r["fixed_point"] for r in rows]))
        hs, hm = seq[k]["result"].history, mono[k]["result"].history
        # both start from the residual of the old state (iteration 0)
        ax.semilogy(range(len(hs)), hs, "o-", ms=3,
                    label=f"fixed point ({len(hs)} iterations, max(residual, change))")
        ax.semilogy(range(len(hm)), hm, "s-", ms=4,
                    label=f"Newton ({len(hm) - 1} iterations, {rows[k]['krylov']} GMRES)")
        ax.axhline(report["tolerance_sequential"], color="0.5", ls=":", lw=1)
        ax.set_title(f"hardest step: t = {rows[k]['time']:.3g} s, dt = {rows[k]['dt']:.2g} s", fontsize=9)
    ax.set_xlabel("iteration")
    ax.set_ylabel("RMS over cells of R dt / h")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(paths[1], dpi=120)
    return paths
