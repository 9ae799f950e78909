"""Film solver limits: rigid sphere (Taylor), mirror symmetry, boundary outflow, the load
balance and the Hertz start of the soft sphere."""

import numpy as np
import pytest

from elastic import reference as ref
from filmflow import reference as fref
from filmflow.coupling import CoupledFilm
from filmflow.fixedpoint import FixedPoint
from filmflow.diagnostics import center_value
from filmflow.grid import FilmGrid
from conftest import assert_film_equilibrium

ETA, R, F, H0 = 0.2646, 1e-3, 1e-3, 1e-6


def rigid(cells, symmetry="quarter", half_width=0.5e-3):
    return CoupledFilm(FilmGrid(half_width, cells, symmetry), 1e6, 0.5, R, ETA, F, rigid=True,
                       tolerance=1e-10)


def test_rigid_sphere_follows_taylor_force_law():
    # half-width^2 / (2 R h) = 320: the pressure tail cut by the open boundary is ~0.4% of F;
    # 192 cells put 5 cells across sqrt(2 R h) (grid error 1.0%, measured: 1.4% in all)
    model = rigid(192, half_width=0.8e-3)
    state = model.undeformed_state(H0)
    dt = 2e-4
    for _ in range(5):
        new = model.step(state, dt)
        assert new.converged
        rate = (new.state.apex - state.apex) / dt
        force = fref.taylor_force(ETA, R, new.state.apex, rate)
        assert force == pytest.approx(F, rel=0.02)
        # and the pressure profile along the axis (cells within sqrt(2 R h) of the apex)
        state = new.state
    r = np.hypot(model.grid.X, model.grid.Y)
    near = r < np.sqrt(2 * R * state.apex)
    exact = fref.taylor_pressure(r[near], ETA, R, state.apex, rate)
    assert np.abs(state.p[near] - exact).max() < 0.03 * exact.max()


def test_rigid_sphere_error_falls_at_second_order():
    # force error e(n) = T + C / n^2: T, the open boundary's share (p = 0 at x, y = L instead of
    # at infinity), is the same on every grid, so three grids give the order and T
    errors = []
    for cells in (64, 128, 256):
        model = rigid(cells, half_width=0.8e-3)
        state = model.undeformed_state(H0)
        new = model.step(state, 2e-4).state
        force = fref.taylor_force(ETA, R, new.apex, (new.apex - state.apex) / 2e-4)
        errors.append(force / F - 1)
    e1, e2, e3 = errors
    ratio = (e1 - e2) / (e2 - e3)   # 4 for second order (measured 4.1)
    assert 3.3 < ratio < 4.8, errors
    truncation = e3 - (e2 - e3) / (ratio - 1)
    # independent bracket: the axisymmetric film with p = 0 at radius r_b carries
    # (1 - D / h(r_b))^2 of Taylor's force, h(r) = D + r^2 / (2 R); the square of half width L
    # lies between the circles r_b = L and r_b = sqrt(2) L (measured T = 0.51%)
    def deficit(r_b):
        return 1 / (1 - H0 / (H0 + r_b**2 / (2 * R))) ** 2 - 1
    assert deficit(np.sqrt(2) * 0.8e-3) < truncation < deficit(0.8e-3), (truncation, errors)


def test_quarter_domain_matches_full_domain():
    full, quarter = rigid(32, "none"), rigid(32, "quarter")
    s_full, s_quarter = full.undeformed_state(H0), quarter.undeformed_state(H0)
    for _ in range(2):
        s_full = full.step(s_full, 1e-3).state
        s_quarter = quarter.step(s_quarter, 1e-3).state
    assert s_quarter.apex == pytest.approx(s_full.apex, rel=1e-9)
    assert np.allclose(quarter.grid.unfold(s_quarter.p), s_full.p, rtol=1e-6, atol=1e-9 * s_full.p.max())


@pytest.fixture(scope="module")
def hertz_step():
    E, nu, Rs, a = 1.365e6, 0.499, 0.56e-3, 70e-6
    Es = E / (1 - nu**2)
    force = ref.hertz_force(a, Rs, Es)
    model = CoupledFilm(FilmGrid(2.5 * a, 64, "quarter"), E, nu, Rs, ETA, force, tolerance=1e-6,
                        max_iterations=100)
    state = model.hertz_state(0.3e-6)
    result = model.step(state, 1e-4)
    return model, state, result, a


