"""Disjoining pressure: the energy balance that defines it, its zero and extremum, and the
linear stability of a flat film under the elastic half-space."""

import math

import numpy as np
import pytest
import scipy.integrate

from filmflow.reference import band_growth_rate
from filmflow.wetting import (DisjoiningPressure, contact_angle_field, fastest_growth_rate, packet_growth_rate,
                              spreading_energy)


@pytest.mark.parametrize("n, m", [(3, 2), (9, 3), (4.5, 1.5)])
def test_pi_integrates_to_minus_w(n, m):
    pi = DisjoiningPressure(adhesion_energy=2.95e-3, precursor=20e-9, n=n, m=m)
    # substitute h = h*/s: integral_0^1 Pi(h*/s) h*/s^2 ds, smooth on [0, 1]
    value, _ = scipy.integrate.quad(lambda s: pi.pressure(pi.precursor / s) * pi.precursor / s**2, 1e-12, 1.0)
    assert value == pytest.approx(-2.95e-3, rel=1e-8)


def test_zero_at_precursor_and_extremum_at_spinodal():
    pi = DisjoiningPressure(3e-3, 10e-9, 3, 2)
    assert pi.pressure(10e-9) == pytest.approx(0.0, abs=1e-9 * pi.amplitude)
    assert pi.pressure(5e-9) > 0 > pi.pressure(20e-9)
    hs = pi.spinodal_thickness
    assert hs == pytest.approx(10e-9 * 1.5)
    assert abs(pi.derivative(hs)) < 1e-12 * pi.amplitude / hs
    eps = 1e-3 * hs
    assert pi.derivative(hs + eps) > 0 > pi.derivative(hs - eps)
    # derivative against a central difference
    h = 37e-9
    fd = (pi.pressure(h * (1 + 1e-6)) - pi.pressure(h * (1 - 1e-6))) / (2e-6 * h)
    assert pi.derivative(h) == pytest.approx(fd, rel=1e-6)


def test_spreading_energy_of_the_paper_liquid():
    # gamma_L = 22 mN/m, theta = 30 deg (docs/model.md section 3)
    assert spreading_energy(30.0, 0.022) == pytest.approx(2.947e-3, rel=1e-3)


def test_linear_stability_cutoff():
    pi = DisjoiningPressure(2.95e-3, 20e-9, 3, 2)
    h0, eta, es = 40e-9, 0.2646, 1.82e6
    k_c = 2 * pi.derivative(h0) / es
    assert k_c > 0
    sigma = pi.growth_rate(np.array([0.5 * k_c, k_c, 2 * k_c]), h0, eta, es)
    assert sigma[0] > 0 and sigma[1] == pytest.approx(0.0, abs=1e-12 * abs(sigma[0])) and sigma[2] < 0
    # below the spinodal thickness every mode decays
    assert (pi.growth_rate(np.logspace(3, 7, 9), 0.9 * pi.spinodal_thickness, eta, es) < 0).all()


