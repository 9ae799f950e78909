"""The mirror-symmetric free half-space (DCT on the quarter) against a brute-force sum over
the four mirror images, against unfold + FreeHalfSpace + fold, and against the analytic
Boussinesq disc and Hertz solutions placed at the origin of the quarter."""

import math

import numpy as np
import pytest

import elastic
from elastic import reference as ref
from elastic.operators import _corner_sum, _radial_antiderivative, love_influence
from conftest import disc_fraction

E, NU = 1.365e6, 0.3
L = 2e-3


def unfold(a):
    """Quarter field, even about x = 0 and y = 0 -> the full square (as filmflow.grid)."""
    top = np.concatenate([a[::-1, :], a], axis=0)
    return np.concatenate([top[:, ::-1], top], axis=1)


def fold(full, shape):
    return full[shape[0]:, shape[1]:]


def pair(shape, lengths, nu=NU):
    mirrored = elastic.MirroredFreeHalfSpace(shape, lengths, E, nu)
    full = elastic.FreeHalfSpace((2 * shape[0], 2 * shape[1]), (2 * lengths[0], 2 * lengths[1]), E, nu)
    return mirrored, full


def quarter_grid(shape, lengths):
    x = (np.arange(shape[0]) + 0.5) * lengths[0] / shape[0]
    y = (np.arange(shape[1]) + 0.5) * lengths[1] / shape[1]
    return np.meshgrid(x, y, indexing="ij")


def rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("shape, lengths", [((4, 4), (L, L)), ((3, 5), (L, 0.6 * L))])
def test_dense_sum_over_mirror_images(shape, lengths):
    # w(r_i) = sum_j q_j sum_{sx, sy = +-1} K(x_i - sx x_j, y_i - sy y_j): no FFT involved
    op = elastic.MirroredFreeHalfSpace(shape, lengths, E, NU)
    dx, dy = op.spacing
    X, Y = quarter_grid(shape, lengths)
    c = -(1 - 2 * NU) * (1 + NU) / (2 * np.pi * E)
    kernels = (lambda u, v: love_influence(u, v, dx, dy, op.contact_modulus),
               lambda u, v: c * _corner_sum(_radial_antiderivative, u, v, dx, dy),
               lambda u, v: c * _corner_sum(_radial_antiderivative, v, u, dy, dx))
    n = X.size
    dense = [np.zeros((n, n)) for _ in kernels]
    for col, (xj, yj) in enumerate(zip(X.ravel(), Y.ravel())):
        for sx in (1, -1):
            for sy in (1, -1):
                for matrix, kernel in zip(dense, kernels):
                    matrix[:, col] += kernel(X - sx * xj, Y - sy * yj).ravel()
    q = np.random.default_rng(3).normal(size=shape)
    w = (dense[0] @ q.ravel()).reshape(shape)
    ux, uy = ((m @ q.ravel()).reshape(shape) for m in dense[1:])
    assert rel(op.displacement(q), w) < 1e-13
    got_x, got_y = op.tangential_displacement(q)
    assert rel(got_x, ux) < 1e-13
    assert rel(got_y, uy) < 1e-13
    # the quarter operator is symmetric positive definite (restriction of the full one to even fields)
    assert np.abs(dense[0] - dense[0].T).max() < 1e-14 * np.abs(dense[0]).max()
    assert np.linalg.eigvalsh(dense[0]).min() > 0


@pytest.mark.parametrize("shape, lengths", [((64, 64), (L, L)), ((33, 20), (L, 0.7 * L)),
                                            ((7, 5), (0.5 * L, L))])
def test_equals_unfolded_free_operator(shape, lengths):
    mirrored, full = pair(shape, lengths)
    q = np.random.default_rng(4).normal(size=shape)
    assert rel(mirrored.displacement(q), fold(full.displacement(unfold(q)), shape)) < 1e-12
    for got, want in zip(mirrored.tangential_displacement(q), full.tangential_displacement(unfold(q))):
        assert rel(got, fold(want, shape)) < 1e-12


def test_tangential_parity_and_direction():
    # a load at the origin: the full field has ux odd in x and uy odd in y, both towards the load
    shape = (16, 16)
    mirrored, full = pair(shape, (L, L))
    q = np.zeros(shape)
    q[:2, :2] = 1e3
    ux_full, uy_full = full.tangential_displacement(unfold(q))
    assert np.abs(ux_full + ux_full[::-1, :]).max() < 1e-12 * np.abs(ux_full).max()
    assert np.abs(uy_full + uy_full[:, ::-1]).max() < 1e-12 * np.abs(uy_full).max()
    ux, uy = mirrored.tangential_displacement(q)
    assert (ux[2:, :] < 0).all() and (uy[:, 2:] < 0).all()


@pytest.mark.parametrize("shape, lengths", [((16, 12), (L, 0.6 * L)), ((15, 21), (L, 1.3 * L)),
                                            ((32, 32), (L, L))])
