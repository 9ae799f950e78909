"""The driver against a test double with an analytic answer: adaptive steps, rejections,
failures that keep the files, snapshots and the progress bar."""

import dataclasses
import io
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from filmflow.config import Config
from filmflow.driver import Progress, RunError, run, spinodal_step
from filmflow.io import RunWriter, open_run, read_diagnostics, snapshots
from filmflow.state import FilmState, StepResult
from filmflow.stepcontrol import StepController


class ExponentialDecayDouble:
    """Test double of ``filmflow.coupling`` models (not physics): a uniform film drains as
    dh/dt = -h / tau, stepped by implicit Euler, h_{n+1} = h_n / (1 + dt/tau); the lost volume
    is reported as boundary outflow. Iterations grow with dt/tau; steps longer than
    ``dt_converge`` do not converge; ``nan_after`` / ``raise_after`` (s) inject failures."""

    def __init__(self, config, tau=0.1, n=8, dt_converge=math.inf, nan_after=math.inf, raise_after=math.inf,
                 stall_after=math.inf):
        self.config = config
        self.tau, self.dt_converge = tau, dt_converge
        self.nan_after, self.raise_after, self.stall_after = nan_after, raise_after, stall_after
        dx = 2 * config.domain.half_width / n
        x = -config.domain.half_width + (np.arange(n) + 0.5) * dx
        X, Y = np.meshgrid(x, x, indexing="ij")
        self.grid = SimpleNamespace(x=x, y=x.copy(), X=X, Y=Y, dx=dx, dy=dx, cell_area=dx * dx, weight=1.0,
                                    symmetry="none", shape=(n, n), integral=lambda a: float(np.sum(a)) * dx * dx)
        self.topography = np.zeros((n, n))
        self.calls = []

    def initial_state(self):
        h = np.full(self.grid.shape, self.config.time.initial_gap)
        return FilmState(0.0, h, np.zeros_like(h), np.zeros_like(h), np.zeros_like(h), apex=1e-6)

    def step(self, state, dt, guess=None):
        self.calls.append((state.time, dt))
        if state.time >= self.raise_after:
            raise FloatingPointError("solver blew up")
        h = state.h / (1 + dt / self.tau)
        if state.time >= self.nan_after:
            h = h * np.nan
        new = FilmState(state.time + dt, h, state.p, state.w, state.q, state.apex)
        converged = dt <= self.dt_converge and state.time < self.stall_after
        outflow = self.grid.cell_area * float(np.sum(state.h - h))
        return StepResult(new, dt, converged, iterations=2 + int(20 * min(dt / self.tau, 1)), residual=1e-9,
                          outflow=outflow)


def config(**time):
    t = dict(end=1.0, dt_initial=1e-4, dt_min=1e-6, dt_max=0.05, initial_gap=1e-6)
    t.update(time)
    return Config.from_dict({"time": t, "output": {"every": 7}})


@pytest.mark.parametrize("order", [1, 2])
def test_reaches_end_time_exactly_with_growing_bounded_steps(tmp_path, order):
    model = ExponentialDecayDouble(config(order=order))
    with RunWriter(tmp_path, model.config) as w:
        s = run(model, w)
    assert s.status == "completed" and s.final_state.time == pytest.approx(1.0, rel=1e-12)
    dts = np.diff([r["time"] for r in s.rows])
    assert dts.max() <= 0.05 * (1 + 1e-12) and dts[0] == 1e-4 and dts[5] > dts[0]
    if order == 1:
        # implicit Euler product of the accepted steps
        expected = 1e-6 * np.prod(1 / (1 + dts / model.tau))
        assert s.final_state.h.mean() == pytest.approx(expected, rel=1e-12)
    assert s.steps == len(model.calls) and s.rejected == 0 and len(s.rows) == s.steps + 1
    d = read_diagnostics(tmp_path)
    assert len(d["time"]) == s.steps + 1 and d["time"][0] == 0
    # liquid is conserved: volume + cumulative outflow = initial volume
    total = d["volume"] + d["outflow_total"]
    np.testing.assert_allclose(total, total[0], rtol=1e-12)
    ds = open_run(tmp_path)
    steps = np.flatnonzero(ds["snapshot"].values).tolist()
    assert steps == sorted(set(list(range(0, s.steps + 1, 7)) + [s.steps]))
    assert float(snapshots(ds)["time"][-1]) == pytest.approx(1.0)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "completed"


