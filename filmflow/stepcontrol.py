"""Step-size control by a local error estimate, and the predictor that starts each step.

Backward Euler has the local error ``+(dt^2/2) h''``. With the last two accepted states, the
linear extrapolation ``h_pred = h_n + dt (h_n - h_{n-1}) / dt_{n-1}`` has the error
``-dt (dt + dt_{n-1}) h'' / 2``, so their difference is ``dt (2 dt + dt_{n-1}) h'' / 2`` and
(Milne's device)

    err = dt / (2 dt + dt_{n-1}) * (h_{n+1} - h_pred)

estimates the step's local error. Its size is measured relative to the local film thickness,
``E = RMS(err / h)`` (the thin film in the contact matters as much as the thick outer film).
A step with ``E <= tolerance`` is accepted; the next step is
``dt * clip(safety (tolerance / E)^(1/2), shrink_limit, grow_limit)``; a step with a larger
error is retried with that factor. The first step (no history) is accepted and grows by
``first_growth``. A step the solver could not do is retried ``shrink`` times shorter, and
the steps after it stay below the failed size (a ceiling that rises by ``ceiling_growth`` per
accepted step): without it the accuracy control asked for the failed size again at once and
every second attempt failed (113 of 253 attempts in a soft squeeze).

The same extrapolation (of q and D, which the traction-form fixed point iterates on, and
of h) is the predictor each step starts from: it cuts the fixed-point iterations and keeps
the step a pure function of (state, dt, guess).
"""

import math
from dataclasses import dataclass

import numpy as np

from .state import FilmState


@dataclass
class StepController:
    """Error-controlled step size (see the module docstring). ``tolerance``: the local error
    per step, relative to the film thickness; ``dt_max`` the largest step (s)."""

    tolerance: float = 1e-3
    dt_max: float = math.inf
    safety: float = 0.9
    grow_limit: float = 2.0
    shrink_limit: float = 0.2
    shrink: float = 0.5
    first_growth: float = 1.5
    ceiling_growth: float = 1.2

    def __post_init__(self):
        if not 0 < self.tolerance < 1:
            raise ValueError(f"time.tolerance must lie in (0, 1), got {self.tolerance!r}")
        if not (0 < self.shrink < 1 and 0 < self.shrink_limit < 1 <= self.grow_limit and 0 < self.safety <= 1):
            raise ValueError(f"StepController needs 0 < shrink, shrink_limit < 1 <= grow_limit and "
                             f"0 < safety <= 1, got {self}")
        self.previous = None  # (time, h, q, apex) of the accepted state before the current one
        self.last_error = None
        self.ceiling = math.inf  # below the last step the solver failed on

    # ---------------------------------------------------------------- predictor
    def predict(self, state, dt):
        """The linear extrapolation of ``state`` to ``state.time + dt`` (a FilmState), or None
        without history."""
        if self.previous is None:
            return None
        t0, h0, q0, d0 = self.previous
        s = dt / (state.time - t0)
        return FilmState(state.time + dt, state.h + s * (state.h - h0), state.p, state.w,
                         state.q + s * (state.q - q0), state.apex + s * (state.apex - d0))

    # ---------------------------------------------------------------- error and step size
    def error(self, state, new):
        """``E = RMS(err / h)`` for the step from ``state`` to ``new``, or None without history."""
        if self.previous is None:
            return None
        t0, h0, _, _ = self.previous
        dt, dt_prev = new.time - state.time, state.time - t0
        predicted = state.h + dt / dt_prev * (state.h - h0)
        err = dt / (2 * dt + dt_prev) * (new.h - predicted)
        return float(np.sqrt(np.mean((err / new.h) ** 2)))

    def factor(self, error):
        """The step-size factor for a step with local error ``error``."""
        if error is None:
            return self.first_growth
        if error == 0:
            return self.grow_limit
        return min(self.grow_limit, max(self.shrink_limit, self.safety * math.sqrt(self.tolerance / error)))

    def judge(self, state, new, dt):
        """(accepted, next dt) for a converged step of ``dt`` from ``state`` to ``new``."""
        error = self.error(state, new)
        self.last_error = error
        accepted = error is None or error <= self.tolerance
        return accepted, min(dt * self.factor(error), self.dt_max, self.ceiling)

    def accept(self, state):
        """Record ``state`` (the state a step started from) as history for the next step."""
        self.previous = (state.time, state.h.copy(), state.q.copy(), float(state.apex))
        self.ceiling *= self.ceiling_growth

    def failed(self, dt):
        """The next dt after a step the solver could not do."""
        self.ceiling = 0.9 * dt
        return dt * self.shrink

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self):
        """The controller's state (plain floats and arrays) for a checkpoint."""
        d = {"last_error": -1.0 if self.last_error is None else float(self.last_error),
             "ceiling": float(self.ceiling)}
        if self.previous is not None:
            t0, h0, q0, d0 = self.previous
            d.update(previous_time=t0, previous_h=h0, previous_q=q0, previous_apex=d0)
        return d

    def load_state_dict(self, d):
        """Restore what state_dict returned."""
        self.last_error = None if d.get("last_error", -1.0) < 0 else float(d["last_error"])
        self.ceiling = float(d.get("ceiling", math.inf))
        if "previous_time" in d:
            self.previous = (float(d["previous_time"]), np.array(d["previous_h"]), np.array(d["previous_q"]),
                             float(d["previous_apex"]))
        else:
            self.previous = None
