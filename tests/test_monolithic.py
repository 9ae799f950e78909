"""The monolithic Newton reference against the sequential fixed point: checks of the solvers,
not of the physics. Both solve the same discrete equations (the same residual, every term
shared), so their agreement says each solver finds that system's solution; a wrong term in it
(v_e doubled, a wrong mobility) passes every agreement test here. The physics is held to
outside answers elsewhere (test_film_validation.py, test_axisymmetric.py). Here: the exact
Jacobian product, agreement at tight tolerance, Newton's superlinear convergence on a long step,
honest failure, the load balance, the rigid sphere, the comparison files."""

import itertools
import json

import numpy as np
import pytest

from elastic import reference as ref
from filmflow.cli import main
from filmflow.config import Config
from filmflow.coupling import CoupledFilm
from filmflow.driver import run
from filmflow.grid import FilmGrid
from filmflow.monolithic import MonolithicFilm
from filmflow.wetting import DisjoiningPressure

ETA = 0.2646
E, NU, RS, A = 1.365e6, 0.499, 0.56e-3, 70e-6
FORCE = ref.hertz_force(A, RS, E / (1 - NU**2))


def soft(cells=64, tolerance=1e-6, max_iterations=200, **kw):
    """Soft Hertz squeeze on the quarter domain (cells/2 squared cells), 2.5 a wide."""
    return CoupledFilm(FilmGrid(2.5 * A, cells, "quarter"), E, NU, RS, ETA, FORCE, tolerance=tolerance,
                       max_iterations=max_iterations, **kw)


def rel_diff(a, b):
    return float(np.max(np.abs(a - b) / a))


def test_jacobian_product_is_the_derivative_of_the_residual():
    # central differences of the residual (an O(eps^2) check) along random directions in h and D
    model = soft(32)
    mono = MonolithicFilm(model)
    state = model.hertz_state(0.3e-6)
    rng = np.random.default_rng(3)
    h = state.h * (1 + 0.1 * rng.standard_normal(state.h.shape))
    dt = 1e-2
    ctx = {"h_old": state.h, "dt": dt, "jvps": 0, "krylov": 0, "precon_iterations": 0, "precon_solves": 0,
           "u_old": model.tangential_displacement(state.q)}
    mono._length = float(np.sqrt(np.mean(h**2)))
    it = mono._evaluate(h, state.apex, ctx)
    dh, dD = 1e-3 * h * rng.standard_normal(h.shape), 1e-9
    jr, jl = mono._jvp(it, ctx, dh, dD)
    eps = 1e-2
    plus = mono._evaluate(h + eps * dh, state.apex + eps * dD, ctx)
    minus = mono._evaluate(h - eps * dh, state.apex - eps * dD, ctx)
    fr, fl = (plus["r"] - minus["r"]) / (2 * eps), (plus["load"] - minus["load"]) / (2 * eps)
    assert np.linalg.norm(fr - jr) < 1e-7 * np.linalg.norm(jr)
    assert abs(fl - jl) < 1e-6 * abs(jl)


def test_newton_and_the_fixed_point_find_the_same_discrete_solution():
    # solver agreement, not physics: both solve the same discrete equations, so the two answers
    # differ by the tolerance (a wrong term shared by both would pass). The tolerance bounds RMS(R dt / h) and
    # RMS(dh / h), so the difference is measured in that norm: RMS over cells of the relative
    # difference of h, and the apex difference through RMS(1/h). Each step adds its own solver
    # error, so over three steps the bound is 3 x tol (measured: 4.5e-7, 1.0e-6, 1.7e-6 after
    # steps 1-3 at 1e-6, 7.5e-11 at 1e-9; the max norm over cells, which the fixed point lets
    # reach 100 x tol in single cells, was 1.3e-6, 3.0e-6, 5.3e-6)
    worst, steps = {}, 3
    for tol in (1e-6, 1e-9):
        seq, mono = soft(tolerance=tol), MonolithicFilm(soft(tolerance=tol))
        s_seq = s_mono = seq.hertz_state(0.3e-6)
        worst[tol] = 0.0
        for _ in range(steps):
            r_seq, r_mono = seq.step(s_seq, 1e-4), mono.step(s_mono, 1e-4)
            assert r_seq.converged and r_mono.converged, (r_seq.message, r_mono.message)
            s_seq, s_mono = r_seq.state, r_mono.state
            worst[tol] = max(worst[tol], float(np.sqrt(np.mean(((s_seq.h - s_mono.h) / s_seq.h) ** 2))),
                             abs(s_mono.apex - s_seq.apex) * float(np.sqrt(np.mean(s_seq.h**-2.0))))
        assert worst[tol] < steps * tol, worst
    # tightening the tolerance 1000-fold brings them at least 30 times closer
    assert worst[1e-9] < worst[1e-6] / 30, worst
    # and the film really moved over the three steps (agreement is not h = h_n twice)
    assert rel_diff(seq.hertz_state(0.3e-6).h, s_mono.h) > 1e-2