def test_non_converged_steps_are_retried_shorter():
    # a loose time tolerance asks for steps the solver cannot do
    model = ExponentialDecayDouble(config(), dt_converge=0.01)
    s = run(model, control=StepController(tolerance=0.5, dt_max=0.05, order=1))
    assert s.status == "completed" and s.rejected > 0
    accepted = np.diff([r["time"] for r in s.rows])
    assert accepted.max() <= 0.01 * (1 + 1e-12)
    assert s.iterations >= sum(r["fixed_point_iterations"] for r in s.rows)
    # every rejected attempt is kept with where it started, how long it was and why it failed
    assert len(s.rejections) == s.rejected
    assert all(r["dt"] > 0.01 and r["reason"] for r in s.rejections)
    times = [r["time"] for r in s.rows]
    assert all(any(r["time"] == t for t in times) for r in s.rejections)


class ShrinkingPrecisionDouble(ExponentialDecayDouble):
    """Converges only on steps up to ``limit``, and every failed attempt lowers the limit by
    ``loss``: a fixed point stalled at its attainable precision, which the shorter step does
    not reach either (as reported of a paper-scale case at solver.tolerance = 1e-6: the step
    fell from 5e-7 to 2e-9 s and stayed there)."""

    limit, loss = 1e-2, 0.7

    def step(self, state, dt, guess=None):
        result = super().step(state, dt, guess)
        if dt > self.limit:
            self.limit *= self.loss
            result.converged, result.stalled, result.message = False, True, "the fixed point stalls"
        return result


def test_failures_holding_the_step_far_below_the_error_controls_choice_stop_the_run(tmp_path):
    # the error control asks for 0.0192 s; the failures, a few steps apart (each step retried
    # fewer than time.max_retries times), push the step down. Without the floor the run crept
    # on to time.dt_min (133 attempts); with it, it stops once the step is below 1/2^8 of the
    # error control's choice (38 attempts) and says which keys to change
    c = config(dt_min=1e-12)
    model = ShrinkingPrecisionDouble(c)
    with RunWriter(tmp_path, c) as w, pytest.raises(RunError) as err:
        run(model, w, control=StepController(tolerance=0.9, dt_max=0.05))
    message = str(err.value)
    for word in ("at t = 0.0", "dt = ", "0.0192 s the time error control last chose", "time.max_retries = 8",
                 "the fixed point stalls", "solver.tolerance", "time.dt_initial"):
        assert word in message
    assert "time.dt_min" not in message and len(model.calls) <= 40
    assert err.value.summary.rejected >= 9 and err.value.summary.steps > 3
    assert json.loads((tmp_path / "summary.json").read_text())["message"] == message
    # time.max_retries sets the floor: 30 halvings let the step fall further
    deep = ShrinkingPrecisionDouble(config(dt_min=1e-12, max_retries=30))
    with pytest.raises(RunError, match="time.max_retries = 30 halvings"):
        run(deep, control=StepController(tolerance=0.9, dt_max=0.05))
    assert len(deep.calls) > 2 * len(model.calls)


