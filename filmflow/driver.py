"""The time-stepping driver: loops ``model.step`` from t = 0 to ``time.end`` with an adaptive
step, asks filmflow.diagnostics for a row after every accepted step and hands rows and
snapshots to a writer (filmflow.io.RunWriter, or None to keep nothing on disk).

Time integration and step-size control (filmflow.stepcontrol.StepController): BDF2 (or
backward Euler, ``time.order``), each step handed to ``model.step`` as a backward-Euler
problem from a base state; the step is set by a local error estimate (Milne's device against
the extrapolation through the last states), relative to the film thickness and kept below
``time.tolerance``; the same extrapolation is the predictor each step starts from. A step
the solver could not do (no convergence, a failed linear solve, an exception inside the
step, non-finite fields) is retried half as long.
Steps never exceed ``time.dt_max`` nor overshoot ``time.end``. The run gives up, as a
failure, when one step has been retried ``time.max_retries`` times in a row (the step is
then 1/2^max_retries of what the controller asked for) or falls below ``time.dt_min``, and
when failures spread over several steps hold the step below that same 1/2^max_retries of the
step the error control last chose itself (``StepController.requested``; ``time.dt_initial``
before it has chosen one): the solver cannot do the steps accuracy asks for, and going on
would creep at a small fraction of them (as reported, a hand-written paper-scale case at
solver.tolerance = 1e-6 took 32 steps in 16 minutes to t = 1.3e-6 s, dt 5e-7 -> 2e-9 s); the
message names the keys to change. A stalled fixed point within STALL_ACCEPT of its tolerance
is not a failure (filmflow.fixedpoint): the error control judges it like a converged step.

On any failure the last good state is written as a snapshot, every file is kept,
``summary.json`` says what happened, and RunError is raised with a message naming the
time and step size.
"""

import dataclasses
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ._version import version
from .diagnostics import dewetting_summary, edge_time, model_diagnostics
from .io import deferred_signals, kept_interrupts
from .stepcontrol import StepController


@dataclass
class RunSummary:
    """How a run went. ``status`` "completed", "failed" or "interrupted"; ``steps`` accepted
    steps; ``rejected`` retried ones; ``iterations`` fixed-point iterations of all attempts;
    ``wall_time`` (s) of this call; ``wall_time_total`` (s) of the run's every leg (resumes
    added up); ``final_state`` the last accepted state; ``rows`` the diagnostics rows (the
    initial state first); ``snapshots`` the steps whose fields were written; ``rejections``
    one dict per rejected attempt (``time`` it started from and ``dt`` in s, its fixed-point
    ``iterations``, the ``reason``); ``resumed_after`` the accepted steps of the checkpoint
    the run was resumed from, if any."""

    status: str
    message: str
    steps: int
    rejected: int
    iterations: int
    wall_time: float
    final_state: object = None
    rows: list = field(default_factory=list)
    snapshots: list = field(default_factory=list)
    dewetting: dict = None
    resumed_after: int = None
    wall_time_total: float = 0.0
    rejections: list = field(default_factory=list)

    def to_dict(self):
        """The JSON-able part (no arrays); the dewetting keys (``t_nuc``, ``t_edge``,
        ``anisotropy``) at the top level when wetting is enabled."""
        d = {k: v for k, v in dataclasses.asdict(self).items()
             if k not in ("final_state", "rows", "snapshots", "dewetting")}
        d["final_time"] = float(self.final_state.time) if self.final_state is not None else None
        d["snapshots"] = [int(k) for k in self.snapshots]
        if self.dewetting is not None:
            d.update(self.dewetting)
        return d


class RunError(RuntimeError):
    """A run that stopped early; ``summary`` holds what was done (files are kept)."""

    def __init__(self, message, summary):
        super().__init__(message)
        self.summary = summary


class Progress:
    """Progress bar over simulated time (linear: t / time.end), with the elapsed wall time and
    the accepted steps, from ``tqdm.auto`` (a widget in a notebook, a text line elsewhere, on
    ``stream``, default stderr); nothing at all when not ``enabled``."""

    def __init__(self, t_start, t_end, stream=None, enabled=True, interval=0.5):
        self.enabled = bool(enabled)
        self.t_end = t_end
        self._bar = None
        if self.enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=t_end, initial=t_start, file=stream, mininterval=interval, unit="s",
                             bar_format="{l_bar}{bar}| t = {n:.4g} / {total:.4g} s [{elapsed}{postfix}]")

    def update(self, t, step, dt, iterations, force=False):
        if self._bar is None:
            return
        self._bar.n = min(t, self.t_end)
        if not force:  # the closing redraw keeps the last step's numbers
            self._bar.set_postfix_str(f"step {step}, dt {dt:.2e} s, {iterations} it", refresh=False)
        if force:
            self._bar.refresh()
        else:
            self._bar.update(0)  # redraws at most every mininterval

    def note(self, message):
        """A line above the bar (a rejected step and why)."""
        if self._bar is not None:
            self._bar.write(message, file=self._bar.fp)

    def close(self):
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _finite(state):
    return all(np.isfinite(a).all() for a in (state.h, state.p, state.w, state.q)) and math.isfinite(state.apex)


