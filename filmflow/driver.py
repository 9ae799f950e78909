"""The time-stepping driver: loops ``model.step`` from t = 0 to ``time.end`` with an adaptive
step, asks filmflow.diagnostics for a row after every accepted step and hands rows and
snapshots to a writer (filmflow.io.RunWriter, or None to keep nothing on disk).

Step-size control (filmflow.stepcontrol.StepController): the step is set by a local error
estimate (backward Euler against the linear extrapolation of the last two states), relative
to the film thickness and kept below ``time.tolerance``; the same extrapolation is the
predictor each step starts from. A step the solver could not do (no convergence, a failed
linear solve, an exception inside the step, non-finite fields) is retried half as long.
Steps never exceed ``time.dt_max`` nor overshoot ``time.end``. The run gives up, as a
failure, when one step has been retried ``time.max_retries`` times in a row (the step is
then 1/2^max_retries of what the controller asked for) or falls below ``time.dt_min``.

On any failure the last good state is written as a snapshot, every file is kept,
``summary.json`` says what happened, and RunError is raised with a message naming the
time and step size.
"""

import dataclasses
import math
import sys
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .diagnostics import dewetting_summary, edge_time, model_diagnostics
from .stepcontrol import StepController


@dataclass
class RunSummary:
    """How a run went. ``status`` "completed", "failed" or "interrupted"; ``steps`` accepted
    steps; ``rejected`` retried ones; ``iterations`` fixed-point iterations of all attempts;
    ``wall_time`` (s); ``final_state`` the last accepted state; ``rows`` the diagnostics rows
    (the initial state first); ``snapshots`` the files written."""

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

    def to_dict(self):
        """The JSON-able part (no arrays); the dewetting keys (``t_nuc``, ``t_edge``,
        ``anisotropy``) at the top level when wetting is enabled."""
        d = {k: v for k, v in dataclasses.asdict(self).items()
             if k not in ("final_state", "rows", "snapshots", "dewetting")}
        d["final_time"] = float(self.final_state.time) if self.final_state is not None else None
        d["snapshots"] = [str(p) for p in self.snapshots]
        if self.dewetting is not None:
            d.update(self.dewetting)
        return d


class RunError(RuntimeError):
    """A run that stopped early; ``summary`` holds what was done (files are kept)."""

    def __init__(self, message, summary):
        super().__init__(message)
        self.summary = summary


class Progress:
    """A one-line progress bar over simulated time on a log scale (runs span many decades),
    drawn on ``stream`` only when it is a terminal; redrawn at most every ``interval`` s."""

    def __init__(self, t_start, t_end, stream=None, enabled=True, width=30, interval=0.2):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(enabled) and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = max(t_start, t_end * 1e-12)
        self.t_end = t_end
        self.width, self.interval = width, interval
        self._last = -math.inf

    def fraction(self, t):
        if t >= self.t_end:
            return 1.0
        return min(1.0, max(0.0, math.log(max(t, self.t0) / self.t0) / math.log(self.t_end / self.t0)))

    def update(self, t, step, dt, iterations, force=False):
        if not self.enabled:
            return
        now = _time.monotonic()
        if not force and now - self._last < self.interval:
            return
        self._last = now
        n = int(round(self.fraction(t) * self.width))
        bar = "#" * n + "-" * (self.width - n)
        self.stream.write(f"\r[{bar}] t = {t:.3e} / {self.t_end:.3g} s  step {step}  dt {dt:.2e} s  it {iterations}  ")
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def _finite(state):
    return all(np.isfinite(a).all() for a in (state.h, state.p, state.w, state.q)) and math.isfinite(state.apex)


def controller_for(config):
    """The StepController of a configuration's ``[time]`` section."""
    return StepController(tolerance=config.time.tolerance, dt_max=config.time.dt_max)


