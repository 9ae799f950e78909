"""The production step (filmflow.fixedpoint) and its failure modes: every linear solve is
checked, a diverging iteration stops early, the accepted state lies within the tolerance of
the step's solution (the same step converged 1e4 times tighter), the rigid apex stays above
the substrate, and the undeformed start is a consistent state."""


import numpy as np
import pytest

import elastic
from elastic import reference as ref
from filmflow.coupling import CoupledFilm, ResolutionWarning
from filmflow.fixedpoint import FixedPoint
from filmflow.grid import FilmGrid

ETA = 0.2646
E, NU, RS, A = 1.365e6, 0.499, 0.56e-3, 70e-6
FORCE = ref.hertz_force(A, RS, E / (1 - NU**2))


def soft(cells=64, **kw):
    return CoupledFilm(FilmGrid(2.5 * A, cells, "quarter"), E, NU, RS, ETA, FORCE, **kw)


def test_a_linear_solve_that_misses_its_tolerance_rejects_the_step():
    model = soft()
    state = model.hertz_state(0.3e-6)
    model.scheme.linear.rtol, model.scheme.linear.maxiter = 1e-12, 2
    result = model.step(state, 1e-3)
    assert not result.converged and "GMRES" in result.message and "did not reach" in result.message


def test_a_failed_traction_form_solve_falls_back_to_the_film_form():
    # the distributive increment's traction-form GMRES made to fail: the film form, which
    # does not use it, does the step
    model = soft()
    state = model.hertz_state(0.3e-6)
    scheme = model.scheme
    scheme.linear_q.rtol, scheme.linear_q.maxiter = 1e-12, 2
    result = scheme.step(state, 1e-3)
    assert result.converged and scheme.last_stats.get("fallback") and not scheme.last_stats["distributive"]


def test_a_stalled_step_is_returned_without_the_film_form_fallback():
    # an iteration that runs out of iterations is a stall: the step is rejected after the
    # distributive attempt alone (the fallback would double the iterations spent)
    model = soft()
    state = model.hertz_state(0.3e-6)
    scheme = FixedPoint(model.equations, tolerance=1e-12, max_iterations=3)
    result = scheme.step(state, 1e-3)
    assert not result.converged and result.stalled and result.iterations == 3
    assert "fallback" not in scheme.last_stats and scheme.last_stats["distributive"]


def test_a_stall_within_stall_accept_of_the_tolerance_returns_its_best_iterate_converged():
    # the fixed point at its attainable precision, just above its tolerance: the iterations of a
    # step (they do not depend on the tolerance, only where they stop) cut off at n, with the
    # tolerance half of what iterate n meets. Accepted (STALL_ACCEPT = 3), not rejected: a
    # rejection would halve the step for an error a third of what the step may have
    from filmflow.fixedpoint import STALL_ACCEPT

    model = soft()
    state, dt = model.hertz_state(0.3e-6), 2e-3
    probe = FixedPoint(model.equations, tolerance=1e-12, max_iterations=40)
    probe.step(state, dt)
    # the smallest tolerance at which each iterate passes every test of FixedPoint._iterate
    met = [max(change, big / probe.max_norm_factor, guard / probe.residual_factor,
               largest / (probe.max_norm_factor * probe.residual_factor))
           for _, guard, largest, change, big in probe.last_stats["trace"]]
    n = next(i for i, m in enumerate(met) if m < 1e-6) + 1
    tol = met[n - 1] / 2
    assert n >= 3 and min(met[:n - 1]) > tol  # no earlier iterate converges
    results = {accept: FixedPoint(model.equations, tolerance=tol, max_iterations=n, stall_accept=accept).step(state, dt)
               for accept in (STALL_ACCEPT, 1.0)}
    ok, off = results[STALL_ACCEPT], results[1.0]
    assert STALL_ACCEPT == 3.0
    assert ok.converged and ok.stalled and ok.iterations == n and "after a stall" in ok.message
    assert not off.converged and off.stalled and off.iterations == n
    # the state returned carries the load and meets the residual test to 3x the tolerance,
    # recomputed from its fields
    e, new = model.equations, ok.state
    h, _ = e.thickness(new.q, new.apex)
    np.testing.assert_allclose(h, new.h, rtol=1e-12)
    r, _ = e.residual(new.h, new.p, new.q, state.h, e.tangential_displacement(state.q), dt)
    assert np.sqrt(np.mean((r * dt / new.h) ** 2)) < STALL_ACCEPT * probe.residual_factor * tol
    assert abs(e.load_error(new.q)) < 1e-9 and np.isfinite(ok.outflow)