def _held_down(model, where, dt, chosen, floor, reason):
    """The message of a run whose failed steps keep the step below ``floor`` times the
    ``chosen`` step of the error control, naming the keys to change."""
    cfg = model.config
    tol = getattr(model, "tolerance", None)
    if cfg.solver.tolerance == 0:
        now = "now 0: a tenth of time.tolerance" + ("" if tol is None else f", {tol:.3g}")
    else:
        now = f"now {cfg.solver.tolerance:.3g}; 0 follows time.tolerance"
    return (f"the run gave up {where}: failed steps hold the step at {dt:.3g} s, below {floor:.3g} x the "
            f"{chosen:.3g} s the time error control last chose (time.max_retries = {cfg.time.max_retries} "
            f"halvings): the solver fails at the step sizes accuracy asks for (last failure: {reason}). "
            f"Raise solver.tolerance ({now}) or solver.max_iterations (now {cfg.solver.max_iterations}); "
            f"start with a time.dt_initial (now {cfg.time.dt_initial:g} s) nearer the steps the run takes; "
            f"or raise time.max_retries to let the step fall further")


def spinodal_step(control, state, dt, growth, limit):
    """The step ``dt`` (s) from ``state`` shortened until ``sigma dt_eff <= limit``, with
    ``sigma`` the larger growth rate (1/s) of the film's fastest spinodal mode
    (``growth(state)``, CoupledFilm.fastest_growth) at the step's start and at its predictor,
    and dt_eff the step's backward-Euler length (control.problem).

    Where a film passes its spinodal (a dry spot nucleating), a mode growing as exp(sigma t)
    enters the step problem ``(h - h_base)/dt_eff = f(h)`` as ``(1 - sigma dt_eff) dh``: the
    fixed point, whose increment keeps the local stiffness positive (increments.C_FLOOR),
    contracts on it by about ``sigma dt_eff`` per iteration and stalls from ``sigma dt_eff ~ 1``
    (at ``sigma dt_eff = 1`` the backward-Euler problem is singular). A collapsing film grows
    more unstable within the step, which the predictor (its extrapolation) sees and the start
    does not. The step is shortened before it is tried, not after it has stalled."""
    sigma = growth(state)
    for _ in range(8):
        if sigma * control.problem(state, dt)[1] > limit:
            dt = control.step_for(state, limit / sigma)
        guess = control.predict(state, dt)
        at_guess = growth(guess) if guess is not None else 0.0
        if at_guess * control.problem(state, dt)[1] <= limit * (1 + 1e-9):
            return dt
        sigma = max(sigma, at_guess)
    return dt


def controller_for(config):
    """The StepController of a configuration's ``[time]`` section."""
    return StepController(tolerance=config.time.tolerance, dt_max=config.time.dt_max, order=config.time.order)


