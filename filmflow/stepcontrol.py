"""Time integration by backward differences (BDF1 = backward Euler, or BDF2), the step-size
control by a local error estimate, and the predictor that starts each step.

**The step as one backward-Euler problem.** Variable-step BDF2 from ``h_{n-1}`` (at
``t_{n-1}``) and ``h_n`` to ``t_{n+1} = t_n + dt``, with ``w = dt / (t_n - t_{n-1})``, is

    (h_{n+1} - h*) / dt_eff = f(h_{n+1}),   h* = [(1 + w)^2 h_n - w^2 h_{n-1}] / (1 + 2 w),
    dt_eff = dt (1 + w) / (1 + 2 w)

which is a backward-Euler step of ``dt_eff`` from the *base* state ``h*``. Every field of the
base (h, q, D, ...) is the same combination of the last two states, so the solvers (the fixed
point, the Newton reference, the rigid secant) solve backward-Euler problems only and the
film's ``v_e = (u - u*)/dt_eff`` is BDF2's derivative of the surface displacement too
(``u`` is linear in q). BDF2 is L-stable (at constant steps) and zero-stable for
``w < 1 + sqrt(2)`` (``grow_limit`` = 2 keeps it). The first step is backward Euler
(no history), the second too (its error estimate needs one previous state, BDF2's two).

**Error estimate (Milne's device).** For a scheme of order k, the local error of the new
state and the error of the degree-k extrapolation ``P_k`` through the last k + 1 states are
both ``C y^(k+1)`` with the constants of the interpolation error:

    BDF_k:     h_{n+1} - y(t_{n+1}) = dt_eff prod_{i=1..k} (t_{n+1} - t_{n+1-i}) y^(k+1) / (k+1)!
    predictor: y(t_{n+1}) - P_k     =        prod_{i=0..k} (t_{n+1} - t_{n-i})  y^(k+1) / (k+1)!

so that ``err = dt_eff / (dt_eff + t_{n+1} - t_{n-k}) (h_{n+1} - P_k)`` (k = 1: the familiar
``dt / (2 dt + dt_{n-1})``; k = 2 at constant steps: 2/11). Its size is measured relative to
the local film thickness, ``E = RMS(err / h)`` (the thin film in the contact matters as much
as the thick outer film). A step with ``E <= tolerance`` is accepted; the next step is
``dt * clip(safety (tolerance / E)^(1/(k+1)), shrink_limit, grow_limit)``; a step with a
larger error is retried with that factor. Where the error grows from step to step (a film
collapsing towards the precursor before a dry spot nucleates) that factor comes too late:
the step after an accepted one is the smaller of it and Gustafsson's predictive factor

    safety (dt_n / dt_{n-1}) (tolerance / E_n)^(1/(k+1)) (E_{n-1} / E_n)^(1/(k+1))

(Gustafsson 1994, as in Hairer and Wanner's RADAU5; ``E_{n-1}`` the last accepted step's
error, at least a hundredth of the tolerance), and the step after a retried one is no longer
than it. The first step (no history) is accepted and grows by ``first_growth``. A step the
solver could not do is retried ``shrink`` times shorter, and the steps after it stay below the
failed size (a ceiling that rises by ``ceiling_growth`` per accepted step): without it the
accuracy control asked for the failed size again at once and every second attempt failed (113
of 253 attempts in a soft squeeze). ``requested`` is the step the error control chose before
failures held the step down (the largest it chose since, until accuracy limits the step
again): the driver stops the run when failures keep the step far below it (filmflow.driver).

The same extrapolation (of every field: the fixed point iterates on q and D) is the predictor
each step starts from: it cuts the fixed-point iterations and keeps the step a pure function
of (state, dt, guess).
"""

import math
from dataclasses import dataclass

import numpy as np

from .state import FIELDS, FilmState


def _combine(time, weights, states):
    """The FilmState ``sum_i weights[i] states[i]`` (every field) at ``time``."""
    fields = {name: sum(c * getattr(s, name) for c, s in zip(weights, states)) for name in FIELDS}
    return FilmState(time, apex=float(sum(c * s.apex for c, s in zip(weights, states))), **fields)


def extrapolation_weights(times, t):
    """Lagrange weights of the polynomial through ``times`` evaluated at ``t``."""
    return [math.prod((t - tj) / (ti - tj) for j, tj in enumerate(times) if j != i) for i, ti in enumerate(times)]