def test_newton_converges_superlinearly_on_a_long_step():
    # a long step (dt = 10 ms, 100x the drainage steps above) on the soft sphere: the nonlocal
    # elastic coupling the fixed point iterates on is stiff, Newton takes it all at once. (How
    # many iterations the fixed point takes is not asserted: it is production's speed, not a
    # property of the equations; measured 26 against Newton's 3.)
    seq, mono = soft(), MonolithicFilm(soft())
    state = seq.hertz_state(0.3e-6)
    r_seq, r_mono = seq.step(state, 1e-2), mono.step(state, 1e-2)
    assert r_seq.converged, r_seq.message
    assert r_mono.converged, r_mono.message
    assert r_mono.iterations <= 8
    hist = mono.last_stats["history"]
    # superlinear: every Newton iteration but the last converges at order >= 1.5
    # (the last one is cut short by the forcing floor 0.1 tolerance / residual)
    for prev, new in itertools.pairwise(hist[:-1]):
        assert new < 10 * prev**1.5, hist
    assert rel_diff(r_seq.state.h, r_mono.state.h) < 1e-4


def test_unconverged_step_is_reported():
    mono = MonolithicFilm(soft(), max_iterations=1)
    state = mono.model.hertz_state(0.3e-6)
    result = mono.step(state, 1e-2)
    assert not result.converged
    assert "did not converge" in result.message
    assert result.residual > mono.tolerance
    assert len(result.history) == 2 and result.history[-1] < result.history[0]


def test_load_balance_and_displacement_hold():
    mono = MonolithicFilm(soft(tolerance=1e-8))
    model, g = mono.model, mono.model.grid
    state = model.hertz_state(0.3e-6)
    result = mono.step(state, 1e-3)
    assert result.converged, result.message
    new = result.state
    assert abs(g.integral(new.q) - FORCE) < 1e-8 * FORCE
    # q is the traction of the displacement w = h - g0 - D, D the apex unknown
    assert np.allclose(new.w, new.h - model.g0 - new.apex, rtol=0, atol=1e-15)
    q, _, apex = model.elastic_response(new.h)
    assert np.abs(q - new.q).max() < 1e-6 * np.abs(q).max()
    assert apex == pytest.approx(new.apex, rel=1e-9)
    # mass: volume change + outflow = 0 to the residual tolerance
    dV = g.integral(new.h) - g.integral(state.h)
    assert abs(dV + result.outflow) < 1e-8 * np.sqrt(np.mean(state.h**2)) * g.integral(np.ones(g.shape))


def test_periodic_operator_agrees():
    seq = soft(operator="periodic", tolerance=1e-9)
    mono = MonolithicFilm(soft(operator="periodic", tolerance=1e-9))
    state = seq.hertz_state(0.3e-6)
    r_seq, r_mono = seq.step(state, 1e-3), mono.step(state, 1e-3)
    assert r_seq.converged and r_mono.converged, (r_seq.message, r_mono.message)
    assert rel_diff(r_seq.state.h, r_mono.state.h) < 1e-6
    assert r_mono.state.apex == pytest.approx(r_seq.state.apex, rel=1e-9)