def test_the_error_controls_own_choice_is_kept_while_failures_hold_the_step_down():
    # StepController.requested: after a failure the steps grow back under the ceiling, and the
    # choice they make then (twice the step) is not accuracy's; it is kept until accuracy limits
    # the step again (no growth asked for), and it survives a checkpoint
    shape = (2, 2)

    def film(t, h):
        return FilmState(t, np.full(shape, h), *(np.zeros(shape),) * 3, apex=0.0)

    c = StepController(tolerance=1e-3, order=1)
    c.judge(film(0.0, 1.0), film(1e-3, 1.0), 1e-3)
    c.accept(film(0.0, 1.0))
    assert c.requested == pytest.approx(1.5e-3) and not c.held
    c.failed(1.5e-3)
    assert c.held and c.requested == pytest.approx(1.5e-3)
    # an exact step (error 0) asks for twice the step: held down, the request stays
    c.judge(film(1e-3, 1.0), film(1.6e-3, 1.0), 0.6e-3)
    assert c.held and c.requested == pytest.approx(1.5e-3)
    restored = StepController(tolerance=1e-3, order=1)
    restored.load_state_dict(c.state_dict())
    assert restored.held and restored.requested == c.requested
    # a step whose error is at the tolerance: accuracy limits it, the request follows
    state = film(1e-3, 1.0)
    c.judge(state, film(1.6e-3, 1.0 - 5e-3), 0.6e-3)
    assert c.last_error > c.tolerance and not c.held and c.requested < 0.6e-3


def test_local_error_estimate_matches_backward_euler_error():
    # h = exp(-t/tau): the true local error of one backward-Euler step from the exact h_n is
    # h_n [1/(1 + dt/tau) - exp(-dt/tau)]; Milne's estimate from two exact states must match it
    # to leading order (the next term is O(dt/tau) relative)
    tau, h0 = 0.1, 1e-6
    shape = (2, 2)

    def exact(t):
        return FilmState(t, np.full(shape, h0 * math.exp(-t / tau)), *(np.zeros(shape),) * 3, apex=0.0)

    for dt in (1e-3, 3e-3):
        c = StepController(tolerance=1e-3)
        c.accept(exact(0.0))
        state = exact(dt)
        new = FilmState(2 * dt, state.h / (1 + dt / tau), *(np.zeros(shape),) * 3, apex=0.0)
        true = abs(new.h[0, 0] - exact(2 * dt).h[0, 0]) / new.h[0, 0]
        assert c.error(state, new) == pytest.approx(true, rel=5 * dt / tau)


def adaptive_decay(tolerances, order):
    """(global relative errors, accepted steps) of the double's decay to t = 0.5 s = 5 tau."""
    errors, steps = [], []
    for tol in tolerances:
        model = ExponentialDecayDouble(config(end=0.5, dt_max=1.0))
        s = run(model, control=StepController(tolerance=tol, order=order))
        errors.append(abs(s.final_state.h.mean() / (1e-6 * math.exp(-0.5 / model.tau)) - 1))
        steps.append(s.steps)
    return errors, steps


def test_tighter_time_tolerance_gives_smaller_global_error_and_more_steps_backward_euler():
    errors, steps = adaptive_decay((1e-3, 1e-5), order=1)
    # backward Euler with the local error held at tol: steps ~ 1/sqrt(tol); on a decaying
    # solution the local errors add up, so the global error is about (steps x tol): the
    # estimate is of leading order and is taken from the numerical history (measured 1.17 tol
    # per step at tol = 1e-3, 1.2 at 1e-5), hence the factor 1.5
    assert steps[1] > 5 * steps[0] and errors[1] < errors[0] / 5
    for tol, error, n in zip((1e-3, 1e-5), errors, steps):
        assert 0.3 * n * tol <= error <= 1.5 * n * tol