def run(model, writer=None, progress=False, control=None, stream=None):
    """Advance ``model`` from ``model.initial_state()`` to ``model.config.time.end``.

    ``writer``: an object with ``set_geometry(grid, topography)``, ``write_step(row)``,
    ``write_snapshot(state, index)`` and ``write_summary(dict)`` (a filmflow.io.RunWriter),
    or None. Snapshots: the initial state (index 0), every ``output.every`` accepted steps,
    and the final (or last good) state. ``control``: a StepController (default from the
    config). ``progress``: draw a progress bar on ``stream`` (default stderr) if a terminal.
    Returns a RunSummary; raises RunError (carrying the summary) on failure.
    """
    cfg = model.config
    T = cfg.time
    control = controller_for(cfg) if control is None else control
    t_wall = _time.perf_counter()
    summary = RunSummary("running", "", 0, 0, 0, 0.0)
    written = set()

    def snapshot(state, index):
        if writer is not None and index not in written:
            summary.snapshots.append(writer.write_snapshot(state, index))
            written.add(index)

    def finish(status, message):
        summary.status, summary.message = status, message
        summary.wall_time = _time.perf_counter() - t_wall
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

    bar = Progress(T.dt_initial, T.end, stream=stream, enabled=progress)
    state = model.initial_state()
    if not _finite(state):
        raise RunError(finish("failed", "the initial state has non-finite values").message, summary)
    summary.final_state = state
    if writer is not None:
        writer.set_geometry(model.grid, model.topography)
    outflow = 0.0

    def record(state, result):
        row = model_diagnostics(model, state, result, outflow)
        summary.rows.append(row)
        if writer is not None:
            writer.write_step(row)

    record(state, None)
    snapshot(state, 0)
    dt = T.dt_initial
    retries = 0
    try:
        while T.end - state.time > 1e-12 * T.end:
            remaining = T.end - state.time
            dt_try = min(dt, T.dt_max)
            # step onto the end time rather than leave a sliver of a step after it
            if remaining <= dt_try * 1.001 and remaining <= T.dt_max:
                dt_try = remaining
            where = f"at t = {state.time:.6g} s (step {summary.steps + 1}, dt = {dt_try:.3g} s)"
            guess = control.predict(state, dt_try)
            try:
                result = model.step(state, dt_try, guess)
                ok = result.converged and _finite(result.state)
                reason = result.message or ("non-finite values in the new state" if result.converged
                                            else f"no convergence in {result.iterations} iterations "
                                                 f"(residual {result.residual:.3g})")
                summary.iterations += int(result.iterations)
            except (KeyboardInterrupt, MemoryError):
                raise
            except Exception as err:  # a failure inside the step rejects it; the run goes on
                ok, reason = False, f"{type(err).__name__}: {err}"
            if ok:
                new = result.state
                if not math.isclose(new.time, state.time + dt_try, rel_tol=1e-9, abs_tol=1e-12 * dt_try):
                    msg = f"the step {where} returned time {new.time!r} instead of {state.time + dt_try!r}"
                    raise RunError(finish("failed", msg).message, summary)
                accepted, dt_next = control.judge(state, new, dt_try)
                if not accepted:
                    reason = f"local error {control.last_error:.3g} > time.tolerance = {control.tolerance:g}"
            if not ok or not accepted:
                summary.rejected += 1
                retries += 1
                dt = control.failed(dt_try) if not ok else dt_next
                if retries > T.max_retries or dt < T.dt_min:
                    limit = (f"{retries} retries of one step (time.max_retries = {T.max_retries})"
                             if retries > T.max_retries else f"a step below time.dt_min = {T.dt_min:g} s")
                    msg = f"the run gave up {where} after {limit}; last failure: {reason}"
                    raise RunError(finish("failed", msg).message, summary)
                continue
            retries = 0
            control.accept(state)
            state = new
            summary.steps += 1
            summary.final_state = state
            outflow += float(result.outflow)
            record(state, result)
            if summary.steps % cfg.output.every == 0:
                snapshot(state, summary.steps)
            bar.update(state.time, summary.steps, dt_try, result.iterations)
            dt = dt_next
            if T.stop_at_edge and cfg.wetting.enabled and edge_time(summary.rows[-1:]) is not None:
                return finish("completed", f"the dry spot reached the contact edge at t = {state.time:.6g} s "
                                           f"after {summary.steps} steps ({summary.rejected} rejected)")
    except KeyboardInterrupt:
        finish("interrupted", f"interrupted at t = {state.time:.6g} s after {summary.steps} steps")
        raise
    return finish("completed", f"reached t = {state.time:.6g} s in {summary.steps} steps "
                               f"({summary.rejected} rejected)")
