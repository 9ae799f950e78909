"""Validation of the coupled soft-sphere film solver.

1. Soft limit: from an undeformed sphere 1 um above a flat substrate, fully wetting liquid, the
   film drains and the film pressure tends to the Hertz pressure, the contact radius to
   ``a = (3 F R / (4 E*))^(1/3)``; the Hertz-start squeeze against the independent ring solver.
2. Grid refinement of ``h_center(t)`` from the Hertz start (second order in space).
3. The tangential surface-velocity term: zero at nu = 1/2; at nu = 0.3 its effect on the
   central film, positive, is the ring solver's.

Paper scales kept at a small contact: E = 1.365 MPa, R = 0.56 mm, a = 70 um (p0 = 145 kPa at
nu = 0.499), eta = 0.2646 Pa s. Measured numbers and run times (loaded 2-core machine) are given
at each test.
"""

import time

import math

import numpy as np
import pytest

import elastic
from elastic import reference as ref
from filmflow import diagnostics as dg
from filmflow.coupling import CoupledFilm
from filmflow.grid import FilmGrid

E, NU, R, A, ETA = 1.365e6, 0.499, 0.56e-3, 70e-6, 0.2646
GAP = 1e-6  # initial apex gap of the undeformed start (m)
FILM = 0.3e-6  # film thickness of the Hertz start (m)


def hertz_case(poisson=NU):
    """(contact modulus, Hertz force for a = 70 um, peak pressure)."""
    Es = elastic.contact_modulus(E, poisson)
    return Es, ref.hertz_force(A, R, Es), ref.hertz_peak_pressure(A, R, Es)


def soft_model(cells, half_width, poisson=NU, tolerance=1e-6, max_iterations=100, **kw):
    _, force, _ = hertz_case(poisson)
    return CoupledFilm(FilmGrid(half_width, cells, "quarter"), E, poisson, R, ETA, force,
                       tolerance=tolerance, max_iterations=max_iterations, **kw)


def march(model, state, dt, t_end, grow=1.5, dt_min=1e-7, on_step=None):
    """Adaptive backward-Euler march to ``t_end``: x ``grow`` after a converged step, x0.5 and
    retry after a failed one (never loosening the tolerance); fails the test if dt < dt_min."""
    failures = []
    while state.time < t_end * (1 - 1e-12):
        dt = min(dt, t_end - state.time)
        res = model.step(state, dt)
        if not res.converged:
            failures.append((state.time, dt, res.message))
            dt *= 0.5
            assert dt > dt_min, f"step collapsed at t = {state.time:.3e} s: {failures[-3:]}"
            continue
        state = res.state
        if on_step is not None:
            on_step(state)
        dt *= grow
    return state, failures


def hertz_errors(model, p):
    """(max |p - p_H| / p0 over r < 0.9 a, integral |p - p_H| dA / F)."""
    g = model.grid
    _, force, p0 = hertz_case(model.poisson)
    r = np.hypot(g.X, g.Y)
    exact = ref.hertz_pressure(r, p0, A)
    inner = np.abs(p - exact)[r < 0.9 * A].max() / p0
    return inner, g.integral(np.abs(p - exact)) / force


def moment_radius(grid, p):
    """Contact radius from pressure moments, exact for the Hertz profile:
    ``(integral p dA)^2 / integral p^2 dA = 8 pi a^2 / 9``. Insensitive to the contact edge,
    where a cell-centred field cannot follow the square-root edge of the Hertz pressure."""
    return float(np.sqrt(9 * grid.integral(p) ** 2 / (8 * np.pi * grid.integral(p**2))))