def test_the_crossover_wavenumber_is_where_a_mode_relaxes_by_half_in_one_step():
    # a uniform film h over the half-space, linearised backward Euler: a thickness mode of
    # wavenumber k keeps 1 / (1 + dt M k^2 K(k)) of itself in one step, K(k) the elastic
    # stiffness of the mode, here from the periodic operator's traction of cos(k x)
    from filmflow.equations import mobility as film_mobility
    from filmflow.increments import crossover_wavenumber

    def crossover(h, dt):
        return crossover_wavenumber(film_mobility(h, ETA), dt, soft().contact_modulus)

    h, dt, waves = 80e-9, 3e-3, 5
    kc = crossover(h, dt)
    n, length = 64, 2 * np.pi * waves / kc
    op = elastic.PeriodicHalfSpace((n, n), (length, length), E, NU)
    x = (np.arange(n) + 0.5) * length / n
    mode = np.cos(kc * x)[:, None] * np.ones(n)
    stiffness = float(np.sum(op.traction(mode) * mode) / np.sum(mode * mode))
    mobility = h**3 / (12 * ETA)
    assert 1 / (1 + dt * mobility * kc**2 * stiffness) == pytest.approx(0.5, rel=1e-9)
    # a thicker film crosses over at longer waves, as M^(-1/3)
    assert crossover(2 * h, dt) == pytest.approx(kc / 2, rel=1e-12)


@pytest.mark.parametrize("cells", [64, 128, 256])
def test_accepted_state_lies_within_the_tolerance_of_the_steps_solution(cells):
    # the fixed point stops on the change of h (the residual only guards, at residual_factor
    # times the tolerance, averaged over patches: 2 x 2 cells at 256^2): the state it accepts
    # must be as near the step's solution, found by the same step converged 1e4 times tighter,
    # as the tolerance says, on every grid
    state = soft(cells).hertz_state(0.3e-6)
    loose_model = soft(cells, tolerance=1e-5)
    loose = loose_model.step(state, 5e-3)
    tight = soft(cells, tolerance=1e-9).step(state, 5e-3)
    assert loose.converged and tight.converged
    error = (loose.state.h - tight.state.h) / tight.state.h
    assert np.sqrt(np.mean(error**2)) < 1e-5
    assert np.abs(error).max() < 100 * 1e-5
    # the accepted state is one state: its h is the film of its own traction and apex, and
    # its traction carries the load
    e, new = loose_model.equations, loose.state
    h, _ = e.thickness(new.q, new.apex)
    np.testing.assert_allclose(h, new.h, rtol=1e-12)
    assert abs(e.load_error(new.q)) < 1e-9


def test_patch_means_are_the_mass_balance_of_each_patch():
    # the guard's patch mean: the integral of a field over each patch (narrower last patches
    # included) divided by its area, so the patches' sums add up to the whole field's
    from filmflow.fixedpoint import patch_means

    rng = np.random.default_rng(3)
    a = rng.normal(size=(10, 7))
    m = patch_means(a, 4)
    assert m.shape == (3, 2)
    assert m[0, 0] == pytest.approx(a[:4, :4].mean()) and m[2, 1] == pytest.approx(a[8:, 4:].mean())
    counts = np.outer([4, 4, 2], [4, 3])
    assert np.sum(m * counts) == pytest.approx(a.sum())
    assert patch_means(a, 1) is a
    # a checkerboard (the grid-scale mode) averages out, a uniform field does not
    board = np.indices((8, 8)).sum(axis=0) % 2 * 2.0 - 1.0
    np.testing.assert_allclose(patch_means(board, 2), 0.0, atol=1e-15)
    np.testing.assert_allclose(patch_means(np.full((8, 8), 3.0), 2), 3.0)


