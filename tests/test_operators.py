"""Elastic surface operators against analytic solutions, symmetry, positivity and
convergence. Tolerances: < 1% on the analytic cases at 256^2 (issue 2)."""

import numpy as np
import pytest

import elastic
from elastic import reference as ref
from conftest import centred_grid, disc_fraction

E, NU = 1.365e6, 0.499
L = 4e-3


def free(n, nu=NU, length=L):
    return elastic.FreeHalfSpace((n, n), (length, length), E, nu)


def test_free_boussinesq_uniform_disc_centre_and_edge():
    n, a, p = 256, L / 4, 1e4
    op = free(n)
    X, Y = centred_grid(n, L)
    w = op.displacement(p * disc_fraction(X, Y, a, L / n))
    i = n // 2
    centre = w[i - 1:i + 1, i - 1:i + 1].mean()
    assert centre == pytest.approx(2 * p * a / op.contact_modulus, rel=1e-3)
    # edge: the cell pair straddling r = a on the x axis, interpolated linearly
    x = X[:, i]
    j = np.searchsorted(x, a)
    edge_row = 0.5 * (w[:, i - 1] + w[:, i])
    edge = np.interp(a, x[j - 1:j + 1], edge_row[j - 1:j + 1])
    assert edge == pytest.approx(4 * p * a / (np.pi * op.contact_modulus), rel=5e-3)
    exact = ref.boussinesq_disc_displacement(np.hypot(X, Y), p, a, op.contact_modulus)
    assert np.abs(w - exact).max() < 0.01 * exact.max()


def test_free_hertz_displacement_is_quadratic_inside_contact():
    n, a, p0 = 256, L / 4, 1e5
    op = free(n)
    X, Y = centred_grid(n, L)
    R = np.hypot(X, Y)
    w = op.displacement(ref.hertz_pressure(R, p0, a))
    exact = ref.hertz_displacement(R, p0, a, op.contact_modulus)
    assert np.abs(w - exact).max() < 1e-3 * exact.max()
    # quadratic fit inside the contact: w = c0 + c2 r^2 with c2 = -pi p0 / (4 a E*)
    inside = R < 0.9 * a
    c2, c0 = np.polyfit(R[inside] ** 2, w[inside], 1)
    assert c2 == pytest.approx(-np.pi * p0 / (4 * a * op.contact_modulus), rel=3e-3)
    assert np.abs(w[inside] - (c0 + c2 * R[inside] ** 2)).max() < 1e-3 * w.max()


