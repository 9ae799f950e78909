"""Time integration of the coupled film-elastomer model (filmflow.stepcontrol): BDF2 is
second order on the real equations, not only on the test double of tests/test_driver.py.

The soft sphere squeezing its film from the Hertz start (E = 1.365 MPa, R = 0.56 mm, a = 70 um,
h = 0.3 um), 16^2 solved cells, to t = 0.2 s at three fixed steps, the fixed point converged far
below the time error (1e-9): the differences of the centre film between successive halvings
fall by 2^order. They carry the whole coupled step: the base state's traction (its surface
velocity) and apex as well as its film.
"""

import math

import numpy as np
import pytest

from filmflow import config as fconfig
from filmflow import coupling
from filmflow.driver import run
from filmflow.stepcontrol import StepController

END = 0.2


def centre_film(order, steps, cells=32):
    dt = END / steps
    cfg = fconfig.Config().updated({
        "elastomer": {"young": 1.365e6, "poisson": 0.499, "radius": 0.56e-3},
        "liquid": {"viscosity": 0.2646}, "load": {"force": 1.2e-3},
        "substrate": {"period": math.inf},
        "domain": {"half_width": 105e-6, "cells": cells, "symmetry": "quarter"},
        "time": {"start": "hertz", "initial_gap": 0.3e-6, "dt_initial": dt, "dt_max": dt, "end": END,
                 "order": order},
        "solver": {"tolerance": 1e-9}})
    s = run(coupling.CoupledFilm.from_config(cfg), control=StepController(tolerance=0.99, dt_max=dt, order=order))
    assert s.steps == steps and s.rejected == 0
    # liquid is conserved through the multistep formula's bookkeeping of the outflow
    total = np.array([r["volume"] + r["outflow_total"] for r in s.rows])
    np.testing.assert_allclose(total, total[0], rtol=1e-7)
    return s.rows[-1]["h_center"]


@pytest.mark.parametrize("order, measured", [(1, 1.89), (2, 4.05)])
def test_the_soft_squeeze_converges_in_time_at_the_schemes_order(order, measured):
    h = [centre_film(order, n) for n in (5, 10, 20)]
    d = np.abs(np.diff(h))
    # measured ratios: 1.89 (backward Euler), 4.05 (BDF2); 1.94 and 3.95 at the next halving
    assert d[0] / d[1] == pytest.approx(2**order, rel=0.15)
