"""Generic periodic contact solver (elastic.contact) against exact answers: Westergaard's wavy
contact (hard wall), the penalty law converging to it as C grows, Sneddon's flat punch on the
free half-space (points excluded with an infinite gap), KKT conditions, bad input."""

import math

import numpy as np
import pytest

import elastic
from elastic import reference as ref
from elastic.contact import solve_contact
from conftest import assert_traction_makes_displacement, centred_grid

E, NU = 1.365e6, 0.499
LAM, AMP = 1e-4, 1e-6


def wavy(n, a_over_lam):
    """1D sinusoid z = AMP (1 - cos 2 pi x / LAM) on an (n, 2) periodic strip, and the
    Westergaard mean pressure of contact half-width a."""
    op = elastic.PeriodicHalfSpace((n, 2), (LAM, 2 * LAM / n), E, NU)
    x = np.arange(n) * LAM / n
    gap0 = np.repeat((AMP * (1 - np.cos(2 * np.pi * x / LAM)))[:, None], 2, axis=1)
    a = a_over_lam * LAM
    return op, x, gap0, a, ref.westergaard_mean_pressure(a, LAM, AMP, op.contact_modulus)


@pytest.mark.parametrize("a_over_lam", [0.1, 0.2, 0.35])
def test_hard_wall_westergaard_half_width_and_pressure(a_over_lam):
    n = 1024
    op, x, gap0, a, p_mean = wavy(n, a_over_lam)
    res = solve_contact(op, gap0, p_mean, law="hard", rtol=1e-8)
    assert res.converged and res.residual <= 1e-8
    q = res.traction[:, 0]
    # contact half-width from the contact area: within 2 cells (the edge is located to a cell)
    a_num = np.count_nonzero(q > 0) * LAM / n / 2
    assert abs(a_num - a) <= 2 * LAM / n
    xs = np.where(x > LAM / 2, x - LAM, x)
    exact = ref.westergaard_pressure(xs, a, LAM, AMP, op.contact_modulus)
    # pointwise pressure: the square-root edge limits this to ~dx^(1/2); 1% measured 0.4%
    assert np.abs(q - exact).max() < 0.01 * exact.max()
    assert_traction_makes_displacement(op, res.traction, res.displacement)


def test_hard_wall_kkt_conditions():
    op, _, gap0, _, p_mean = wavy(512, 0.25)
    res = solve_contact(op, gap0, p_mean, law="hard", rtol=1e-9)
    scale = np.ptp(res.displacement)
    assert (res.traction >= 0).all()
    assert res.gap.min() > -1e-9 * scale
    assert np.abs(res.gap[res.traction > 0]).max() <= 1e-9 * scale
    assert (res.gap[res.traction == 0] >= 0).all()


def test_penalty_law_holds_and_converges_to_hard_wall():
    op, _, gap0, _, p_mean = wavy(512, 0.25)
    hard = solve_contact(op, gap0, p_mean, law="hard", rtol=1e-9)
    errors, offsets = [], []
    for c_f in (1e17, 1e19, 1e21):
        pen = solve_contact(op, gap0, p_mean, law="penalty", stiffness=c_f, rtol=1e-9)
        assert pen.converged
        q, g = pen.traction, pen.gap
        # the law q = C (-g)^(3/2) on the contact set, free surface elsewhere, to the stated
        # tolerance (the residual is measured on the gap, relative to ptp(w))
        inside = q > 0
        scale = np.ptp(pen.displacement)
        assert np.abs((q[inside] / c_f) ** (2 / 3) + g[inside]).max() <= 1e-9 * scale
        assert (g[~inside] >= -1e-9 * scale).all()
        assert_traction_makes_displacement(op, q, pen.displacement)
        errors.append(np.abs(q - hard.traction).max() / hard.traction.max())
        offsets.append(pen.offset - hard.offset)
    # overlap (q/C)^(2/3): the offset difference falls ~100^(2/3) = 21x per step
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.01, errors
    assert offsets[0] > offsets[1] > offsets[2] > 0
    assert offsets[0] / offsets[1] == pytest.approx(100 ** (2 / 3), rel=0.2)


def test_flat_punch_on_free_half_space_sneddon():
    # infinite gap outside the disc: only the punch face can carry load
    n, length = 128, 4e-3
    op = elastic.FreeHalfSpace((n, n), (length, length), E, NU)
    X, Y = centred_grid(n, length)
    r = np.hypot(X, Y)
    inside = r < length / 4
    p_mean = 1e4
    res = solve_contact(op, np.where(inside, 0.0, np.inf), p_mean, rtol=1e-8)
    assert res.converged
    assert (res.traction[~inside] == 0).all()
    assert np.isinf(res.gap[~inside]).all()
    force = p_mean * length**2
    # Sneddon with the disc of the same area as the grid mask; 1% (measured 0.36%: the
    # discretised edge singularity)
    a_eq = math.sqrt(np.count_nonzero(inside) / math.pi) * length / n
    assert res.offset == pytest.approx(force / (2 * a_eq * op.contact_modulus), rel=0.01)
    assert np.ptp(res.displacement[inside]) < 1e-6 * res.offset


def test_unconverged_is_reported():
    op, _, gap0, _, p_mean = wavy(512, 0.25)
    res = solve_contact(op, gap0, p_mean, maxiter=3)
    assert not res.converged and res.iterations == 3 and res.residual > 1e-6


@pytest.mark.parametrize("kwargs, match", [
    ({"gap0": np.zeros((3, 3))}, "gap0 must have the grid shape"),
    ({"gap0": np.full((8, 8), np.nan)}, "NaN"),
    ({"gap0": np.full((8, 8), np.inf)}, "infinite everywhere"),
    ({"mean_pressure": 0.0}, "mean_pressure"),
    ({"law": "soft"}, "'hard' or 'penalty'"),
    ({"law": "penalty", "stiffness": -1.0}, "stiffness"),
    ({"rtol": 0.0}, "rtol"),
    ({"maxiter": 0}, "maxiter"),
])
def test_bad_input(kwargs, match):
    op = elastic.PeriodicHalfSpace((8, 8), (1e-5, 1e-5), E, NU)
    args = {"gap0": np.zeros((8, 8)), "mean_pressure": 1e4, **kwargs}
    with pytest.raises(ValueError, match=match):
        solve_contact(op, args.pop("gap0"), args.pop("mean_pressure"), **args)