# ---------------------------------------------------------------------- 1. soft (Hertz) limit
#
# Why not the max norm over the whole contact: the Hertz pressure has a square-root edge,
# p = p0 sqrt(2 (a - r)/a) near r = a, so a cell centre dx/2 inside the edge already differs by
# ~p0 sqrt(dx/a) from any smooth profile, and the finite film adds the EHL edge zone (pressure
# deficit at the thin rim of the dimple, pressure tail in the inlet) whose width shrinks only
# like (h R / a^2)^(2/3) a. Measured at 96 cells over 1.5 a: max error at the edge cells 8% of
# p0 for t = 1-14 s, not falling. The test therefore checks the pressure to 3% of p0 inside
# r < 0.9 a (pointwise), the integral error int|p - p_H| dA / F (edge included), the moment
# radius, and diagnostics.contact_radius (1% of the peak along y = 0) to 3% of a.
#
# The domain half-width 1.5 a is where the late-time film is already > 10 times the central
# film (measured h(1.5 a) ~ 2 um at h_center ~ 0.1 um) and the pressure is < 1e-4 p0: the open
# boundary p_f = 0 cuts nothing there. contact_radius needs dx well below 3% of a, because the
# pressure falls from ~10% to ~0.5% of p0 within one cell at the rim: 96 cells over 1.5 a give
# dx = a/32.

@pytest.mark.slow
def test_soft_sphere_drains_to_the_hertz_contact():
    # measured (96 cells, ~29 steps, 295 s on the loaded machine); an exploratory run at
    # t = 3.8 s: h_center = 0.097 um (from 1 um), inner error 0.8% p0, moment radius 0.996 a, contact_radius 1.026 a (1.045 a at 1.1 s,
    # 1.017 a at 5.8 s: the inlet tail shrinks as the film drains), p_center 1.004 p0
    model = soft_model(96, 1.5 * A)
    g = model.grid
    start = model.undeformed_state(GAP)
    inner0, l1_0 = hertz_errors(model, start.p)
    assert inner0 > 0.5 and l1_0 > 0.5  # the start is far from Hertz: nothing trivially true
    history = []
    state, failures = march(model, start, 1e-5, 4.0, on_step=lambda s: history.append(s))
    h_c = dg.center_value(g, state.h)
    # drained to a quasi-steady Hertz-like film: h_center below a tenth of the initial gap
    assert h_c < 0.1 * GAP, h_c
    # ... and the pressure has stopped changing: over the last step (dt ~ 1 s) the inner
    # pressure moved by < 1% of p0 (measured 0.1%)
    _, _, p0 = hertz_case()
    r = np.hypot(g.X, g.Y)
    assert np.abs(history[-1].p - history[-2].p)[r < 0.9 * A].max() < 0.01 * p0
    inner, l1 = hertz_errors(model, state.p)
    assert inner < 0.03, inner
    assert l1 < 0.05, l1  # edge zone included (see above); measured below
    assert moment_radius(g, state.p) == pytest.approx(A, rel=0.03)
    assert dg.contact_radius(g, state.p) == pytest.approx(A, rel=0.03)
    assert model.grid.integral(state.q) == pytest.approx(model.force, rel=1e-6)


def test_soft_sphere_pressure_approaches_hertz():
    # cheap version (48 cells over 1.5 a, dx = a/16; 12 steps to 0.4 s, 24 s): the pressure
    # approaches Hertz monotonically once the load has arrived at the centre (t > 10 ms).
    # Measured: int|p - p_H|/F 0.171 at 12.8 ms -> 0.077 at 0.1 s -> 0.047 at 0.4 s; inner
    # error 0.117 -> 0.086 -> 0.037; moment radius 1.065 a -> 1.000 a -> 0.993 a; h_center
    # 1.08 -> 0.56 -> 0.31 um. Bounds at 0.4 s: 6% and 5% (the edge zone is still ~a/10 wide
    # at this film thickness and only 1.6 cells resolve it); the 3% check is the slow test.
    model = soft_model(48, 1.5 * A)
    g = model.grid
    start = model.undeformed_state(GAP)
    rows = []

    def record(s):
        rows.append((s.time, *hertz_errors(model, s.p), moment_radius(g, s.p), dg.center_value(g, s.h)))

    t0 = time.perf_counter()
    state, _ = march(model, start, 1e-4, 0.4, grow=2.0, on_step=record)
    elapsed = time.perf_counter() - t0
    rows = np.array(rows)
    late = rows[rows[:, 0] > 0.01]
    assert len(late) >= 5
    # monotone approach of the integral error (the inner pointwise error lags at the rim)
    assert np.all(np.diff(late[:, 2]) < 0), late[:, 2]
    assert late[-1, 2] < 0.06, late[-1, 2]
    assert late[-1, 1] < 0.05, late[-1, 1]
    assert late[-1, 3] == pytest.approx(A, rel=0.03)
    # the film is draining (after the dimple has formed) and stays in the thin-film regime
    assert np.all(np.diff(late[:, 4]) < 0)
    assert dg.center_value(g, state.h) < 0.5 * GAP
    print(f"soft limit (cheap): {elapsed:.1f} s, rows (t, inner, l1, a_m, h_c):\n{rows}")


