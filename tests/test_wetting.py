"""Disjoining pressure: the energy balance that defines it, its zero and extremum, and the
linear stability of a flat film under the elastic half-space."""

import math

import numpy as np
import pytest
import scipy.integrate

from filmflow.wetting import DisjoiningPressure, spreading_energy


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
    # gamma_L = 22 mN/m, theta = 30 deg (MODEL.md section 3)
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
    from filmflow.coupling import build_model

    cfg = Config.from_dict({"wetting": {"enabled": True, "precursor": 20e-9},
                            "domain": {"cells": 16, "symmetry": "quarter"}})
    model = build_model(cfg)
    assert model.disjoining == DisjoiningPressure.from_config(cfg.wetting)
    state = model.initial_state()
    # the traction on the elastomer is the film pressure plus Pi
    assert np.allclose(state.q, state.p + model.disjoining.pressure(state.h))
    with pytest.raises(ValueError, match="defect"):
        build_model(cfg.updated({"defect": {"enabled": True}}))