@dataclass
class StepController:
    """Error-controlled backward differences (see the module docstring). ``tolerance``: the
    local error per step, relative to the film thickness; ``dt_max`` the largest step (s);
    ``order`` 1 (backward Euler) or 2 (BDF2)."""

    tolerance: float = 1e-3
    dt_max: float = math.inf
    order: int = 2
    safety: float = 0.9
    grow_limit: float = 2.0
    shrink_limit: float = 0.2
    shrink: float = 0.5
    first_growth: float = 1.5
    ceiling_growth: float = 1.2
    predictive: bool = True

    def __post_init__(self):
        if not 0 < self.tolerance < 1:
            raise ValueError(f"time.tolerance must lie in (0, 1), got {self.tolerance!r}")
        if self.order not in (1, 2):
            raise ValueError(f"the time-stepping order must be 1 (backward Euler) or 2 (BDF2), got {self.order!r}")
        if not (0 < self.shrink < 1 and 0 < self.shrink_limit < 1 <= self.grow_limit and 0 < self.safety <= 1):
            raise ValueError(f"StepController needs 0 < shrink, shrink_limit < 1 <= grow_limit and "
                             f"0 < safety <= 1, got {self}")
        if self.order == 2 and self.grow_limit >= 1 + math.sqrt(2):
            raise ValueError(f"BDF2 is zero-stable for step ratios below 1 + sqrt(2); grow_limit = "
                             f"{self.grow_limit!r} is not")
        self.history = []  # accepted states before the current one, oldest first (at most `order`)
        self.last_error = None
        self.ceiling = math.inf  # below the last step the solver failed on
        # the last accepted step (dt, error) for the predictive factor, and whether the
        # attempt before this one was rejected
        self.accepted_dt, self.accepted_error, self.rejected_last = None, None, False
        self._pending = None
        # the step size the error control last chose itself, and whether failed steps hold the
        # step below it (the driver stops a run whose failures keep the step far below it)
        self.requested, self.held = None, False

    def step_order(self):
        """The order k of the next step's error estimate: 0 on the first step (no estimate),
        then 1, then ``order``. The step is BDF2 when k = 2, else backward Euler."""
        return min(self.order, len(self.history))

    # ---------------------------------------------------------------- the step problem
    def _ratio(self, state, dt):
        """The step ratio ``w = dt / dt_{n-1}`` of a BDF2 step, or None for backward Euler."""
        if self.step_order() < 2:
            return None
        return dt / (state.time - self.history[-1].time)

    def problem(self, state, dt):
        """(base, dt_eff): the step of ``dt`` from ``state`` as the backward-Euler problem
        ``(h - h_base) / dt_eff = f(h)`` (the base at ``t_{n+1} - dt_eff``)."""
        w = self._ratio(state, dt)
        if w is None:
            return state, dt
        dt_eff = dt * (1 + w) / (1 + 2 * w)
        a, b = (1 + w) ** 2 / (1 + 2 * w), w**2 / (1 + 2 * w)
        return _combine(state.time + dt - dt_eff, (a, -b), (state, self.history[-1])), dt_eff

    def step_for(self, state, dt_eff):
        """The step dt whose backward-Euler length (:meth:`problem`) is ``dt_eff``: dt_eff for
        backward Euler; for BDF2, with tau = t_n - t_{n-1}, the root of
        ``dt (tau + dt) / (tau + 2 dt) = dt_eff``."""
        if self.step_order() < 2:
            return dt_eff
        tau = state.time - self.history[-1].time
        b = tau - 2 * dt_eff
        return (-b + math.sqrt(b * b + 4 * dt_eff * tau)) / 2

    def predict(self, state, dt):
        """The extrapolation of ``state`` to ``state.time + dt`` through the last
        ``step_order() + 1`` states (a FilmState), lowered in degree until the film stays
        positive; None without history."""
        k = self.step_order()
        if k == 0:
            return None
        for degree in range(k, 0, -1):
            states = self.history[-degree:] + [state]
            t = state.time + dt
            guess = _combine(t, extrapolation_weights([s.time for s in states], t), states)
            if (guess.h > 0).all():
                return guess
        return state

    # ---------------------------------------------------------------- error and step size
    def error(self, state, new):
        """``E = RMS(err / h)`` for the step from ``state`` to ``new``, or None without history."""
        k = self.step_order()
        if k == 0:
            return None
        states = self.history[-k:] + [state]
        weights = extrapolation_weights([s.time for s in states], new.time)
        predicted = sum(c * s.h for c, s in zip(weights, states))
        dt = new.time - state.time
        w = self._ratio(state, dt)
        dt_eff = dt if w is None else dt * (1 + w) / (1 + 2 * w)
        err = dt_eff / (dt_eff + new.time - states[0].time) * (new.h - predicted)
        return float(np.sqrt(np.mean((err / new.h) ** 2)))

    def factor(self, error, order=1):
        """The step-size factor for a step of ``order`` with local error ``error``."""
        if error is None:
            return self.first_growth
        if error == 0:
            return self.grow_limit
        ratio = self.safety * (self.tolerance / error) ** (1.0 / (order + 1))
        return min(self.grow_limit, max(self.shrink_limit, ratio))

    def judge(self, state, new, dt):
        """(accepted, next dt) for a converged step of ``dt`` from ``state`` to ``new``."""
        k = self.step_order()
        error = self.error(state, new)
        self.last_error = error
        accepted = error is None or error <= self.tolerance
        factor = self.factor(error, k)
        if accepted and self.predictive and error and self.accepted_error is not None:
            e = 1.0 / (k + 1)
            gustafsson = (self.safety * dt / self.accepted_dt * (self.tolerance / error) ** e
                          * (self.accepted_error / error) ** e)
            factor = min(factor, max(self.shrink_limit, gustafsson))
        # the error control's own choice (the no-growth rule after a retry and the ceiling are
        # the failures', not accuracy's, and are left out). While failures hold the step down,
        # ``requested`` keeps the largest choice since the first of them, until accuracy itself
        # limits the step (it asks for no growth) or the step is back at that size
        choice = min(dt * factor, self.dt_max)
        if not self.held or factor <= 1 or choice >= self.requested:
            self.requested, self.held = choice, False
        if accepted and self.predictive and error and self.rejected_last:
            factor = min(factor, 1.0)
        if accepted:
            self._pending = (dt, None if error is None else max(error, 1e-2 * self.tolerance))
        else:
            self.rejected_last = True
        return accepted, min(dt * factor, self.dt_max, self.ceiling)

    def accept(self, state):
        """Record ``state`` (the state a step started from) as history for the next step."""
        self.history = (self.history + [state.copy()])[-self.order:]
        self.ceiling *= self.ceiling_growth
        if self._pending is not None:
            self.accepted_dt, self.accepted_error = self._pending
            self._pending = None
        self.rejected_last = False

    def failed(self, dt):
        """The next dt after a step the solver could not do."""
        self.ceiling = 0.9 * dt
        self.rejected_last = True
        if self.requested is None:
            self.requested = dt
        self.held = True
        return dt * self.shrink

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self):
        """The controller's state (plain floats and arrays) for a checkpoint."""
        d = {"last_error": -1.0 if self.last_error is None else float(self.last_error),
             "ceiling": float(self.ceiling), "order": self.order, "history_length": len(self.history),
             "accepted_dt": -1.0 if self.accepted_dt is None else float(self.accepted_dt),
             "accepted_error": -1.0 if self.accepted_error is None else float(self.accepted_error),
             "rejected_last": float(self.rejected_last),
             "requested": -1.0 if self.requested is None else float(self.requested),
             "held": float(self.held)}
        for i, s in enumerate(self.history):
            d.update({f"history{i}_time": float(s.time), f"history{i}_apex": float(s.apex)})
            d.update({f"history{i}_{name}": getattr(s, name) for name in FIELDS})
        return d

    def load_state_dict(self, d):
        """Restore what state_dict returned."""
        if int(d.get("order", self.order)) != self.order:
            raise ValueError(f"the checkpoint's time-stepping order is {d['order']}, this controller's "
                             f"{self.order}")
        self.last_error = None if d.get("last_error", -1.0) < 0 else float(d["last_error"])
        self.ceiling = float(d.get("ceiling", math.inf))
        # absent from checkpoints written before the predictive factor
        self.accepted_dt = None if d.get("accepted_dt", -1.0) < 0 else float(d["accepted_dt"])
        self.accepted_error = None if d.get("accepted_error", -1.0) < 0 else float(d["accepted_error"])
        self.rejected_last = bool(d.get("rejected_last", 0.0))
        # absent from checkpoints written before the driver's step floor
        self.requested = None if d.get("requested", -1.0) < 0 else float(d["requested"])
        self.held = bool(d.get("held", 0.0))
        self.history = [FilmState(float(d[f"history{i}_time"]), apex=float(d[f"history{i}_apex"]),
                                  **{name: np.array(d[f"history{i}_{name}"]) for name in FIELDS})
                        for i in range(int(d.get("history_length", 0)))]