# The same limit by the production driver (filmflow.driver.run: error-controlled BDF2 steps),
# on the smallest grid the fixed point gets through: 48 cells over 1.6 a (dx = a/15; at 32
# cells the fixed point stalls at t ~ 1.7 s and the run gives up). The reference is Hertz from
# elastic.reference with E* = E / (1 - nu^2) written out here, not the configuration's numbers.

def squeeze_config(cells, start, gap, end, symmetry="quarter"):
    """The demo's sphere (R = 0.56 mm, F = 1.5 mN: a = 70 um, p0 = 145 kPa), no wetting,
    ``half_width`` 1.6 a."""
    from filmflow.config import Config

    return Config.from_dict({"elastomer": {"radius": R, "young": E, "poisson": NU}, "load": {"force": 1.5e-3},
                             "liquid": {"viscosity": ETA},
                             "domain": {"half_width": 112e-6, "cells": cells, "symmetry": symmetry},
                             "time": {"end": end, "start": start, "initial_gap": gap, "dt_initial": 1e-5}})


def test_soft_squeeze_reaches_the_hertz_contact_on_the_smallest_grid():
    # measured (48 cells, 93 steps, 14-17 s alone, 32 s beside another job): at 4 s contact_radius
    # 1.0268 a (falling: 1.0276 a at 2.3 s; the 96-cell run gave 1.026 a at 3.8 s and the rings
    # 1.020 a, so the 2.7% is the inlet tail of the draining film, not the grid), peak film
    # pressure 1.0033 p0, h_center 81 nm from 1 um
    from filmflow.api import model_for
    from filmflow.driver import run

    Es = E / (1 - NU**2)
    a = ref.hertz_contact_radius(1.5e-3, R, Es)
    p0 = ref.hertz_peak_pressure(a, R, Es)
    model = model_for(squeeze_config(48, "undeformed", GAP, 4.0))
    start = model.initial_state()
    g = model.grid
    r = np.hypot(g.X, g.Y)
    exact = ref.hertz_pressure(r, p0, a)
    # the start (the squeeze pressure of the undeformed sphere, 3.3 p0 at the centre) is far
    # from Hertz: nothing trivially true
    assert np.abs(start.p - exact)[r < 0.9 * a].max() > 0.5 * p0
    summary = run(model)
    assert summary.status == "completed", summary.message
    final, last = summary.final_state, summary.rows[-1]
    assert last["time"] == pytest.approx(4.0)
    assert last["h_center"] < 0.1 * GAP  # it drained
    assert last["contact_radius"] == pytest.approx(a, rel=0.03)
    assert final.p.max() == pytest.approx(p0, rel=0.03)
    assert last["p_center"] == pytest.approx(p0, rel=0.03)
    assert moment_radius(g, final.p) == pytest.approx(a, rel=0.03)


def test_hertz_start_squeeze_agrees_with_the_rings():
    """The plane code (48 cells over 1.6 a, quarter domain, the fixed point on the zero-padded
    FFT operator) against the independent ring solver (filmflow.axisymmetric: the ring-load
    kernel, Newton on the dense Jacobian, a disc of radius L) at the same ring width, for the
    squeeze from the Hertz start under 0.3 um, no wetting, to 1 s: h_center within 0.5% at
    0.01-1 s (measured <= 0.15%; it drains to 0.14 um), the contact radius within 0.5%
    (measured <= 0.09%; it shrinks from 1.13 a to 1.03 a). Rings 4x finer differ from the plane
    by <= 0.12% on h_center and <= 0.95% on the contact radius (the diagnostic's grid)."""
    from filmflow.api import model_for
    from filmflow.driver import run

    runs = {}
    for symmetry in ("quarter", "axisymmetric"):
        summary = run(model_for(squeeze_config(48, "hertz", FILM, 1.0, symmetry)))
        assert summary.status == "completed", summary.message
        runs[symmetry] = summary.rows
    times = np.array([0.01, 0.03, 0.1, 0.3, 1.0])

    def at(rows, key):
        return np.interp(times, [r["time"] for r in rows], [r[key] for r in rows])

    plane, rings = runs["quarter"], runs["axisymmetric"]
    assert at(rings, "h_center")[-1] < 0.6 * FILM  # the film did drain: agreement is not h = h0 twice
    assert np.abs(at(plane, "h_center") / at(rings, "h_center") - 1).max() < 0.005
    assert np.abs(at(plane, "contact_radius") / at(rings, "contact_radius") - 1).max() < 0.005


