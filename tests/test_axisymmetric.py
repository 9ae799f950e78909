"""The axisymmetric flat-substrate solver (filmflow.axisymmetric) and its ring operator
(elastic.axisymmetric), held to answers from outside the code: Johnson's closed forms of the
Hertz displacements, FiPy's own finite-volume divergence, finite differences of the residual, the
volume balance, the Hertz limit of a draining soft contact. Its agreement with the plane code is
in test_dewetting.py (the same flat dewetting case, two methods)."""


import numpy as np
import pytest

from elastic import reference as ref
from elastic.axisymmetric import AxisymmetricHalfSpace
from filmflow.api import model_for
from filmflow.config import Config
from filmflow.driver import run
from filmflow.paper import small_flat_case

E, NU = 1.365e6, 0.3


def hertz_radial_displacement(r, p0, a, young, poisson):
    """Johnson eq 3.41b: ``u_r = -(1 - 2 nu)(1 + nu) a^2 p0 [1 - (1 - r^2/a^2)^(3/2)] / (3 E r)``
    inside, the bracket 1 outside."""
    c = -(1 - 2 * poisson) * (1 + poisson) * a**2 * p0 / (3 * young * r)
    return c * (1 - (1 - np.minimum(r / a, 1.0) ** 2) ** 1.5)


@pytest.mark.parametrize("which", ["normal", "radial"])
def test_rings_give_the_hertz_displacements_and_converge(which):
    # the Hertz pressure on rings, against the closed forms (not the disc formula the matrix is
    # built from): error below 1e-3 at 100 rings over 2 a, and falling > 2x per refinement
    # (measured 2.6-2.9x: the square-root edge of the pressure limits the order to ~1.5)
    a, p0 = 1e-4, 1e5
    errors = []
    for n in (100, 200, 400):
        op = AxisymmetricHalfSpace(n, 2 * a, E, NU)
        q = ref.hertz_pressure(op.r, p0, a)
        if which == "normal":
            got, exact = op.displacement(q), ref.hertz_displacement(op.r, p0, a, op.contact_modulus)
        else:
            got, exact = op.radial_displacement(q), hertz_radial_displacement(op.r, p0, a, E, NU)
        errors.append(np.abs(got - exact).max() / np.abs(exact).max())
    assert errors[0] < 1e-3, errors
    assert errors[0] / errors[1] > 2 and errors[1] / errors[2] > 2, errors


def test_ring_load_is_the_hertz_force():
    a, R = 1e-4, 1e-3
    op = AxisymmetricHalfSpace(400, 2 * a, E, NU)
    p0 = ref.hertz_peak_pressure(a, R, op.contact_modulus)
    assert op.load(ref.hertz_pressure(op.r, p0, a)) == pytest.approx(ref.hertz_force(a, R, op.contact_modulus),
                                                                    rel=1e-3)


def test_ring_operator_rejects_bad_input():
    with pytest.raises(ValueError, match="cells"):
        AxisymmetricHalfSpace(1, 1e-4, E, NU)
    with pytest.raises(ValueError, match="radius"):
        AxisymmetricHalfSpace(10, -1e-4, E, NU)
    op = AxisymmetricHalfSpace(10, 1e-4, E, NU)
    with pytest.raises(ValueError, match="traction"):
        op.displacement(np.zeros(11))


def dewetting_config(poisson=0.499, cells=160, end=0.6):
    cfg = small_flat_case(cells=cells, end=end)
    return cfg.updated({"domain": {"symmetry": "axisymmetric"}, "elastomer": {"poisson": poisson}})


def test_film_divergence_is_fipys_on_the_cylindrical_grid():
    model = model_for(dewetting_config())
    s = model.initial_state()
    r = model.grid.r
    h = s.h * (1 + 0.2 * np.sin(r / 4e-6))
    p = s.p * (1 + 0.3 * np.cos(r / 3e-6)) + 1e3
    mine, fipys = model.pressure_divergence(h, p), model.fipy_pressure_divergence(h, p)
    assert np.abs(mine - fipys).max() <= 1e-12 * np.abs(fipys).max()