def test_fastest_growth_rate_is_the_maximum_of_the_dispersion_relation():
    # the closed form 16 M Pi'^3 / (27 E*^2) at k* = 4 Pi' / (3 E*) against the linear growth
    # rate maximised over a fine grid of wavenumbers, below and at the grid's cut-off
    pi = DisjoiningPressure(22e-3, 50e-9, 4, 3)
    eta, es = 0.2646, 1.82e6
    h = np.array([60e-9, 80e-9, 140e-9, 300e-9])
    assert h[0] < pi.spinodal_thickness < h[1]
    mobility = h**3 / (12 * eta)
    k = np.linspace(0.0, 2e7, 400001)  # holds the cut-off 2e6 itself
    for k_max in (np.inf, 2e6):
        got = fastest_growth_rate(pi.derivative(h), mobility, es, k_max)
        kk = k[k <= k_max]
        best = np.array([pi.growth_rate(kk, hi, eta, es).max() for hi in h])
        assert got[0] == 0.0 and best[0] <= 0  # below the spinodal no mode grows
        np.testing.assert_allclose(got[1:], best[1:], rtol=1e-6)
    # the cut-off binds on the 80 nm film (k* = 4 Pi'/(3 E*) = 2.6e6 > 2e6) and lowers its rate
    assert 4 * pi.derivative(80e-9) / (3 * es) > 2e6
    assert fastest_growth_rate(pi.derivative(80e-9), mobility[1], es, 2e6) < fastest_growth_rate(
        pi.derivative(80e-9), mobility[1], es, np.inf)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=2, m=3), "n > m > 1"),
    (dict(n=3, m=1), "n > m > 1"),
    (dict(precursor=0.0), "precursor"),
    (dict(adhesion_energy=-1.0), "adhesion_energy"),
])
def test_bad_parameters(kwargs, match):
    args = dict(adhesion_energy=3e-3, precursor=20e-9, n=3, m=2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        DisjoiningPressure(**args)
    with pytest.raises(ValueError, match="contact_angle"):
        spreading_energy(180.0, 0.022)
    assert math.isfinite(spreading_energy(179.0, 0.022))


def test_config_wires_the_disjoining_pressure_into_the_model():
    from filmflow.config import Config
    from filmflow.coupling import CoupledFilm

    cfg = Config.from_dict({"wetting": {"enabled": True, "precursor": 20e-9},
                            "domain": {"cells": 16, "symmetry": "quarter"}})
    model = CoupledFilm.from_config(cfg)
    assert model.disjoining.adhesion_energy == pytest.approx(cfg.wetting.spreading_energy)
    state = model.initial_state()
    # the traction on the elastomer is the film pressure plus Pi
    assert np.allclose(state.q, state.p + model.disjoining.pressure(state.h))


def test_defect_is_a_disc_of_larger_adhesion_with_a_smooth_edge():
    from filmflow.config import Config
    from filmflow.coupling import CoupledFilm

    cfg = Config.from_dict({"wetting": {"enabled": True, "precursor": 20e-9},
                            "defect": {"enabled": True, "radius": 20e-6, "edge_width": 10e-6,
                                       "contact_angle": 60.0},
                            "domain": {"cells": 64, "symmetry": "quarter"}})
    model = CoupledFilm.from_config(cfg)
    w = model.disjoining.adhesion_energy
    r = np.hypot(model.grid.X, model.grid.Y)
    w_d = 0.022 * (1 - math.cos(math.radians(60.0)))
    assert np.allclose(w[r < 15e-6], w_d) and np.allclose(w[r > 25e-6], cfg.wetting.spreading_energy)
    # the edge is monotone in r and half way at the nominal radius
    order = np.argsort(r.ravel())
    assert (np.diff(w.ravel()[order]) <= 1e-15).all()
    half = np.interp(20e-6, r.ravel()[order], w.ravel()[order])
    assert half == pytest.approx(0.5 * (w_d + cfg.wetting.spreading_energy), rel=0.02)


def test_contact_angle_field_has_the_requested_statistics():
    n, L, ell = 256, 400e-6, 8e-6
    x = (np.arange(n) + 0.5 - n / 2) * L / n
    X, Y = np.meshgrid(x, x, indexing="ij")
    theta = contact_angle_field(X, Y, 30.0, 3.0, ell, seed=4)
    assert theta.mean() == pytest.approx(30.0, abs=0.1) and theta.std() == pytest.approx(3.0, rel=1e-6)
    # Gaussian correlation exp(-r^2 / l^2): e^-1 at one correlation length, averaged over the field
    d = theta - theta.mean()
    shift = int(round(ell / (L / n)))
    corr = np.mean(d * np.roll(d, shift, axis=0)) / d.var()
    assert corr == pytest.approx(math.exp(-1), abs=0.05)
    same = contact_angle_field(X, Y, 30.0, 3.0, ell, seed=4)
    assert np.array_equal(theta, same) and not np.array_equal(theta, contact_angle_field(X, Y, 30.0, 3.0, ell, 5))


@pytest.mark.parametrize("changes, match", [
    ({"wetting": {"enabled": True, "precursor": 0.3e-6}, "time": {"initial_gap": 1e-6}, "substrate": {"period": 25e-6, "rows": 4},
      "domain": {"cells": 560}},
     "comparable with substrate.pillar_height"),
    ({"wetting": {"enabled": True, "precursor": 0.5e-6}}, "must exceed wetting.precursor"),
    ({"wetting": {"enabled": True, "exponents": [2, 3]}}, "n > m > 1"),
    ({"wetting": {"enabled": True, "contact_angle": 180.0}}, "wetting.contact_angle"),
    ({"wetting": {"enabled": True, "contact_angle": 0.0}}, "wetting.contact_angle"),
    ({"wetting": {"enabled": True}, "defect": {"enabled": True, "contact_angle": 200.0}}, "defect.contact_angle"),
    ({"wetting": {"enabled": True}, "defect": {"enabled": True, "x": 1e-3}}, "defect lies outside the domain"),
    ({"defect": {"enabled": True}}, "needs wetting.enabled"),
    ({"wetting": {"enabled": True}, "defect": {"enabled": True, "x": 5e-6},
      "domain": {"symmetry": "quarter"}}, "mirror symmetry"),
    ({"substrate": {"period": 25e-6, "rows": 4, "jitter_position": 1e-6}, "domain": {"cells": 560,
      "symmetry": "quarter"}}, "mirror symmetry"),
    ({"substrate": {"period": 25e-6, "rows": 4, "jitter_radius": 8e-6}, "domain": {"cells": 560}}, "overlap"),
    ({"substrate": {"period": 25e-6, "rows": 4, "jitter_height": 2e-6}, "domain": {"cells": 560}},
     "jitter_height"),
])
def test_bad_wetting_input_is_refused_by_name(changes, match):
    from filmflow.config import Config

    with pytest.raises(ValueError, match=match):
        Config.from_dict(changes)


def test_unresolved_contact_line_zone_warns():
    from filmflow.config import Config
    from filmflow.coupling import CoupledFilm, ResolutionWarning

    coarse = Config.from_dict({"wetting": {"enabled": True, "precursor": 20e-9},
                               "domain": {"cells": 16, "symmetry": "quarter"}})
    # E* h*^2 / W = 0.25 um against dx = 22 um
    assert len(coarse.warnings()) == 1 and "E* h*^2 / W" in coarse.warnings()[0]
    with pytest.warns(ResolutionWarning, match="contact-line zone"):
        CoupledFilm.from_config(coarse)
    fine = coarse.updated({"wetting": {"precursor": 0.2e-6}, "time": {"initial_gap": 0.5e-6},
                           "domain": {"cells": 128}})
    # 0.2 um: zone 25 um over 2.7 um cells
    assert fine.warnings() == []


def test_jittered_array_is_seeded_bounded_and_perfect_without_jitter():
    from elastic import topography as topo

    perfect = topo.square_array_centres(20e-6, 6)
    c, r, h = topo.jittered_square_array(20e-6, 6, 3.5e-6, 1e-6, 2e-6, 0.5e-6, 0.2e-6, seed=3)
    assert np.abs(c - perfect).max() <= 2e-6 and np.abs(c - perfect).max() > 1e-6
    assert np.abs(r - 3.5e-6).max() <= 0.5e-6 and np.abs(h - 1e-6).max() <= 0.2e-6
    c2, r2, h2 = topo.jittered_square_array(20e-6, 6, 3.5e-6, 1e-6, 2e-6, 0.5e-6, 0.2e-6, seed=3)
    assert np.array_equal(c, c2) and np.array_equal(r, r2) and np.array_equal(h, h2)
    c0, r0, h0 = topo.jittered_square_array(20e-6, 6, 3.5e-6, 1e-6)
    assert np.array_equal(c0, perfect) and (r0 == 3.5e-6).all() and (h0 == 1e-6).all()


@pytest.mark.parametrize("h0", [40e-9, 25e-9])
def test_flat_film_mode_grows_at_the_linear_stability_rate(h0):
    """A flat film under a flat elastomer (R = inf, periodic half-space, load = Pi(h0) x area so
    that p_f = 0) with a small mode sin(kx) sin(ky), k = pi/L (zero on the open boundary):
    thicker than the spinodal (30 nm here) it grows, thinner it decays, each step by the
    backward-Euler factor 1 / (1 - sigma dt) of the linear rate sigma(|k|)."""
    import elastic
    from filmflow.coupling import CoupledFilm
    from filmflow.grid import FilmGrid

    eta, young, poisson = 0.2646, 1.365e6, 0.5
    pi = DisjoiningPressure(2.95e-3, 20e-9)
    half = 10e-6
    grid = FilmGrid(half, 32, "none")
    load = float(pi.pressure(h0)) * (2 * half) ** 2
    model = CoupledFilm(grid, young, poisson, np.inf, eta, load, operator="periodic", disjoining=pi,
                        tolerance=1e-9, max_iterations=100)
    k = np.pi / half
    mode = np.sin(k * grid.X) * np.sin(k * grid.Y)
    state = model.state_from_thickness(h0 * (1 + 1e-4 * mode), 0.0)
    sigma = float(pi.growth_rate(np.sqrt(2) * k, h0, eta, elastic.contact_modulus(young, poisson)))
    assert (sigma > 0) == (h0 > pi.spinodal_thickness)
    dt, steps = 0.05 / abs(sigma), 6
    amplitude = np.sum((state.h - h0) * mode)
    for _ in range(steps):
        result = model.step(state, dt)
        assert result.converged, result.message
        state = result.state
    factor = np.sum((state.h - h0) * mode) / amplitude
    # the 0.1% left is the grid's second-order Laplacian, (k dx)^2 / 12 = 8e-4
    assert factor == pytest.approx((1 - sigma * dt) ** -steps, rel=2e-3)


def test_imperfect_substrate_reaches_the_model():
    from filmflow.config import Config
    from filmflow.coupling import CoupledFilm, ResolutionWarning

    base = {"substrate": {"period": 25e-6, "rows": 4, "edge_width": 5e-6},
            "domain": {"half_width": 60e-6, "cells": 96},
            "elastomer": {"radius": 0.28e-3}, "load": {"force": 3.7e-4},
            "wetting": {"enabled": True, "precursor": 50e-9}}
    with pytest.warns(ResolutionWarning):
        perfect = CoupledFilm.from_config(Config.from_dict(base))
    cfg = Config.from_dict(base).updated({"substrate": {"jitter_height": 0.2e-6, "seed": 7},
                                          "wetting": {"contact_angle_jitter": 5.0}})
    with pytest.warns(ResolutionWarning):
        model = CoupledFilm.from_config(cfg)
    # 16 pillars of heights 1 um +- 0.2 um: the tallest is above 1 um, and no longer symmetric
    assert 1e-6 < model.topography.max() <= 1.2e-6 and perfect.topography.max() == pytest.approx(1e-6)
    assert not np.allclose(model.topography, model.topography[::-1, :])
    w = model.disjoining.adhesion_energy
    theta = np.degrees(np.arccos(1 - w / 0.022))
    assert theta.std() == pytest.approx(5.0, rel=0.05) and theta.mean() == pytest.approx(30.0, abs=1.0)


@pytest.mark.parametrize("dpi", [3e11, 1e12, 3e12])
def test_the_packet_growth_rate_of_a_uniform_film_is_the_fastest_mode(dpi):
    # a film unstable everywhere holds every wavelength: the packets' rate is the closed form,
    # within the 5% the wavenumber ladder (ratio 1.25) can miss the maximum by
    es, mob, dx = 1.82e6, (100e-9) ** 3 / (12 * 0.2646), 0.625e-6
    got = packet_growth_rate(np.full((256, 256), dpi), np.full((256, 256), mob), es, dx)
    exact = fastest_growth_rate(dpi, mob, es, np.pi / dx)
    assert 0.95 * exact <= got <= exact * (1 + 1e-12)


@pytest.mark.parametrize("peak, width", [(3e12, 0.5e-6), (3e12, 2e-6), (1e12, 0.5e-6), (1e12, 1e-6), (1e12, 2e-6)])
def test_the_packet_growth_rate_bounds_the_exact_rate_of_an_unstable_band(peak, width):
    # a band of large Pi' on a stable film (a contact line's zone): the exact largest eigenvalue
    # of the linearised equation, modes along the band included, against the estimate. It must
    # not fall below the exact rate (the step limit would let a mode outgrow the step) and stays
    # within 3 times it, where the cell-local maximum overstates the narrow weak band 24-fold
    es, mob, n, dx = 1.82e6, (100e-9) ** 3 / (12 * 0.2646), 256, 0.2e-6
    x = (np.arange(n) - n / 2 + 0.5) * dx
    dpi = -1e10 + peak * np.exp(-x**2 / (2 * width**2))
    exact, _ = band_growth_rate(dpi, mob, es, dx, np.concatenate([[0.0], np.geomspace(1e4, 2e7, 25)]))
    got = packet_growth_rate(np.tile(dpi[:, None], (1, 8)), np.full((n, 8), mob), es, dx)
    assert exact > 0
    assert exact <= got <= 3 * exact
    if (peak, width) == (1e12, 0.5e-6):
        assert fastest_growth_rate(dpi, mob, es, np.pi / dx).max() > 20 * exact


def test_the_packet_growth_rate_never_exceeds_the_cells_own_rates():
    # an average of the cells' rates: on a film of strong contrast (dry cells at 40 nm beside
    # 1 um films, M over four decades) it stays below the largest cell-local rate
    rng = np.random.default_rng(3)
    pi = DisjoiningPressure(22e-3, 50e-9, 4, 3)
    es, eta, dx = 1.82e6, 0.2646, 0.625e-6
    h = np.exp(rng.uniform(np.log(40e-9), np.log(1e-6), (96, 96)))
    h[rng.random((96, 96)) < 0.3] = 45e-9
    mob = h**3 / (12 * eta)
    cells = fastest_growth_rate(pi.derivative(h), mob, es, np.pi / dx).max()
    assert 0 < packet_growth_rate(pi.derivative(h), mob, es, dx) <= cells