@pytest.mark.parametrize("order", [1, 2])
def test_local_error_estimate_is_exact_on_a_polynomial_of_the_next_degree(order):
    # y' = f(t) for y = t^(k+1): y^(k+1) is constant and f does not depend on y, so both the
    # scheme's local error and the predictor's are exactly their interpolation-error terms and
    # Milne's estimate must equal the true local error to round-off (unequal steps on purpose)
    shape = (3, 2)
    k = order

    def exact(t):
        return FilmState(t, np.full(shape, t ** (k + 1)), *(np.zeros(shape),) * 3, apex=0.0)

    c = StepController(tolerance=1e-3, order=order)
    times = [1.0, 1.1, 1.25][-k - 1:]
    for t in times[:-1]:
        c.accept(exact(t))
    state, dt = exact(times[-1]), 0.2
    assert c.step_order() == k
    base, dt_eff = c.problem(state, dt)
    t_new = state.time + dt
    assert base.time + dt_eff == pytest.approx(t_new, rel=1e-14)
    new_h = base.h + dt_eff * (k + 1) * t_new**k  # the backward-difference step, exactly
    new = FilmState(t_new, new_h, *(np.zeros(shape),) * 3, apex=0.0)
    true = abs(new_h[0, 0] - t_new ** (k + 1)) / new_h[0, 0]
    assert true > 1e-4  # a real error to estimate
    assert c.error(state, new) == pytest.approx(true, rel=1e-9)


@pytest.mark.parametrize("order", [1, 2])
def test_global_error_at_fixed_steps_converges_at_the_schemes_order(order):
    # dh/dt = -h/tau to t = 10 tau at three fixed steps: the error falls 2^order per halving
    # (the first two steps are backward Euler even for BDF2: their O(dt^2) local error
    # keeps the global error second order)
    errors = []
    for dt in (0.01, 0.005, 0.0025):
        model = ExponentialDecayDouble(config(end=1.0, dt_initial=dt, dt_max=dt))
        s = run(model, control=StepController(tolerance=0.99, dt_max=dt, order=order))
        assert s.rejected == 0 and np.allclose(np.diff([r["time"] for r in s.rows]), dt)
        errors.append(abs(s.final_state.h.mean() / (1e-6 * math.exp(-1.0 / model.tau)) - 1))
    # measured 2.19 (order 1) and 4.19 (order 2) for the finer pair
    assert errors[1] / errors[2] == pytest.approx(2**order, rel=0.15)


def test_bdf2_steps_grow_as_the_cube_root_of_the_tolerance():
    errors, steps = adaptive_decay((1e-3, 1e-6), order=2)
    # local error ~ dt^3: 1000x tighter asks for 10x more steps (backward Euler: 32x); measured
    # 41 and 323 (the start-up steps weigh more in the short run), so the bounds 6-12
    assert 6 < steps[1] / steps[0] < 12
    for tol, error, n in zip((1e-3, 1e-6), errors, steps):
        assert 0.3 * n * tol <= error <= 1.5 * n * tol  # measured 0.94 and 1.28 n tol


@pytest.mark.parametrize("kind, words", [
    ("stall", ["time.max_retries = 8", "at t = 0.3", "no convergence"]),
    ("nan", ["time.max_retries = 8", "non-finite"]),
    ("raise", ["FloatingPointError: solver blew up", "at t = 0.3", "retries"]),
])
def test_failures_keep_files_and_say_what_happened_when(tmp_path, kind, words):
    c = config(dt_max=0.1, dt_initial=0.1)
    model = ExponentialDecayDouble(c, **{f"{kind}_after": 0.25})
    with RunWriter(tmp_path, c) as w, pytest.raises(RunError) as err:
        run(model, w, control=StepController(tolerance=0.9, dt_max=0.1))
    for word in words:
        assert word in str(err.value)
    summary = err.value.summary
    assert summary.status == "failed" and summary.steps == 3
    ds = open_run(tmp_path)
    assert np.flatnonzero(ds["snapshot"].values)[-1] == 3
    last = snapshots(ds).isel(time=-1)
    assert float(last["time"]) == pytest.approx(0.3)
    assert np.isfinite(last["h"].values).all()
    assert len(read_diagnostics(tmp_path)["time"]) == 4
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["status"] == "failed" and on_disk["message"] == str(err.value)