# ---------------------------------------------------------------------- 2. grid refinement
#
# Hertz start (0.3 um film), 2.5 a half-width, the same steps (1, 2, 4, 8 ms) at every
# resolution. Measured h_center (m):
#    32 cells: 2.994935e-7 2.984914e-7 2.965296e-7 2.927651e-7
#    64 cells: 2.994987e-7 2.985061e-7 2.965606e-7 2.928222e-7
#   128 cells: 2.995000e-7 2.985099e-7 2.965687e-7 2.928366e-7
# successive differences 5.2e-12 .. 5.7e-11 (32 -> 64) and 1.3e-12 .. 1.4e-11 (64 -> 128):
# ratio 3.8-4.0, second order. Richardson: the 32-cell h_center is off by (4/3) x 5.7e-11
# = 7.6e-11 m, 1.0% of the drained thickness h0 - h_center = 7.2e-9 m at 15 ms; 0.07% at 64.
# Stated error: 2% of the drained thickness at 32 cells (dx = a/6.4; measured 0.8-1.0% at
# 1-15 ms), 0.5% at 64.

REFINE_STEPS = (1e-3, 2e-3, 4e-3, 8e-3)


def refinement_run(cells):
    # tolerance 1e-7: 128 cells stagnate near 8e-8 at dt = 2 ms (fails at 1e-8); the
    # fixed-point error is then ~1e-7 x RMS h (20 um) = 2e-12 m, below the grid differences
    model = soft_model(cells, 2.5 * A, tolerance=1e-7, max_iterations=150)
    state = model.hertz_state(FILM)
    out = []
    # the same time grid on every mesh, in sub-steps of at most 1 ms (the distributive fixed
    # point did not converge the single 8 ms step from 7 ms at 128 cells)
    for dt in REFINE_STEPS:
        n = math.ceil(dt / 1e-3 - 1e-9)
        for _ in range(n):
            res = model.step(state, dt / n)
            assert res.converged, (cells, state.time, dt / n, res.message)
            state = res.state
        out.append(dg.center_value(model.grid, state.h))
    return np.array(out)


@pytest.fixture(scope="module")
def refinement_32_64():
    return refinement_run(32), refinement_run(64)


def test_grid_refinement_of_h_center(refinement_32_64):
    coarse, fine = refinement_32_64
    drained = FILM - fine
    assert np.all(drained > 0)
    diff = np.abs(fine - coarse)
    # stated error: 2% of the drained thickness (measured 0.8-1.0%, see above)
    assert np.all(diff < 0.02 * drained), diff / drained
    # and the difference is not zero: the grid does enter (else the test would be vacuous)
    assert np.all(diff > 1e-4 * drained)
    print('refinement', coarse, fine, diff / drained)


@pytest.mark.slow
def test_grid_refinement_is_second_order(refinement_32_64):
    # 128 cells: ~60 s alone (160 s with the 32/64 runs on the loaded machine)
    coarse, fine = refinement_32_64
    finest = refinement_run(128)
    d1, d2 = np.abs(fine - coarse), np.abs(finest - fine)
    # second order gives 4 (measured 3.8-4.0); > 3 leaves room for the square-root edge
    assert np.all(d1 / d2 > 3.0), d1 / d2
    assert np.all(d2 < 0.005 * (FILM - finest))


# ---------------------------------------------------------------------- 3. surface velocity

def test_tangential_displacement_vanishes_at_half():
    model = soft_model(32, 2.5 * A, poisson=0.5)
    assert model.surface_velocity is False
    q = model.hertz_state(FILM).q
    ux, uy = model.tangential_displacement(q)
    assert np.abs(ux).max() == 0.0 and np.abs(uy).max() == 0.0
    # at nu = 0.499 the term is kept (tiny, but not switched off)
    assert soft_model(32, 2.5 * A, poisson=0.499).surface_velocity is True