def test_free_hertz_error_converges_at_expected_rate():
    # piecewise-constant traction, midpoint collocation: O(dx^2) for smooth loads,
    # reduced to O(dx^1.5) by the square-root edge of the Hertz pressure
    a, p0 = L / 4, 1e5
    errors = []
    for n in (32, 64, 128):
        op = free(n)
        X, Y = centred_grid(n, L)
        R = np.hypot(X, Y)
        w = op.displacement(ref.hertz_pressure(R, p0, a))
        exact = ref.hertz_displacement(R, p0, a, op.contact_modulus)
        errors.append(np.abs(w - exact).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert rates.min() > 1.3, rates


def test_free_sneddon_flat_punch_force_from_traction_solve():
    n, a, d = 128, L / 4, 1e-6
    op = free(n)
    X, Y = centred_grid(n, L)
    R = np.hypot(X, Y)
    q = op.traction(ref.sneddon_punch_displacement(R, d, a))
    assert q.sum() * op.cell_area == pytest.approx(ref.sneddon_punch_force(d, a, op.contact_modulus), rel=1e-3)
    # pressure away from the singular edge
    mask = R < 0.5 * a
    exact = ref.sneddon_punch_pressure(R, d, a, op.contact_modulus)
    assert np.abs(q[mask] - exact[mask]).max() < 0.01 * exact[mask].max()
    # traction vanishes outside the punch, where w is the free surface shape
    assert np.abs(q[R > 1.2 * a]).max() < 0.01 * exact[mask].max()
    assert 0 < op.last_iterations < 50


def test_free_traction_inverts_displacement(rng):
    op = free(64)
    q = rng.normal(size=op.shape)
    assert np.allclose(op.traction(op.displacement(q)), q, atol=1e-7 * np.abs(q).max())


def test_free_tangential_displacement_of_disc():
    n, a, p, nu = 256, L / 4, 1e4, 0.3
    op = free(n, nu=nu)
    X, Y = centred_grid(n, L)
    R = np.hypot(X, Y)
    ux, uy = op.tangential_displacement(p * disc_fraction(X, Y, a, L / n))
    ur = ref.boussinesq_disc_radial_displacement(R, p, a, E, nu)
    assert np.abs(ux - ur * X / R).max() < 0.01 * np.abs(ur).max()
    assert np.abs(uy - ur * Y / R).max() < 0.01 * np.abs(ur).max()


@pytest.mark.parametrize("cls", ["free", "periodic"])
def test_tangential_displacement_vanishes_when_incompressible(cls, rng):
    shape, lengths = (32, 32), (L, L)
    op = (elastic.FreeHalfSpace if cls == "free" else elastic.PeriodicHalfSpace)(shape, lengths, E, 0.5)
    ux, uy = op.tangential_displacement(rng.normal(size=shape))
    assert np.abs(ux).max() == 0.0 and np.abs(uy).max() == 0.0


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.499])
def test_periodic_single_fourier_mode_is_exact(nu):
    n, m, q0 = 64, 3, 1e3
    op = elastic.PeriodicHalfSpace((n, 2 * n), (L, 2 * L), E, nu)
    X, Y = centred_grid(n, L)
    x = (np.arange(n) + 0.5) * L / n
    y = (np.arange(2 * n) + 0.5) * 2 * L / (2 * n)
    X, Y = np.meshgrid(x, y, indexing="ij")
    k = 2 * np.pi * m / L * np.sqrt(2)
    q = q0 * np.cos(2 * np.pi * m / L * X + 2 * np.pi * 2 * m / (2 * L) * Y)
    w = op.displacement(q)
    amp = ref.fourier_mode_displacement(q0, k, op.contact_modulus)
    assert np.allclose(w, amp * q / q0, atol=1e-12 * amp)
    assert np.allclose(op.traction(w), q, atol=1e-9 * q0)


def test_periodic_tangential_mode_and_zero_mean_convention():
    n, q0, nu = 64, 1e3, 0.2
    op = elastic.PeriodicHalfSpace((n, n), (L, L), E, nu)
    x = (np.arange(n) + 0.5) * L / n
    X, _ = np.meshgrid(x, x, indexing="ij")
    k = 2 * np.pi * 2 / L
    q = 500.0 + q0 * np.cos(k * X)
    w = op.displacement(q)
    assert abs(w.mean()) < 1e-20
    # potential phi_hat = (1-2nu)(1+nu) q_hat / (E k^2), u = grad phi
    ux, uy = op.tangential_displacement(q)
    expected = -(1 - 2 * nu) * (1 + nu) * q0 / (E * k) * np.sin(k * X)
    assert np.allclose(ux, expected, atol=1e-9 * np.abs(expected).max())
    assert np.abs(uy).max() < 1e-20
    assert op.traction(w, mean=500.0).mean() == pytest.approx(500.0)