def run(model, writer=None, progress=False, control=None, stream=None, checkpoint=None, checkpoint_every=None):
    """Advance ``model`` from ``model.initial_state()`` to ``model.config.time.end``.

    ``writer``: an object with ``set_geometry(grid, topography)``, ``write_step(row)``,
    ``write_snapshot(state, index)`` and ``write_summary(dict)`` (a filmflow.io.RunWriter),
    or None. Snapshots: the initial state (index 0), every ``output.every`` accepted steps,
    and the final (or last good) state. ``control``: a StepController (default from the
    config). ``progress``: draw a progress bar (Progress) on ``stream`` (default stderr).
    Checkpoints (filmflow.checkpoint, through ``writer.write_checkpoint``): every
    ``checkpoint_every`` accepted steps (default ``output.every``) and on KeyboardInterrupt
    (SIGINT, and SIGTERM in the command line). ``checkpoint``: a loaded checkpoint to continue
    from instead of the initial state (the writer then already holds its rows).
    Returns a RunSummary; raises RunError (carrying the summary) on failure.
    """
    cfg = getattr(model, "config", None)
    if cfg is None:
        raise ValueError(f"driver.run needs a model with its configuration (model.config, for the end time, "
                         f"the steps and the output): build it with {type(model).__name__}.from_config(config)")
    T = cfg.time
    control = controller_for(cfg) if control is None else control
    t_wall = _time.perf_counter()
    summary = RunSummary("running", "", 0, 0, 0, 0.0)
    written = set()
    every = cfg.output.every if checkpoint_every is None else checkpoint_every
    if not (isinstance(every, int) and every >= 1):
        raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")

    def save_checkpoint():
        if writer is None or not hasattr(writer, "write_checkpoint"):
            return
        writer.write_checkpoint({
            "state": summary.final_state, "controller": control.state_dict(),
            "driver": {"dt": dt, "retries": retries}, "steps": summary.steps, "rejected": summary.rejected,
            "iterations": summary.iterations, "outflow": outflow, "rows": summary.rows,
            "snapshots": summary.snapshots, "config": cfg, "version": version(),
            "rejections": summary.rejections, "wall_time": wall_before + _time.perf_counter() - t_wall})

    def snapshot(state, index):
        if writer is not None and index not in written:
            summary.snapshots.append(writer.write_snapshot(state, index))
            written.add(index)

    def finish(status, message):
        summary.status, summary.message = status, message
        summary.wall_time = _time.perf_counter() - t_wall
        summary.wall_time_total = wall_before + summary.wall_time
        if cfg.wetting.enabled:
            summary.dewetting = dewetting_summary(summary.rows, cfg.substrate.pillar_height)
        if summary.final_state is not None:
            bar.update(summary.final_state.time, summary.steps, 0.0, 0, force=True)
        bar.close()
        if writer is not None:
            if summary.final_state is not None:
                snapshot(summary.final_state, summary.steps)
            writer.write_summary(summary.to_dict())
        return summary

    bar = Progress(0.0, T.end, stream=stream, enabled=progress)
    if checkpoint is not None:
        state = checkpoint["state"]
        summary.steps, summary.rejected = checkpoint["steps"], checkpoint["rejected"]
        summary.iterations, outflow = checkpoint["iterations"], checkpoint["outflow"]
        summary.rows, summary.snapshots = list(checkpoint["rows"]), list(checkpoint["snapshots"])
        summary.resumed_after = summary.steps
        summary.rejections = list(checkpoint.get("rejections", []))
        wall_before = float(checkpoint.get("wall_time", 0.0))
        written.update(summary.snapshots)
        control.load_state_dict(checkpoint["controller"])
    else:
        state = model.initial_state()
        outflow = 0.0
        wall_before = 0.0
    if not _finite(state):
        raise RunError(finish("failed", "the initial state has non-finite values").message, summary)
    summary.final_state = state
    if writer is not None:
        writer.set_geometry(model.grid, model.topography)

    def record(state, result):
        # a model with diagnostics of its own (the axisymmetric one) gives its row itself
        own = getattr(model, "diagnostics", None)
        row = own(state, result, outflow) if own else model_diagnostics(model, state, result, outflow)
        summary.rows.append(row)
        if writer is not None:
            writer.write_step(row)

    if checkpoint is None:
        record(state, None)
        snapshot(state, 0)
        dt, retries = T.dt_initial, 0
    else:
        dt, retries = checkpoint["driver"]["dt"], checkpoint["driver"]["retries"]
    def reject(at, dt_try, iterations, reason):
        """Record a rejected attempt from the current state (counters, summary, progress)."""
        summary.rejected += 1
        summary.rejections.append({"time": float(state.time), "dt": float(dt_try), "iterations": iterations,
                                   "reason": reason})
        bar.note(f"step {summary.steps + 1} rejected {at} (dt = {dt_try:.3g} s, {iterations} iterations): {reason}")

    # the step a nucleating dry spot allows (spinodal_step)
    growth = getattr(model, "fastest_growth", None) if T.spinodal_limit > 0 else None
    with kept_interrupts() as interrupts:
        try:
            while T.end - state.time > 1e-12 * T.end:
                remaining = T.end - state.time
                dt_try = min(dt, T.dt_max)
                # step onto the end time rather than leave a sliver of a step after it
                if remaining <= dt_try * 1.001 and remaining <= T.dt_max:
                    dt_try = remaining
                if growth is not None:
                    dt_try = spinodal_step(control, state, dt_try, growth, T.spinodal_limit)
                base, dt_solve = control.problem(state, dt_try)
                at = f"at t = {state.time:.6g} s"
                where = f"{at} (step {summary.steps + 1}, dt = {dt_try:.3g} s)"
                guess = control.predict(state, dt_try)
                try:
                    result = model.step(base, dt_solve, guess)
                    if guess is not None and retries == 0 and not result.converged and result.stalled:
                        # the extrapolated guess can start the fixed point where it does not
                        # contract (the paper-scale case just after nucleation stalls from it and
                        # converges in 7 iterations from the last state, docs/numerics.md 5.1):
                        # the first attempt of a step that stalls from it is retried from the last
                        # state before the step is shortened
                        predicted = result
                        result = model.step(base, dt_solve, state)
                        with deferred_signals():
                            summary.iterations += int(predicted.iterations)
                            reject(at, dt_try, int(predicted.iterations),
                                   f"{predicted.message} (from the predictor; retried from the last state)")
                    ok = result.converged and _finite(result.state)
                    reason = result.message or ("non-finite values in the new state" if result.converged
                                                else f"no convergence in {result.iterations} iterations "
                                                     f"(residual {result.residual:.3g})")
                    attempt_iterations = int(result.iterations)
                except (KeyboardInterrupt, MemoryError):
                    raise
                except Exception as err:  # a failure inside the step rejects it; the run goes on
                    ok, reason, attempt_iterations = False, f"{type(err).__name__}: {err}", 0
                # a Ctrl-C or SIGTERM that a bare ``except:`` inside FiPy swallowed during the step
                interrupts.check()
                # the bookkeeping of an attempt as one block for a signal: a Ctrl-C or SIGTERM half-way
                # would leave the state, the counters, the controller, the rows and the files out of
                # step, and so the checkpoint written then
                with deferred_signals():
                    summary.iterations += attempt_iterations
                    if ok:
                        new = result.state
                        if not math.isclose(new.time, state.time + dt_try, rel_tol=1e-9, abs_tol=1e-12 * dt_try):
                            msg = f"the step {where} returned time {new.time!r} instead of {state.time + dt_try!r}"
                            raise RunError(finish("failed", msg).message, summary)
                        accepted, dt_next = control.judge(state, new, dt_try)
                        if not accepted:
                            reason = f"local error {control.last_error:.3g} > time.tolerance = {control.tolerance:g}"
                    if not ok or not accepted:
                        reject(at, dt_try, attempt_iterations, reason)
                        retries += 1
                        dt = control.failed(dt_try) if not ok else dt_next
                        if retries > T.max_retries or dt < T.dt_min:
                            limit = (f"{retries} retries of one step (time.max_retries = {T.max_retries})"
                                     if retries > T.max_retries else f"a step below time.dt_min = {T.dt_min:g} s")
                            msg = f"the run gave up {where} after {limit}; last failure: {reason}"
                            raise RunError(finish("failed", msg).message, summary)
                        chosen = getattr(control, "requested", None) or T.dt_initial
                        floor = control.shrink ** T.max_retries
                        if dt < floor * chosen:
                            raise RunError(finish("failed", _held_down(model, where, dt, chosen, floor,
                                                                       reason)).message, summary)
                        continue
                    retries = 0
                    control.accept(state)
                    previous, state = state, new
                    summary.steps += 1
                    summary.final_state = state
                    # the solver's outflow is that of (h - h_base)/dt_eff; the base's own
                    # departure from the old state is the multistep formula's share
                    share = 0.0 if base is previous else model.grid.integral(base.h - previous.h)
                    result = dataclasses.replace(result, dt=dt_try, outflow=float(result.outflow) - share)
                    outflow += result.outflow
                    record(state, result)
                    if summary.steps % cfg.output.every == 0:
                        snapshot(state, summary.steps)
                    bar.update(state.time, summary.steps, dt_try, result.iterations)
                    dt = dt_next
                    if summary.steps % every == 0:
                        save_checkpoint()
                    if T.stop_at_edge and cfg.wetting.enabled and edge_time(summary.rows[-1:]) is not None:
                        return finish("completed", f"the dry spot reached the contact edge at t = {state.time:.6g} s "
                                                   f"after {summary.steps} steps ({summary.rejected} rejected)")
        except KeyboardInterrupt:
            save_checkpoint()
            finish("interrupted", f"interrupted at t = {state.time:.6g} s after {summary.steps} steps")
            raise
    return finish("completed", f"reached t = {state.time:.6g} s in {summary.steps} steps "
                               f"({summary.rejected} rejected)")