def test_progress_bar_is_linear_in_time_with_steps_and_elapsed_time_and_silent_when_off():
    shown, quiet = io.StringIO(), io.StringIO()
    run(ExponentialDecayDouble(config(end=0.01)), progress=True, stream=shown)
    run(ExponentialDecayDouble(config(end=0.01)), progress=False, stream=quiet)
    text = shown.getvalue()
    assert "100%" in text and "t = 0.01 / 0.01 s" in text and "00:0" in text  # elapsed mm:ss
    steps = int(text.rsplit("step ", 1)[1].split(",")[0])
    assert steps > 1 and quiet.getvalue() == ""
    bar = Progress(0.0, 2.0, stream=io.StringIO())
    bar.update(0.5, 3, 0.1, 7)
    assert bar._bar.format_dict["n"] / bar._bar.format_dict["total"] == 0.25  # linear, not log
    bar.close()


def test_step_control_is_validated():
    with pytest.raises(ValueError, match="shrink"):
        StepController(shrink=1.5)
    with pytest.raises(ValueError, match="time.tolerance"):
        StepController(tolerance=0.0)


def test_stop_at_edge_ends_the_run_when_the_dry_spot_reaches_the_contact_edge(tmp_path):
    class DrainingContact(ExponentialDecayDouble):
        """The decaying uniform film under a pressure bump of radius ~ L/2: it falls below the
        spinodal thickness (1.5 h*) everywhere at once, so the spot reaches the contact edge."""

        def initial_state(self):
            s = super().initial_state()
            r = np.hypot(self.grid.X, self.grid.Y)
            s.p[:] = np.maximum(0.0, 1 - (r / (0.5 * self.config.domain.half_width)) ** 2) * 1e5
            s.q[:] = s.p  # the contact radius is read from the traction q (no Pi on the double)
            return s

    cfg = config().updated({"time": {"stop_at_edge": True}, "wetting": {"enabled": True, "precursor": 0.2e-6},
                            "domain": {"symmetry": "none"}})
    with RunWriter(tmp_path / "run", cfg) as writer:
        summary = run(DrainingContact(cfg), writer)
    # h = 1 um / (1 + dt/tau)^n drops below 0.3 um at t ~ tau ln(10/3) = 0.12 s
    assert summary.status == "completed" and "contact edge" in summary.message
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["t_nuc"] == saved["t_edge"] == pytest.approx(summary.final_state.time)
    assert 0.1 < saved["t_edge"] < 0.2 and summary.final_state.time < cfg.time.end
    assert set(saved["anisotropy"]) == {"20", "40", "60", "80", "100"}


class SwallowingDouble(ExponentialDecayDouble):
    """Its third step receives a SIGINT inside a bare ``except:``, as FiPy's operator
    variables do when a Ctrl-C lands while their ``unit`` is evaluated."""

    def step(self, state, dt, guess=None):
        if len(self.calls) == 2:
            import signal

            try:
                signal.raise_signal(signal.SIGINT)
            except:  # noqa: E722  (the double's point)
                pass
        return super().step(state, dt, guess)


def test_an_interrupt_swallowed_inside_a_step_stops_the_run_after_that_step(tmp_path):
    import signal

    # Python's own Ctrl-C handler, as in a script or a notebook: a process started in the
    # background by a non-interactive shell inherits SIGINT ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        model = SwallowingDouble(config())
        with RunWriter(tmp_path, model.config) as w, pytest.raises(KeyboardInterrupt):
            run(model, w)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(model.calls) == 3
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 2