def test_periodic_tends_to_free_as_cell_grows():
    # same Hertz load, periodic cells of growing size: compare w(0) - w(r) shapes
    a, p0, dx = 0.5e-3, 1e5, 0.5e-3 / 16
    errors = []
    for n in (64, 128, 256):
        length = n * dx
        X, Y = centred_grid(n, length)
        R = np.hypot(X, Y)
        q = ref.hertz_pressure(R, p0, a)
        wp = elastic.PeriodicHalfSpace((n, n), (length, length), E, NU).displacement(q)
        wf = free(n, length=length).displacement(q)
        inside = R < a
        dp = wp[inside] - wp[inside].max()
        df = wf[inside] - wf[inside].max()
        errors.append(np.abs(dp - df).max() / np.abs(df).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.01


@pytest.mark.parametrize("make", [
    lambda: elastic.PeriodicHalfSpace((24, 20), (L, 0.8 * L), E, NU),
    lambda: elastic.FreeHalfSpace((24, 20), (L, 0.8 * L), E, NU),
    lambda: elastic.BondedLayer((24, 20), (L, 0.8 * L), E, 0.3, thickness=L / 10),
], ids=["periodic", "free", "layer"])
def test_operator_symmetric_and_positive(make, rng):
    op = make()
    a, b = rng.normal(size=(2,) + op.shape)
    a -= a.mean()  # zero mean: the periodic half-space has no uniform mode
    b -= b.mean()
    Ga, Gb = op.displacement(a), op.displacement(b)
    assert np.vdot(a, Gb) == pytest.approx(np.vdot(Ga, b), rel=1e-10)
    assert np.vdot(a, Ga) > 0 and np.vdot(b, Gb) > 0


def test_bonded_layer_tends_to_half_space_when_thick():
    n = 64
    half = elastic.PeriodicHalfSpace((n, n), (L, L), E, NU)
    layer = elastic.BondedLayer((n, n), (L, L), E, NU, thickness=20 * L)
    k = half.k > 0
    assert np.allclose(layer.compliance_symbol[k], half.compliance_symbol[k], rtol=1e-10)
    thin = elastic.BondedLayer((n, n), (L, L), E, NU, thickness=L / 8)
    assert (thin.compliance_symbol[k] <= half.compliance_symbol[k]).all()
    long_waves = k & (half.k * thin.thickness < 5)  # S(kH) is 1 to float64 precision beyond
    assert (thin.compliance_symbol[long_waves] < half.compliance_symbol[long_waves]).all()


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.5])
def test_bonded_layer_thin_limit(nu):
    n, H = 64, 1e-6
    layer = elastic.BondedLayer((n, n), (L, L), E, nu, thickness=H)  # k H <= 0.05
    k = layer.k
    mask = k > 0
    expected = ref.thin_layer_compliance(k[mask], H, E, nu)
    assert np.allclose(layer.compliance_symbol[mask], expected, rtol=0.01)
    if nu < 0.5:
        assert layer.compliance_symbol[0, 0] == pytest.approx(ref.thin_layer_compliance(0.0, H, E, nu), rel=1e-12)
    else:
        assert layer.compliance_symbol[0, 0] == 0.0


