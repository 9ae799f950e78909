"""The state of the coupled film-elastomer system and the result of one time step.

These two records are the contract between the numerics (``filmflow.coupling``), which
advances a state by one implicit step and knows nothing of files, and the driver, the
diagnostics and the writers, which never touch the solver.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class FilmState:
    """Fields on the film grid (arrays of shape ``(nx, ny)``, axis 0 is x), SI units.

    ``h`` film thickness (m); ``p`` film pressure p_f (Pa, ambient = 0); ``w`` normal
    elastomer displacement (m, positive away from the substrate); ``q`` normal traction on
    the elastomer, ``p + Pi(h)`` (Pa); ``apex`` the apex height D of the undeformed sphere
    above the base plane (m); ``time`` (s).
    """

    time: float
    h: np.ndarray
    p: np.ndarray
    w: np.ndarray
    q: np.ndarray
    apex: float

    def copy(self):
        return FilmState(self.time, self.h.copy(), self.p.copy(), self.w.copy(), self.q.copy(), self.apex)


FIELDS = ("h", "p", "w", "q")
"""The array fields of a FilmState, in its constructor's order."""


@dataclass
class StepResult:
    """Outcome of one attempted implicit step of size ``dt`` (s).

    ``state`` is the new state when ``converged`` (else the last iterate, for diagnosis);
    ``iterations`` fixed-point iterations; ``residual`` the relative residual reached;
    ``outflow`` the liquid volume (m^3) that left through the open boundary during the step;
    ``history`` the residual after each iteration; ``message`` why it failed, if it did;
    ``stalled`` whether it failed because the iteration stopped contracting (not a failed
    linear solve, a divergence or a closed film).
    """

    state: FilmState
    dt: float
    converged: bool
    iterations: int
    residual: float
    outflow: float = 0.0
    history: list = field(default_factory=list)
    message: str = ""
    stalled: bool = False