@pytest.mark.parametrize("poisson", [0.3, 0.499])
def test_newton_jacobian_is_the_derivative_of_the_residual(poisson):
    # at nu = 0.3 the surface-velocity term is 400 times larger than at 0.499: both checked
    model = model_for(dewetting_config(poisson))
    base = model.initial_state()
    n, r = model.grid.rings, model.grid.r
    h = base.h * (1 + 0.05 * np.sin(r / 5e-6))
    apex, dt = base.apex + 2e-9, 1e-3
    res, load, _ = model.residual(h, apex, base, dt)
    J = model.jacobian(h, apex, base, dt)
    for j in list(range(0, n, 9)) + [n]:
        eps = 1e-6 * h[j] if j < n else 1e-14
        hp, ap = h.copy(), apex
        if j < n:
            hp[j] += eps
        else:
            ap += eps
        rp, lp, _ = model.residual(hp, ap, base, dt)
        column = np.concatenate([(rp - res) / eps, [(lp - load) / eps]])
        scale = np.abs(J[:, j]).max()
        assert np.abs(column - J[:, j]).max() <= 1e-4 * scale, j


def test_dewetting_run_conserves_volume_and_load():
    model = model_for(dewetting_config(end=0.3))
    summary = run(model)
    assert summary.status == "completed"
    rows = summary.rows
    v0 = rows[0]["volume"]
    drift = [abs(r["volume"] + r["outflow_total"] - v0) / v0 for r in rows]
    assert max(drift) < 1e-8, max(drift)
    assert rows[-1]["outflow_total"] > 0.05 * v0  # liquid did leave: the balance is not empty
    assert all(r["load"] == pytest.approx(model.force, rel=1e-8) for r in rows)
    assert summary.dewetting["t_nuc"] is not None


def test_soft_squeeze_drains_to_the_hertz_contact():
    # the demo's sphere (R = 0.56 mm, a = 70 um, p0 = 145 kPa) set down undeformed 1 um above
    # the substrate, no wetting, 96 rings over 1.6 a (dx = a/60): after 4 s the film pressure
    # is Hertz's to 3% of p0 inside 0.9 a (the EHL edge zone at the rim is outside;
    # test_film_validation says why), the contact radius (1% of the peak traction) is a within
    # 3% and the centre pressure p0 within 3%
    cfg = Config.from_dict({"elastomer": {"radius": 0.56e-3}, "load": {"force": 1.5e-3},
                            "domain": {"half_width": 112e-6, "cells": 192, "symmetry": "axisymmetric"},
                            "time": {"end": 4.0, "start": "undeformed", "initial_gap": 1e-6,
                                     "dt_initial": 1e-5}})
    model = model_for(cfg)
    a = cfg.hertz_contact_radius
    p0 = cfg.hertz_peak_pressure
    r = model.grid.r
    inner = r < 0.9 * a
    start = model.initial_state()
    exact = ref.hertz_pressure(r, p0, a)
    assert np.abs(start.p - exact)[inner].max() > 0.5 * p0  # the start is far from Hertz
    summary = run(model)
    final = summary.final_state
    assert final.h[0] < 0.1 * 1e-6  # it drained
    assert np.abs(final.p - exact)[inner].max() < 0.03 * p0
    assert summary.rows[-1]["contact_radius"] == pytest.approx(a, rel=0.03)
    assert final.p[0] == pytest.approx(p0, rel=0.03)


def test_axisymmetric_configs_are_checked():
    base = dewetting_config().to_dict()
    for changes, word in (({"substrate": {"period": 25e-6, "rows": 4, "edge_width": 4e-6}}, "flat substrate"),
                          ({"elastomer": {"operator": "periodic"}}, "free")):
        data = {k: dict(v) for k, v in base.items()}
        for section, values in changes.items():
            data[section].update(values)
        with pytest.raises(ValueError, match=word):
            Config.from_dict(data)


def test_an_underresolved_contact_line_is_said():
    # the rings take the plane grid's dx, so the plane code's resolution check applies as it is
    assert any("contact-line zone" in m for m in dewetting_config(cells=64).warnings())
    assert dewetting_config(cells=160).warnings() == []