def test_patch_balance_is_the_missing_volume_over_the_liquid_volume_of_each_patch():
    # the guard: over each patch, the volume the mass balance misses (sum of R dt) over the
    # volume of liquid (sum of h); a thin cell weighs by its volume, not by its relative residual
    from filmflow.fixedpoint import patch_balance

    rng = np.random.default_rng(4)
    h = rng.uniform(0.05, 2.0, size=(8, 8))
    r_dt = rng.normal(size=(8, 8)) * h * 1e-3
    b = patch_balance(r_dt, h, 4)
    assert b[1, 0] == pytest.approx(r_dt[4:, :4].sum() / h[4:, :4].sum())
    np.testing.assert_allclose(patch_balance(r_dt, h, 1), r_dt / h)
    # one dry cell (h = 1e-3 of its neighbours) with a relative residual of 1 in a patch whose
    # wet cells balance exactly: the cell mean would read 1/16, the balance ~1e-3/16
    h, r_dt = np.ones((4, 4)), np.zeros((4, 4))
    h[0, 0], r_dt[0, 0] = 1e-3, 1e-3
    assert patch_balance(r_dt, h, 4)[0, 0] == pytest.approx(1e-3 / (15 + 1e-3))


def test_a_diverging_fixed_point_stops_early():
    # a plain fixed point (no mixing) with the film-form increment only, on a long step:
    # it diverges, and must say so long before max_iterations
    model = soft()
    state = model.hertz_state(0.3e-6)
    scheme = FixedPoint(model.equations, tolerance=1e-8, max_iterations=200, anderson_depth=0, backtrack_growth=np.inf,
                        distributive=False)
    result = scheme.step(state, 1.0)
    assert not result.converged and result.iterations < 60
    assert "diverged" in result.message or "stalls" in result.message


def test_undeformed_start_is_consistent_and_has_no_flat_punch_edge():
    model = soft()
    s = model.undeformed_state(2e-6)
    e = model.equations
    h, _ = e.thickness(s.q, s.apex)
    np.testing.assert_allclose(h, s.h, rtol=1e-12)
    assert abs(e.load_error(s.q)) < 1e-9
    # the squeeze pressure peaks at the apex and vanishes at the open boundary (the flat
    # punch of the undeformed h carried the load with a corner traction 18x the centre's)
    assert s.p[0, 0] == pytest.approx(s.p.max())
    assert abs(s.p[-1, -1]) < 0.05 * s.p[0, 0]


def test_rigid_apex_never_goes_below_the_substrate():
    # the rigid sphere 1 um above the substrate, 1 mN, 64 cells over 0.5 mm. Steps up to 30 ms
    # converge to an apex above the substrate that falls with the step (measured 826, 311, 110
    # nm at 1, 10, 30 ms; the Taylor law's backward Euler gives 833, 333, 143 nm). Longer steps
    # have no solution above it on this grid: the cell-centre gaps keep the discrete flow
    # resistance finite as D -> 0, so D_new = D - dt F / Phi(D_new) has no positive root once
    # dt F / Phi(0) > D (the contact zone sqrt(2 R D) is then below one cell); the step is
    # refused and says why instead of returning an apex below the substrate.
    model = CoupledFilm(FilmGrid(0.5e-3, 64, "quarter"), 1e6, 0.5, 1e-3, ETA, 1e-3, rigid=True, tolerance=1e-8)
    state = model.undeformed_state(1e-6)
    apexes = []
    for dt in (1e-3, 1e-2, 3e-2):
        result = model.step(state, dt)
        assert result.converged, (dt, result.message)
        apexes.append(result.state.apex)
    assert 0 < apexes[2] < apexes[1] < apexes[0] < state.apex, apexes
    for dt in (1e-1, 1.0, 10.0):
        result = model.step(state, dt)
        assert not result.converged, (dt, result.state.apex)
        assert "reached the substrate" in result.message, result.message


def test_rigid_contact_zone_below_a_few_cells_warns():
    model = CoupledFilm(FilmGrid(0.5e-3, 32, "quarter"), 1e6, 0.5, 1e-3, ETA, 1e-3, rigid=True, tolerance=1e-8)
    state = model.undeformed_state(20e-9)  # sqrt(2 R D) = 6 um against dx = 31 um
    with pytest.warns(ResolutionWarning, match="contact zone"):
        model.step(state, 1e-6)