def layer_mode_compliance(k, H, young, poisson):
    """w / q of the traction mode q cos(k x) on a layer bonded at z = H to a rigid base,
    frictionless top, from the Navier equations solved numerically (plane strain along k):
    u_x = U(z) sin(k x), u_z = W(z) cos(k x), z into the layer,
    mu (U'' - k^2 U) - (lam + mu) k (k U + W') = 0,  (lam + 2 mu) W'' = mu k^2 W - (lam + mu) k U'.
    Shot from the base (U = W = 0, two unknown slopes) to the top, where sigma_xz = 0
    (U' = k W) and sigma_zz = lam (k U + W') + 2 mu W' = -q. Independent of the closed form."""
    import scipy.integrate

    mu = young / (2 * (1 + poisson))
    lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))

    def rhs(z, y):
        U, dU, W, dW = y
        return [dU, k**2 * U + (lam + mu) / mu * k * (k * U + dW), dW, (mu * k**2 * W - (lam + mu) * k * dU) / (lam + 2 * mu)]

    top = []
    for slopes in ((1.0, 0.0), (0.0, 1.0)):
        sol = scipy.integrate.solve_ivp(rhs, (H, 0.0), [0.0, slopes[0], 0.0, slopes[1]], rtol=1e-12, atol=1e-30,
                                        method="DOP853")
        top.append(sol.y[:, -1])
    # [shear-free, normal stress] rows for the two basis solutions; load q = 1
    A = np.array([[b[1] - k * b[2] for b in top], [lam * (k * b[0] + b[3]) + 2 * mu * b[3] for b in top]])
    c = np.linalg.solve(A, [0.0, -1.0])
    return c[0] * top[0][2] + c[1] * top[1][2]


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45, 0.49])
def test_bonded_layer_symbol_solves_the_layer_equations(nu):
    # the compliance 2 S(kH) / (E* k) of BondedLayer against the numerical solution of the
    # Navier equations of the layer, from thin (kH = 0.05) to half-space-like (kH = 6)
    n, H = 64, L / 8
    layer = elastic.BondedLayer((n, n), (L, L), E, nu, thickness=H)
    picks = [(1, 0), (2, 0), (4, 0), (8, 0), (3, 4), (16, 0), (31, 0)]
    ks = [float(layer.k[i, j]) for i, j in picks]
    assert min(ks) * H < 0.8 and max(ks) * H > 5
    Es = E / (1 - nu**2)
    for (i, j), k in zip(picks, ks):
        # as S = compliance E* k / 2 (dimensionless: pytest.approx's absolute 1e-12 would
        # swallow any error in a compliance of 1e-10 m/Pa)
        numeric = layer_mode_compliance(k, H, E, nu) * Es * k / 2
        assert layer.compliance_symbol[i, j] * Es * k / 2 == pytest.approx(numeric, rel=1e-7, abs=0), (k * H, nu)
    # the shooting itself reproduces the half-space, S = 1, for a deep layer
    assert layer_mode_compliance(ks[0], 40 / ks[0], E, nu) * Es * ks[0] / 2 == pytest.approx(1.0, rel=1e-7, abs=0)


def test_bonded_layer_single_mode_and_uniform_compression():
    n, H, nu, q0 = 64, L / 6, 0.3, 1e3
    layer = elastic.BondedLayer((n, n), (L, L), E, nu, thickness=H)
    x = (np.arange(n) + 0.5) * L / n
    X, _ = np.meshgrid(x, x, indexing="ij")
    k = 2 * np.pi * 3 / L
    w = layer.displacement(200.0 + q0 * np.cos(k * X))
    amp = q0 * layer_mode_compliance(k, H, E, nu)
    uniform = 200.0 * ref.thin_layer_compliance(0.0, H, E, nu)
    assert np.allclose(w, uniform + amp * np.cos(k * X), atol=1e-10 * amp)
    assert np.allclose(layer.traction(w), 200.0 + q0 * np.cos(k * X), atol=1e-8 * q0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(shape=(0, 16)), "shape"),
    (dict(shape=(16,)), "shape"),
    (dict(shape=(16.5, 16)), "shape"),
    (dict(lengths=(L, -1.0)), "lengths"),
    (dict(young=0.0), "young"),
    (dict(young=float("nan")), "young"),
    (dict(poisson=0.6), "poisson"),
    (dict(poisson=-1.0), "poisson"),
])
@pytest.mark.parametrize("cls", [elastic.PeriodicHalfSpace, elastic.FreeHalfSpace])
def test_bad_construction_raises(cls, kwargs, match):
    args = dict(shape=(16, 16), lengths=(L, L), young=E, poisson=NU)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        cls(**args)


def test_bad_layer_thickness_and_fields_raise():
    with pytest.raises(ValueError, match="thickness"):
        elastic.BondedLayer((16, 16), (L, L), E, NU, thickness=0.0)
    op = elastic.PeriodicHalfSpace((16, 16), (L, L), E, NU)
    with pytest.raises(ValueError, match="traction.*shape"):
        op.displacement(np.zeros((16, 8)))
    bad = np.zeros((16, 16))
    bad[3, 4] = np.nan
    with pytest.raises(ValueError, match="traction.*NaN"):
        op.displacement(bad)
    with pytest.raises(ValueError, match="displacement.*NaN"):
        elastic.FreeHalfSpace((16, 16), (L, L), E, NU).traction(bad)