def test_rigid_sphere_newton_matches_the_secant():
    def rigid():
        return CoupledFilm(FilmGrid(0.5e-3, 32, "quarter"), 1e6, 0.5, 1e-3, ETA, 1e-3, rigid=True,
                           tolerance=1e-12)
    seq, mono = rigid(), MonolithicFilm(rigid())
    state = seq.undeformed_state(1e-6)
    for _ in range(3):
        r_seq, r_mono = seq.step(state, 1e-3), mono.step(state, 1e-3)
        assert r_seq.converged and r_mono.converged
        assert r_mono.state.apex == pytest.approx(r_seq.state.apex, rel=1e-10)
        assert r_mono.state.apex < state.apex
        state = r_seq.state


TINY = {
    "elastomer": {"radius": 0.28e-3}, "load": {"force": 3.7e-4},
    "domain": {"half_width": 80e-6, "cells": 32, "symmetry": "quarter"},
    "time": {"end": 3e-4, "initial_gap": 0.3e-6, "dt_initial": 1e-4, "dt_max": 1e-4},
    "solver": {"tolerance": 1e-9, "max_iterations": 200},
}


def test_driver_runs_the_monolithic_solver():
    mono = MonolithicFilm(CoupledFilm.from_config(Config.from_dict(TINY)))
    summary = run(mono)
    assert summary.status == "completed" and summary.steps == 3
    assert summary.rows[-1]["load"] == pytest.approx(3.7e-4, rel=1e-8)


def test_compare_command_writes_the_report_and_plots(tmp_path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(Config.from_dict(TINY).to_toml())
    code = main(["compare", str(path), "--out", str(tmp_path / "cmp"), "--json", "--tolerances", "1e-4"])
    assert code == 0
    saved = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    captured = capsys.readouterr()
    assert json.loads(captured.out) == saved
    # progress on stderr, a line per replayed step of each phase
    for phase in ("Newton trajectory", "Newton from the fixed point's states", "fixed point at 0.0001"):
        assert f"{phase}: step 3/3, t = 0.0003 s" in captured.err
    for key in ("max_rel_diff_h", "max_rel_diff_load", "t_nuc_sequential", "t_nuc_monolithic", "steps",
                "iterations_sequential", "iterations_monolithic", "wall_sequential", "wall_monolithic"):
        assert key in saved
    assert saved["steps"] == 3 and saved["t_nuc_sequential"] is None
    assert saved["max_rel_diff_h"] < 1e-6
    assert saved["iterations_sequential"] > 0 and saved["iterations_monolithic"] > 0
    # the loose fixed point is measurably further from the reference than the tight one
    loose = saved["tolerance_sweep"][0]
    assert loose["max_rel_diff_h"] > 10 * saved["max_rel_diff_h"]
    assert loose["iterations"] < saved["iterations_sequential"]
    for name in ("compare_diff.png", "convergence.png"):
        assert (tmp_path / "cmp" / name).stat().st_size > 1000
    # a second comparison into the same directory is refused before any work
    assert main(["compare", str(path), "--out", str(tmp_path / "cmp")]) == 2
    assert "--overwrite" in capsys.readouterr().err


def test_newton_and_the_fixed_point_agree_on_a_long_step_under_wetting():
    # a 50 nm film under the Hertz load with a disjoining pressure (h* = 20 nm, spinodal 30 nm):
    # the repulsive branch stiffens the film where it is thinnest, which Newton's exact
    # Jacobian sees and the fixed point's local increment operator only approximates (its
    # stiffness is floored, increments.C_FLOOR); both converge and agree (the fixed point's
    # count is production speed, not asserted)
    dis = DisjoiningPressure(0.022 * (1 - np.cos(np.radians(30))), 20e-9)
    seq, mono = soft(disjoining=dis), MonolithicFilm(soft(disjoining=dis))
    state = seq.hertz_state(0.05e-6)
    r_seq = seq.step(state, 1e-2)
    r_mono = mono.step(state, 1e-2)
    assert r_seq.converged, r_seq.message
    assert r_mono.converged, r_mono.message
    assert r_mono.iterations <= 8
    assert rel_diff(r_seq.state.h, r_mono.state.h) < 1e-5
    # the step did drain the film towards the precursor somewhere
    assert r_mono.state.h.min() < 0.9 * state.h.min()