def test_traction_equals_unfolded_solve(shape, lengths):
    # same operator and same preconditioner, so the same CG iterates in exact arithmetic; in
    # floating point the two agree to the CG accuracy (rtol times the condition number, ~1e-13
    # on these small grids; ~1e-10 at 640^2 quarters, where round-off grows ~5x per iteration)
    mirrored, full = pair(shape, lengths)
    q = np.random.default_rng(5).normal(size=shape)
    w = mirrored.displacement(q)
    got = mirrored.traction(w, rtol=1e-13)
    want = fold(full.traction(unfold(w), rtol=1e-13), shape)
    assert rel(got, want) < 1e-12
    assert rel(got, q) < 1e-12
    # same preconditioner as the unfolded solve: the periodic stiffness of the full square,
    # its uniform mode at E* pi / (longest side)
    periodic = elastic.PeriodicHalfSpace(full.shape, full.lengths, E, NU)
    v = np.random.default_rng(6).normal(size=shape)
    mean = mirrored.contact_modulus * math.pi / max(full.lengths) * v.mean()
    assert rel(mirrored.precondition(v), fold(periodic.traction(unfold(v), mean=mean), shape)) < 1e-13


def test_traction_warm_start_and_failure():
    shape = (32, 32)
    op = elastic.MirroredFreeHalfSpace(shape, (L, L), E, NU)
    q = np.random.default_rng(7).normal(size=shape)
    w = op.displacement(q)
    op.traction(w)
    cold = op.last_iterations
    op.traction(w, x0=q * (1 + 1e-6))
    assert op.last_iterations < cold
    with pytest.raises(RuntimeError, match="maxiter=2"):
        op.traction(w, maxiter=2)


def test_boussinesq_uniform_disc_at_the_origin():
    n, a, p = 128, L / 2, 1e4
    op = elastic.MirroredFreeHalfSpace((n, n), (L, L), E, NU)
    X, Y = quarter_grid((n, n), (L, L))
    w = op.displacement(p * disc_fraction(X, Y, a, L / n))
    # the four cells around the origin are cell (0, 0) and its images
    assert w[0, 0] == pytest.approx(2 * p * a / op.contact_modulus, rel=1e-3)
    exact = ref.boussinesq_disc_displacement(np.hypot(X, Y), p, a, op.contact_modulus)
    assert np.abs(w - exact).max() < 0.01 * exact.max()
    # radial displacement (Johnson 3.41), towards the centre: -(1 - 2nu)(1 + nu) p r / (2 E)
    # inside, -(1 - 2nu)(1 + nu) p a^2 / (2 E r) outside; away from the disc edge
    ux, uy = op.tangential_displacement(p * disc_fraction(X, Y, a, L / n))
    R = np.hypot(X, Y)
    ur = ref.boussinesq_disc_radial_displacement(R, p, a, E, NU)
    for region in (R < 0.7 * a, (R > 1.3 * a) & (R < 0.9 * L)):
        scale = np.abs(ur[region]).max()
        assert np.abs((ux - ur * X / R)[region]).max() < 1e-3 * scale
        assert np.abs((uy - ur * Y / R)[region]).max() < 1e-3 * scale


def test_hertz_pressure_displacement():
    n, a, p0 = 128, L / 2, 1e5
    op = elastic.MirroredFreeHalfSpace((n, n), (L, L), E, NU)
    X, Y = quarter_grid((n, n), (L, L))
    R = np.hypot(X, Y)
    w = op.displacement(ref.hertz_pressure(R, p0, a))
    exact = ref.hertz_displacement(R, p0, a, op.contact_modulus)
    assert np.abs(w - exact).max() < 1e-3 * exact.max()
    inside = R < 0.9 * a
    c2, _ = np.polyfit(R[inside] ** 2, w[inside], 1)
    assert c2 == pytest.approx(-np.pi * p0 / (4 * a * op.contact_modulus), rel=3e-3)


def test_tangential_displacement_vanishes_when_incompressible():
    op = elastic.MirroredFreeHalfSpace((12, 9), (L, L), E, 0.5)
    ux, uy = op.tangential_displacement(np.random.default_rng(8).normal(size=(12, 9)))
    assert np.abs(ux).max() == 0.0 and np.abs(uy).max() == 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"shape": (1, 8)}, "shape"), ({"shape": (8, 2.5)}, "shape"), ({"shape": 8}, "shape"),
    ({"lengths": (L, -1.0)}, r"lengths\[1\]"), ({"lengths": L}, "lengths"),
    ({"young": 0.0}, "young"), ({"poisson": 0.6}, "poisson"), ({"poisson": -1.0}, "poisson"),
])
def test_bad_construction_raises(kwargs, match):
    args = {"shape": (8, 8), "lengths": (L, L), "young": E, "poisson": NU} | kwargs
    with pytest.raises(ValueError, match=match):
        elastic.MirroredFreeHalfSpace(**args)


def test_bad_fields_raise():
    op = elastic.MirroredFreeHalfSpace((8, 6), (L, L), E, NU)
    with pytest.raises(ValueError, match=r"traction.*\(8, 6\)"):
        op.displacement(np.zeros((16, 12)))
    with pytest.raises(ValueError, match="traction.*NaN"):
        op.tangential_displacement(np.full((8, 6), np.nan))
    with pytest.raises(ValueError, match="displacement.*NaN"):
        op.traction(np.full((8, 6), np.inf))
    with pytest.raises(ValueError, match="x0.*shape"):
        op.traction(np.ones((8, 6)), x0=np.ones((6, 8)))