def test_the_unit_traction_of_a_disc_support_is_sneddons_flat_punch():
    """FilmEquations.support_unit_traction (which keeps the load in the distributive increment)
    on a disc: zero off the disc, a unit displacement on it, and Sneddon's punch load
    P = 2 E* c per unit indentation (c the radius of the disc's area; 0.58% low at 20 cells
    across the radius, 1.15% at 10: first order in the disc's staircase edge)."""
    model = soft(cells=128)
    e, g = model.equations, model.grid
    disc = np.hypot(g.X, g.Y) < 20 * g.dx
    u = e.support_unit_traction(disc, rtol=1e-10)
    assert np.all(u[~disc] == 0.0)
    assert np.max(np.abs(e.compliance(u)[disc] - 1.0)) < 1e-7
    c = np.sqrt(g.integral(disc.astype(float)) / np.pi)
    assert g.integral(u) == pytest.approx(ref.sneddon_punch_force(1.0, c, e.contact_modulus), rel=0.01)


def test_the_traction_of_a_paraboloidal_displacement_on_a_disc_is_hertzs_pressure():
    """FilmEquations.support_traction (which holds the stiff cells in the distributive
    increment) on a disc of radius c given Hertz's displacement there, pi p0 (2c^2 - r^2) /
    (4 c E*): zero off the disc, Hertz's pressure p0 sqrt(1 - r^2/c^2) on it. At 10 and 20 cells
    across the radius the load is 5.4e-4 and 1.2e-4 off Hertz's 2 pi c^2 p0 / 3 (second order;
    the bounds are 4-8x the measured errors), the inner half's pressure 9e-4 and 2.2e-4 of p0."""
    model = soft(cells=128)
    e, g = model.equations, model.grid
    r = np.hypot(g.X, g.Y)
    errors = []
    for n, bound in ((10, 4e-3), (20, 1e-3)):
        disc = r < n * g.dx
        c = np.sqrt(g.integral(disc.astype(float)) / np.pi)
        t = e.support_traction(disc, ref.hertz_displacement(r, 1e5, c, e.contact_modulus), rtol=1e-10)
        assert np.all(t[~disc] == 0.0)
        errors.append(abs(g.integral(t) / (2 * np.pi * c**2 * 1e5 / 3) - 1))
        inner = r < 0.5 * c
        assert np.max(np.abs(t[inner] - ref.hertz_pressure(r[inner], 1e5, c))) < bound * 1e5
        assert errors[-1] < bound
    assert errors[0] / errors[1] > 3.0


@pytest.mark.parametrize("depth", [12, 3])
def test_anderson_mixing_solves_a_linear_fixed_point(depth):
    # x = A x + b, A nonsymmetric with spectral radius 0.9: the plain iteration gains a factor
    # 0.9 per step. Anderson mixing with a depth beyond the dimension is GMRES on (I - A) (Walker
    # and Ni 2011) and reaches the solution within n + 1 iterations; with a shallow depth (its
    # oldest differences overwritten) it still converges far faster than the plain iteration
    from filmflow.fixedpoint import Anderson

    n = 10
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = Q @ np.diag(np.linspace(-0.9, 0.9, n)) @ Q.T + 0.05 * np.triu(rng.standard_normal((n, n)), 1)
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    b = rng.standard_normal(n)
    exact = np.linalg.solve(np.eye(n) - A, b)
    mixer, x = Anderson(depth), np.zeros(n)
    for _ in range(n + 2 if depth > n else 40):
        f = A @ x + b - x
        x = mixer(x, f, f)
    error = np.linalg.norm(x - exact) / np.linalg.norm(exact)
    plain = 0.9 ** (40 if depth <= n else n + 2)  # the plain iteration's rate
    assert error < (1e-10 if depth > n else 1e-3 * plain)


@pytest.mark.parametrize("operator", ["free", "periodic"])
def test_carrying_the_load_restores_the_load_and_keeps_the_film(operator):
    # a traction 1% off the load (as a predictor's extrapolation leaves it, amplified): the
    # correction trades apex height for the unit traction (free) or adds a uniform traction
    # (periodic), so the load becomes F and the film h = g0 + D + G q does not move
    model = soft(cells=32, operator=operator)
    e = model.equations
    state = model.hertz_state(0.3e-6)
    q_off = 1.01 * state.q
    q, apex = e.carrying_the_load(q_off, state.apex)
    assert abs(e.load_error(q_off)) > 5e-3
    assert abs(e.load_error(q)) < 1e-12
    h_off, _ = e.thickness(q_off, state.apex)
    h, _ = e.thickness(q, apex)
    assert np.abs(h / h_off - 1).max() < 1e-9