class CollapseDouble(ExponentialDecayDouble):
    """Test double: a uniform film thinning as dh/dt = -c / h, whose h^2 = h0^2 - 2 c t
    collapses at T = h0^2 / (2 c) (1 s here), stepped by implicit Euler,
    h_{n+1} = (h_n + sqrt(h_n^2 - 4 c dt)) / 2 (no real root: no convergence). Its local error
    grows from step to step towards T, as a film's does before a dry spot nucleates."""

    c = 0.5e-12

    def step(self, state, dt, guess=None):
        self.calls.append((state.time, dt))
        disc = state.h**2 - 4 * self.c * dt
        ok = bool((disc > 0).all())
        h = (state.h + np.sqrt(np.maximum(disc, 0))) / 2 if ok else state.h
        return StepResult(FilmState(state.time + dt, h, state.p, state.w, state.q, state.apex), dt, ok,
                          iterations=5, residual=1e-9, outflow=0.0)


def test_the_predictive_step_factor_avoids_the_rejections_of_a_growing_error():
    runs = {}
    for predictive in (False, True):
        model = CollapseDouble(config(end=0.99, dt_max=0.1))
        s = run(model, control=StepController(tolerance=1e-3, dt_max=0.1, predictive=predictive))
        exact = math.sqrt(1e-12 - 2 * model.c * s.final_state.time)
        runs[predictive] = (s.steps, s.rejected, abs(s.final_state.h.mean() / exact - 1))
    (steps0, rejected0, err0), (steps1, rejected1, err1) = runs[False], runs[True]
    # measured: 37 steps each; 20 rejected without the predictive factor, 0 with it; the
    # final film 55% and 57% off the exact one (the collapse amplifies every local error)
    assert rejected0 >= 10 and rejected1 <= rejected0 // 5
    assert steps1 <= 1.1 * steps0 and err1 <= 1.1 * err0
    assert StepController().predictive


class SpinodalDouble(CollapseDouble):
    """Test double: the collapsing film of CollapseDouble with a spinodal mode whose growth
    rate ``sigma = s0 / h^2`` rises as the film thins (10/s at the start, 1000/s at t = 0.99 s).
    Like the fixed point (filmflow.driver.spinodal_step), a step converges only while
    ``sigma dt_eff`` at its end stays below 0.9."""

    s0 = 1e-11

    def fastest_growth(self, state):
        return self.s0 / float(np.mean(state.h)) ** 2

    def step(self, state, dt, guess=None):
        result = super().step(state, dt, guess)
        if result.converged and self.fastest_growth(result.state) * dt > 0.9:
            result = dataclasses.replace(result, converged=False, stalled=True, message="stalls")
        return result


def test_steps_are_shortened_to_the_spinodal_limit_before_they_stall():
    limit = 0.5
    runs = {}
    for spinodal_limit in (0.0, limit):
        model = SpinodalDouble(config(end=0.99, dt_max=0.1, spinodal_limit=spinodal_limit))
        s = run(model)
        runs[spinodal_limit] = s
        assert s.status == "completed"
    free, held = runs[0.0], runs[limit]
    # measured: without the limit 54 of 116 attempts stall (580 iterations), with it none
    # (76 steps, 380 iterations)
    assert free.rejected >= 10 and held.rejected == 0
    assert held.steps <= free.steps + free.rejected and held.iterations < free.iterations


def test_the_spinodal_step_meets_the_limit_at_the_start_or_at_the_predictor():
    control = StepController(tolerance=1e-3)
    states = [FilmState(t, np.full((2, 2), h), *(np.zeros((2, 2)),) * 3, apex=0.0)
              for t, h in ((0.0, 1e-6), (0.01, 0.9e-6), (0.02, 0.8e-6))]
    for previous, state in zip(states[:-1], states[1:]):
        control.accept(previous)
    # a constant rate: the step's dt_eff (BDF2) comes out at the limit, not below it
    dt = spinodal_step(control, states[-1], 0.1, lambda st: 100.0, 0.5)
    assert 100.0 * control.problem(states[-1], dt)[1] == pytest.approx(0.5, rel=1e-6)
    # a rate that rises as the film thins: the predictor's film, thinner than the start's, sets it
    growth = lambda st: 1e-10 / float(np.mean(st.h)) ** 2
    dt = spinodal_step(control, states[-1], 0.1, growth, 0.5)
    guess = control.predict(states[-1], dt)
    assert growth(guess) > growth(states[-1])
    assert growth(guess) * control.problem(states[-1], dt)[1] <= 0.5 * (1 + 1e-6)
    # short enough already: unchanged
    assert spinodal_step(control, states[-1], 1e-4, growth, 0.5) == 1e-4