def test_soft_step_converges_and_balances_the_load(hertz_step):
    model, state, result, _ = hertz_step
    assert result.converged, result.message
    assert_film_equilibrium(model, result.state)
    assert result.state.time == pytest.approx(1e-4)
    # the film thins under the load
    assert center_value(model.grid, result.state.h) < center_value(model.grid, state.h)


def test_hertz_start_carries_the_hertz_pressure(hertz_step):
    model, state, result, a = hertz_step
    Es = model.contact_modulus
    p0 = ref.hertz_peak_pressure(a, model.sphere_radius, Es)
    r = np.hypot(model.grid.X, model.grid.Y)
    exact = ref.hertz_pressure(r, p0, a)
    for s in (state, result.state):
        assert np.abs(s.p - exact).max() < 0.03 * p0


def test_outflow_is_the_flux_through_the_open_boundary(hertz_step):
    # volume change + reported outflow = 0 to the fixed-point tolerance (the RMS residual,
    # relative to the RMS thickness, integrated over the domain); the outflow recomputed
    # independently from the face fluxes with p_f = 0 on the open faces (half-cell distance)
    model, state, result, _ = hertz_step
    g = model.grid
    dV = g.integral(result.state.h) - g.integral(state.h)
    bound = model.tolerance * np.sqrt(np.mean(state.h**2)) * g.integral(np.ones(g.shape))
    assert abs(dV + result.outflow) < bound
    # that bound (2.0e-18 m^3) exceeds |dV| (1.56e-18 m^3) and would pass with no outflow at
    # all; the balance itself closes to 0.9% of dV at tolerance 1e-6 (2.4e-5 at 1e-9), so a
    # missing outflow, or one 3% wrong, fails here
    assert abs(dV) > 0.5 * bound
    assert abs(dV + result.outflow) < 0.02 * abs(dV)
    h, p = result.state.h, result.state.p
    M = h**3 / (12 * ETA)
    # open faces of the quarter: x = L (last row) and y = L (last column); flux = M p / (dx/2)
    edge = (M[-1, :] * p[-1, :]).sum() * g.dy + (M[:, -1] * p[:, -1]).sum() * g.dx
    flux_out = g.weight * edge / (g.dx / 2) * result.dt
    assert flux_out == pytest.approx(result.outflow, rel=0.02)


def test_short_steps_change_the_film_in_proportion_to_dt(hertz_step):
    # the fixed point must not accept h = h_n for a short step: the convergence test is relative
    # to the local film thickness (a norm relative to the mean thickness, dominated by the thick
    # outer film, accepted unchanged films on a 250 um spot); for short steps the drainage at the
    # centre is linear in dt
    # (the solver tolerance must be far below the relative drop of a 1e-6 s step, ~1e-5)
    model, state, _, _ = hertz_step
    scheme = FixedPoint(model.equations, tolerance=1e-9, max_iterations=100)
    drops = []
    for dt in (1e-6, 1e-5):
        result = scheme.step(state, dt)
        assert result.converged and result.iterations > 1
        drops.append(center_value(model.grid, state.h) - center_value(model.grid, result.state.h))
    assert drops[0] > 0
    assert drops[1] / drops[0] == pytest.approx(10.0, rel=0.01)


def test_a_step_is_bitwise_reproducible_between_processes():
    """pyamg draws a random start vector for its spectral-radius estimate; filmflow.amg seeds it
    (before, the same step gave different last bits in every process)."""
    import subprocess
    import sys

    script = (
        "import hashlib\n"
        "from filmflow.paper import small_flat_case\n"
        "from filmflow.coupling import CoupledFilm\n"
        "m = CoupledFilm.from_config(small_flat_case(32))\n"
        "r = m.step(m.initial_state(), 1e-3)\n"
        "print(r.converged, hashlib.sha256(r.state.h.tobytes()).hexdigest())\n")
    outputs = {subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
               for _ in range(2)}
    assert len(outputs) == 1 and outputs.pop().startswith("True")
