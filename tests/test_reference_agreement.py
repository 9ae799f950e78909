"""The Newton reference completes every step the fixed point accepts, and the two agree to
steps x tolerance in the norm both converge in (RMS over cells of the relative difference of h),
in proportion to the tolerance; Newton's residual has no floor above its tolerances (it
iterates on the traction form's (q, D), so no traction solve of the state enters it)."""

import numpy as np
import pytest

from filmflow.compare import compare, pillar_dewetting
from filmflow.config import Config
from filmflow.coupling import CoupledFilm
from filmflow.fixedpoint import STALL_ACCEPT
from filmflow.monolithic import MonolithicFilm


def soft_squeeze(end=2e-3):
    """The soft Hertz squeeze of bench_compare's ``hertz`` case on 16^2 quarter cells."""
    return Config.from_dict({
        "elastomer": {"radius": 0.28e-3},
        "load": {"force": 3.7e-4},
        "domain": {"half_width": 80e-6, "cells": 32, "symmetry": "quarter"},
        "time": {"end": end, "start": "hertz", "initial_gap": 0.3e-6, "dt_initial": 1e-5, "dt_max": 0.1},
        "solver": {"tolerance": 1e-6, "max_iterations": 200},
    })


def test_reference_completes_every_step_and_agrees_in_proportion_to_the_tolerance():
    report = compare(soft_squeeze(), tolerances=[1e-4, 1e-7], reference_tolerance=1e-11)
    # Newton replays every step the fixed point accepted, each converged to its own tolerance
    assert report["monolithic_status"] == "completed", report["monolithic_status"]
    assert report["steps"] == report["steps_sequential"] >= 8
    assert all(s["newton_history"][-1] < 1e-11 for s in report["per_step"])
    assert all(s["newton"] >= 1 for s in report["per_step"][1:])
    # the film moved: agreement is not two copies of the start
    assert max(s["rel_diff_h"] for s in report["per_step"]) > 0
    sweep = {s["tolerance"]: s for s in report["tolerance_sweep"]}
    for tol, s in sweep.items():
        assert s["steps"] == report["steps"], s["failure"]
        # RMS(dh/h) after step n within n x (tol + reference tol), at every step
        assert s["rms_over_bound_h"] < 1, (tol, s["rms_rel_diff_h_per_step"])
    assert report["rms_over_bound_h"] < 1
    # each step from the fixed point's own state: Newton agrees with it within the two
    # tolerances, up to the STALL_ACCEPT x the tolerance a stalled iteration may return
    local = report["local"]
    assert local["status"] == "completed" and local["steps"] == report["steps"]
    assert local["max_over_tolerance"] < STALL_ACCEPT, local["rms_rel_diff_h_per_step"]
    # in proportion: a 1000-fold tighter fixed point is at least 100 times closer
    assert sweep[1e-7]["max_rms_rel_diff_h"] < sweep[1e-4]["max_rms_rel_diff_h"] / 100, sweep
    # the max norm over cells and steps is the one the claim is not about: single cells may sit
    # at up to 100 x the fixed point's tolerance
    assert sweep[1e-4]["max_rel_diff_h"] > sweep[1e-4]["max_rms_rel_diff_h"]


@pytest.fixture(scope="module")
def wide_squeeze():
    """A wide domain with a thick outer film (h up to ~140 um), where the thick film's mobility
    amplifies any error of the traction: 32^2 quarter cells over +-400 um, F = 5 mN."""
    config = Config.from_dict({"load": {"force": 5e-3},
                               "domain": {"half_width": 400e-6, "cells": 64, "symmetry": "quarter"},
                               "time": {"start": "hertz", "end": 0.5}})
    return CoupledFilm.from_config(config)


def test_newton_residual_has_no_traction_solve_floor(wide_squeeze):
    model, dt = wide_squeeze, 0.05
    mono = MonolithicFilm(model, tolerance=1e-12)
    start = mono.initial_state()
    result = mono.step(start, dt)
    # quadratic to 1e-12 in a few iterations, where the thickness form's residual stalls
    assert result.converged, (result.message, result.history)
    assert result.iterations <= 6, result.history
    # the floor it removed: the same film's residual through a traction solve, from two warm
    # starts, differs by more than that tolerance (the solve's error times the thick film's mobility)
    ctx = {"h_old": start.h, "dt": dt, "jvps": 0, "krylov": 0, "precon_iterations": 0, "precon_solves": 0,
           "u_old": model.tangential_displacement(start.q)}
    h = result.state.h
    mono._q_guess = None
    a = mono._evaluate(h.copy(), result.state.apex, ctx)
    mono._q_guess = result.state.q * (1 + 1e-6)
    b = mono._evaluate(h.copy(), result.state.apex, ctx)
    noise = float(np.sqrt(np.mean(((a["r"] - b["r"]) * dt / a["hc"]) ** 2)))
    assert noise > 1e-12, noise
    # the traction form's residual at the accepted (q, D) is the converged one, to round-off
    c = mono._evaluate_traction(result.state.q, result.state.apex, ctx)
    assert c["residual"] < 1e-12 and abs(c["load"]) < 1e-12


@pytest.mark.slow
def test_reference_agrees_on_dewetting_within_steps_times_tolerance():
    # with the plain change test (error read as the change, not change / (1 - rho)) the first
    # step alone differed by 1.59 x the bound, the later steps' local errors at 1.0 x (median)
    report = compare(pillar_dewetting(), local=False)
    assert report["monolithic_status"] == "completed", report["monolithic_status"]
    assert report["steps"] == report["steps_sequential"] >= 50
    # past nucleation: the claim covers the dewetting, not only the squeeze before it
    assert report["t_nuc_sequential"] is not None and report["t_nuc_sequential"] < 0.45
    assert report["rms_over_bound_h"] < 1, [s["rms_rel_diff_h"] / s["rms_bound_h"] for s in report["per_step"]]