# the smallest real model of the suite (tests/test_monolithic.py's TINY): 16^2 cells, 3 to 8 steps
TINY = {
    "elastomer": {"radius": 0.28e-3}, "load": {"force": 3.7e-4},
    "domain": {"half_width": 80e-6, "cells": 32, "symmetry": "quarter"},
    "time": {"end": 3e-4, "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 1e-4},
    "solver": {"tolerance": 1e-9, "max_iterations": 200},
}


@pytest.mark.parametrize("start", ["hertz", "undeformed"])
def test_the_coupled_model_from_its_config_runs_through_the_driver(start):
    from filmflow.coupling import CoupledFilm

    cfg = Config.from_dict({**TINY, "time": {**TINY["time"], "start": start}})
    model = CoupledFilm.from_config(cfg)
    assert model.config is cfg
    summary = run(model)
    assert summary.status == "completed" and summary.rows[-1]["time"] == pytest.approx(3e-4, rel=1e-12)
    assert summary.rows[-1]["load"] == pytest.approx(3.7e-4, rel=1e-8)
    # the configured start is the model's own
    expected = model.hertz_state(0.3e-6) if start == "hertz" else model.undeformed_state(0.3e-6)
    np.testing.assert_array_equal(model.initial_state().h, expected.h)


def test_a_model_without_a_configuration_is_refused_with_the_way_to_build_one():
    from filmflow.coupling import CoupledFilm
    from filmflow.grid import FilmGrid

    model = CoupledFilm(FilmGrid(80e-6, 32, "quarter"), 1.365e6, 0.499, 0.28e-3, 0.2646, 3.7e-4)
    assert model.initial_state().time == 0.0  # whole without a config: its start is its own
    with pytest.raises(ValueError, match=r"CoupledFilm\.from_config"):
        run(model)


class PredictorStallDouble(ExponentialDecayDouble):
    """After ``after`` (s) a step started from the extrapolated guess (a state at the new time)
    does not converge at any dt, while the same step started from the last state does: the
    fixed point's stall from the predictor at the paper scale just after nucleation."""

    def __init__(self, config, after, **kw):
        super().__init__(config, **kw)
        self.after, self.returned = after, []

    def step(self, state, dt, guess=None):
        result = super().step(state, dt, guess)
        from_predictor = guess is not None and guess.time > state.time + 0.5 * dt
        if state.time >= self.after and from_predictor:
            result = StepResult(result.state, dt, False, iterations=12, residual=1e-3, outflow=0.0,
                                message="the fixed point stalls", stalled=True)
        self.returned.append(result.iterations)
        return result


@pytest.mark.parametrize("order", [1, 2])
def test_a_step_that_stalls_from_the_predictor_is_retried_from_the_last_state(tmp_path, order):
    model = PredictorStallDouble(config(order=order, end=0.5), after=0.1)
    with RunWriter(tmp_path, model.config) as w:
        s = run(model, w)
    # without the retry every step after 0.1 s fails at every dt and the run is stopped
    assert s.status == "completed" and s.final_state.time == pytest.approx(0.5, rel=1e-12)
    retried = [r for r in s.rejections if "retried from the last state" in r["reason"]]
    assert retried and all(r["time"] + r["dt"] >= 0.1 and r["iterations"] == 12 for r in retried)
    assert s.rejected == len(s.rejections) == len(retried)
    # the wasted attempts are counted: every call's iterations are in the total
    assert s.iterations == sum(model.returned) and len(model.returned) == s.steps + len(retried)