def flat_punch_march(model, steps=8):
    """The undeformed film h = D + g0 + GAP held by the elastomer as a flat punch, marched by the
    fixed steps 1e-4 x 1.5^k (k < steps, to 4.9 ms): the traction moves from the domain edge to
    the centre, and the surface strain with it. Returns (start, end state)."""
    start = state = model.state_from_thickness(model.g0 + GAP, 0.0)
    for k in range(steps):
        res = model.step(state, 1e-4 * 1.5**k)
        assert res.converged, (state.time, res.message)
        state = res.state
    return start, state


def test_reassemblies_without_stiff_cells_keep_the_anderson_history():
    # the flat-punch start reassembles the increment operators within its first step; no cell
    # is stiff (no wetting), so the mixing keeps its history (restarted at every reassembly,
    # this step stalled at nu = 0.3: contraction 0.93, residual 0.1 after 12 iterations)
    model = soft_model(32, 2.5 * A, poisson=0.3, tolerance=1e-8, max_iterations=150)
    res = model.step(model.state_from_thickness(model.g0 + GAP, 0.0), 1e-4)
    stats = model.scheme.last_stats
    assert res.converged, res.message
    assert stats["assemblies"] > 1 and stats["restarts"] == 0, stats["assemblies"]


def test_surface_velocity_term_at_nu_03():
    """Flat-punch start, to 4.9 ms (the load concentrates at the centre: p_c -> 0.8 p0), with
    and without the tangential surface-velocity term, on the plane and on the independent ring
    solver (filmflow.axisymmetric: its own radial-displacement kernel, Johnson 3.41b on rings,
    and its own face interpolation of h v_e / 2) at the same ring width.

    The elastomer surface moves radially inward as the traction builds (Johnson 3.41:
    u_r = -(1 - 2nu)(1 + nu) p r / (2 E) under a uniform disc load), so v_e converges on the
    centre and the term -div(h v_e / 2) carries liquid in: with the term, h_center is larger.
    The plane's change d_sv is the rings' within 3% (measured: plane 2.979e-8 m, rings 3.004e-8
    m, ratio 0.991; rings 4x finer 3.108e-8 m, the grid error of both at dx = a/6.4).
    v_e 5% too large or 3% too small on the plane fails it (3% too large passes). 32 cells, ~9 s
    for the four runs.
    """
    from filmflow.axisymmetric import AxisymmetricFilm, AxisymmetricGrid

    nu = 0.3
    _, force, p0 = hertz_case(nu)
    d_sv, centre_w, centre_p = {}, {}, {}
    for kind in ("plane", "rings"):
        hc = {}
        for sv in (True, False):
            if kind == "plane":
                model = soft_model(32, 2.5 * A, poisson=nu, tolerance=1e-8, max_iterations=150,
                                   surface_velocity=sv)
                centre = lambda f, m=model: dg.center_value(m.grid, f)
            else:
                model = AxisymmetricFilm(AxisymmetricGrid(2.5 * A, 16), E, nu, R, ETA, force,
                                         surface_velocity=sv, tolerance=1e-10, max_iterations=50)
                centre = lambda f: f[0]
            assert model.surface_velocity is sv
            start, end = flat_punch_march(model)
            hc[sv] = centre(end.h)
            centre_w[kind, sv] = (centre(start.w), centre(end.w))
            centre_p[kind, sv] = centre(end.p)
        d_sv[kind] = hc[True] - hc[False]
    assert centre_p["plane", True] > 0.5 * p0  # the load has arrived at the centre
    assert d_sv["plane"] > 0, d_sv  # inward surface motion thickens the central film
    assert d_sv["plane"] == pytest.approx(d_sv["rings"], rel=0.03), d_sv
    # much smaller than the normal elastic motion of the surface at the centre
    w0, w1 = centre_w["plane", False]
    assert d_sv["plane"] < 0.05 * abs(w1 - w0), (d_sv, w1 - w0)
    print(f"surface velocity: d_sv {d_sv}, dw {w1 - w0:.3e}")
