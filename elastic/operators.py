"""Surface operators of a linear-elastic body loaded by a normal traction.

Conventions (all operators):

* grid of ``shape = (nx, ny)`` cells of size ``dx = Lx/nx``, ``dy = Ly/ny``; array axis 0 is x;
* ``traction`` q (Pa) pushes the surface into the body; ``displacement`` w (m) is the
  normal surface displacement in the same direction (positive = away from the substrate);
* fields are float64 arrays of ``shape``; units SI.

The half-space compliance in Fourier space is ``w_hat = 2 q_hat / (E* |k|)`` with
``E* = E / (1 - nu^2)`` (Johnson, *Contact Mechanics*, 1985, ch. 3). Kernels are built once,
on construction, and reused by every call.
"""

import math

import numpy as np
import scipy.fft
import scipy.sparse.linalg

from . import validation
from .reference import contact_modulus  # re-exported: elastic.operators.contact_modulus


class _SurfaceOperator:
    """Grid, material and validation common to all operators."""

    def __init__(self, shape, lengths, young, poisson, workers=None):
        self.shape = validation.grid_shape(shape)
        self.lengths = validation.grid_lengths(lengths)
        self.young = validation.positive("young", young)
        self.poisson = validation.poisson_ratio(poisson)
        self.contact_modulus = contact_modulus(self.young, self.poisson)
        self.spacing = (self.lengths[0] / self.shape[0], self.lengths[1] / self.shape[1])
        self.cell_area = self.spacing[0] * self.spacing[1]
        self.workers = workers

    def _field(self, name, array):
        return validation.field(name, array, self.shape)

    def _rfft(self, a, s=None):
        return scipy.fft.rfft2(a, s=s, workers=self.workers)

    def _irfft(self, a, s):
        return scipy.fft.irfft2(a, s=s, workers=self.workers)

    def wavevectors(self, shape=None, lengths=None):
        """Angular wavenumbers ``(kx, ky, |k|)`` in rad/m, in the real-FFT layout."""
        shape = self.shape if shape is None else shape
        lengths = self.lengths if lengths is None else lengths
        kx = 2 * np.pi * np.fft.fftfreq(shape[0], lengths[0] / shape[0])
        ky = 2 * np.pi * np.fft.rfftfreq(shape[1], lengths[1] / shape[1])
        kx, ky = np.meshgrid(kx, ky, indexing="ij")
        return kx, ky, np.hypot(kx, ky)

    @property
    def _tangential_factor(self):
        # Boussinesq: u_r = -(1 - 2 nu)(1 + nu) P / (2 pi E r) for a point load P
        return (1.0 - 2.0 * self.poisson) * (1.0 + self.poisson) / self.young


class _PeriodicOperator(_SurfaceOperator):
    """A periodic operator diagonal in Fourier space, ``w_hat = G(k) q_hat``."""

    def _set_compliance(self, compliance):
        self.compliance_symbol = compliance
        with np.errstate(divide="ignore"):
            self.stiffness_symbol = np.where(compliance > 0, 1.0 / compliance, 0.0)

    def displacement(self, traction):
        """Normal surface displacement (m) under the normal ``traction`` (Pa)."""
        q = self._field("traction", traction)
        return self._irfft(self._rfft(q) * self.compliance_symbol, self.shape)

    def _traction(self, displacement, mean):
        w_hat = self._rfft(self._field("displacement", displacement))
        q = self._irfft(w_hat * self.stiffness_symbol, self.shape)
        if mean is not None:
            q += mean - q.mean()
        return q


class PeriodicHalfSpace(_PeriodicOperator):
    """Periodic elastic half-space, ``w_hat(k) = 2 q_hat(k) / (E* |k|)``.

    k = 0 convention (zero mean): the uniform mode carries no displacement, so
    ``displacement`` returns a zero-mean field and the mean traction is a free
    parameter of ``traction``. This is an incompressible layer on a rigid support
    far below (H >> cell size): the rigid-body level is fixed by the support, not by
    the local load.

    Parameters: ``shape`` (nx, ny) cells; ``lengths`` (Lx, Ly) in m; ``young`` E in Pa;
    ``poisson`` nu in (-1, 0.5].
    """

    def __init__(self, shape, lengths, young, poisson, workers=None):
        super().__init__(shape, lengths, young, poisson, workers)
        self.kx, self.ky, self.k = self.wavevectors()
        with np.errstate(divide="ignore"):
            compliance = np.where(self.k > 0, 2.0 / (self.contact_modulus * self.k), 0.0)
        self._set_compliance(compliance)
        # i k / k^2 with the Nyquist rows zeroed (their sign is ambiguous in a real FFT)
        with np.errstate(divide="ignore", invalid="ignore"):
            k2 = np.where(self.k > 0, self.k**2, np.inf)
        gx, gy = 1j * self.kx / k2, 1j * self.ky / k2
        if self.shape[0] % 2 == 0:
            gx[self.shape[0] // 2, :] = 0.0
        if self.shape[1] % 2 == 0:
            gy[:, -1] = 0.0
        self._tangential_symbols = (gx * self._tangential_factor, gy * self._tangential_factor)

    def traction(self, displacement, mean=0.0):
        """Normal traction (Pa) producing ``displacement`` (m): ``q_hat = E* |k| w_hat / 2``.

        The mean of ``displacement`` is a rigid-body level and is ignored; the returned
        traction has mean ``mean`` (Pa).
        """
        return self._traction(displacement, float(mean))

    def tangential_displacement(self, traction):
        """In-plane surface displacement ``(ux, uy)`` (m) under the normal ``traction``.

        ``u_hat = i k (1 - 2 nu)(1 + nu) q_hat / (E |k|^2)``: points move towards the load;
        zero for an incompressible body (nu = 1/2).
        """
        q_hat = self._rfft(self._field("traction", traction))
        return tuple(self._irfft(q_hat * g, self.shape) for g in self._tangential_symbols)


def _layer_shape_factor(x, poisson):
    """S(kH) of a layer bonded to a rigid base, frictionless top (w = 2 S q / (E* k)).

    ``S = [(3 - 4 nu) sinh 2x - 2x] / [(3 - 4 nu) cosh 2x + 2x^2 + 5 - 12 nu + 8 nu^2]``;
    S -> 1 for x -> inf, S -> x (1 - 2 nu) / (2 (1 - nu)^2) for x -> 0 (uniaxial strain),
    S -> 2 x^3 / 3 for nu = 1/2 (thin incompressible layer).
    """
    a = 3.0 - 4.0 * poisson
    c = 5.0 - 12.0 * poisson + 8.0 * poisson**2
    y = 2.0 * x
    # sinh(y) - y without cancellation for small y
    small = y < 0.1
    ys = np.where(small, y, 0.0)
    sinh_minus_y = np.where(small, ys**3 / 6 + ys**5 / 120 + ys**7 / 5040, np.sinh(np.minimum(y, 700)) - y)
    numerator = a * sinh_minus_y + 2.0 * (1.0 - 2.0 * poisson) * y
    denominator = a * np.cosh(np.minimum(y, 700)) + 2.0 * x**2 + c
    large = y > 600
    ratio = np.where(large, 1.0, numerator / np.where(large, 1.0, denominator))
    return ratio


class BondedLayer(_PeriodicOperator):
    """Periodic elastic layer of ``thickness`` H (m) bonded to a rigid support.

    ``w_hat = 2 S(|k| H) q_hat / (E* |k|)`` with the closed-form S of
    :func:`_layer_shape_factor` (frictionless loaded surface); S -> 1 as H grows (half-space).
    The uniform mode is physical here: ``w_mean = q_mean H (1 + nu)(1 - 2 nu) / (E (1 - nu))``
    (uniaxial strain), zero for nu = 1/2.
    """

    def __init__(self, shape, lengths, young, poisson, thickness, workers=None):
        super().__init__(shape, lengths, young, poisson, workers)
        self.thickness = validation.positive("thickness", thickness)
        self.kx, self.ky, self.k = self.wavevectors()
        nu, H = self.poisson, self.thickness
        s = _layer_shape_factor(self.k * H, nu)
        with np.errstate(divide="ignore", invalid="ignore"):
            compliance = np.where(self.k > 0, 2.0 * s / (self.contact_modulus * self.k), 0.0)
        compliance[0, 0] = H * (1 + nu) * (1 - 2 * nu) / (self.young * (1 - nu))
        self._set_compliance(compliance)

    def traction(self, displacement, mean=None):
        """Normal traction (Pa) producing ``displacement`` (m).

        For nu < 1/2 the mean traction follows from the mean displacement; for an
        incompressible layer it does not, and ``mean`` (Pa, default 0) sets it.
        """
        if self.compliance_symbol[0, 0] == 0.0 and mean is None:
            mean = 0.0
        return self._traction(displacement, mean)


def _corner_sum(antiderivative, x, y, dx, dy):
    """Integral over the cell [x - dx/2, x + dx/2] x [y - dy/2, y + dy/2] from corners."""
    a, b = dx / 2, dy / 2
    return (antiderivative(x + a, y + b) - antiderivative(x - a, y + b)
            - antiderivative(x + a, y - b) + antiderivative(x - a, y - b))


def _inverse_distance_antiderivative(u, v):
    """F with d2F/du dv = 1/sqrt(u^2 + v^2), F(0, v) = F(u, 0) = 0 (odd in u and in v)."""
    au, av = np.abs(u), np.abs(v)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = au * np.arcsinh(av / au) + av * np.arcsinh(au / av)
    return np.where((au == 0) | (av == 0), 0.0, np.sign(u) * np.sign(v) * f)


def _radial_antiderivative(u, v):
    """F with d2F/du dv = u / (u^2 + v^2): ``u atan(v/u) + (v/2) ln(u^2 + v^2)``."""
    r2 = u**2 + v**2
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(u == 0, 0.0, u * np.arctan(v / u)) + np.where(r2 == 0, 0.0, 0.5 * v * np.log(r2))
    return f


def love_influence(x, y, dx, dy, contact_modulus):
    """Normal displacement (m) at (x, y) per unit pressure (Pa) on one dx-by-dy cell centred
    at the origin (Love 1929): ``w = (1 / (pi E*)) int_cell dA' / |r - r'|``."""
    return _corner_sum(_inverse_distance_antiderivative, x, y, dx, dy) / (np.pi * contact_modulus)


class FreeHalfSpace(_SurfaceOperator):
    """Isolated (non-periodic) elastic half-space: the Boussinesq convolution
    ``w(r) = (1 / (pi E*)) int q(r') / |r - r'| dA'`` of a traction that vanishes outside
    the grid, with q piecewise constant on the cells.

    Computed exactly for that traction (no periodic images) with real FFTs on the
    zero-padded doubled grid (Hockney): the kernel is Love's influence coefficient of a
    uniformly loaded cell, wrapped onto the doubled grid and transformed once.
    """

    def __init__(self, shape, lengths, young, poisson, workers=None):
        super().__init__(shape, lengths, young, poisson, workers)
        nx, ny = self.shape
        dx, dy = self.spacing
        self.padded_shape = (2 * nx, 2 * ny)
        ix = np.arange(2 * nx)
        iy = np.arange(2 * ny)
        x = np.where(ix <= nx, ix, ix - 2 * nx) * dx
        y = np.where(iy <= ny, iy, iy - 2 * ny) * dy
        x, y = np.meshgrid(x, y, indexing="ij")
        self._kernel = self._rfft(love_influence(x, y, dx, dy, self.contact_modulus))
        c = -self._tangential_factor / (2 * np.pi)
        self._tangential_kernels = (
            self._rfft(c * _corner_sum(_radial_antiderivative, x, y, dx, dy)),
            self._rfft(c * _corner_sum(_radial_antiderivative, y.T, x.T, dy, dx).T),
        )
        self._preconditioner = None
        self.last_iterations = 0

    def _convolve(self, q_hat, kernel_hat):
        nx, ny = self.shape
        return self._irfft(q_hat * kernel_hat, self.padded_shape)[:nx, :ny]

    def displacement(self, traction):
        """Normal surface displacement (m) under the normal ``traction`` (Pa)."""
        q = self._field("traction", traction)
        return self._convolve(self._rfft(q, s=self.padded_shape), self._kernel)

    def tangential_displacement(self, traction):
        """In-plane displacement ``(ux, uy)`` (m): ``u = -(1 - 2nu)(1 + nu)/(2 pi E) int q (r - r')/|r - r'|^2 dA'``
        (points move towards the load; zero for nu = 1/2)."""
        # one forward transform serves both components
        q_hat = self._rfft(self._field("traction", traction), s=self.padded_shape)
        return tuple(self._convolve(q_hat, kern) for kern in self._tangential_kernels)

    def traction(self, displacement, rtol=1e-10, maxiter=500, x0=None):
        """Traction (Pa) on the grid whose displacement is ``displacement`` (m) on the grid.

        Solves ``G q = w`` by conjugate gradients (G is symmetric positive definite),
        preconditioned by the periodic stiffness ``E* |k| / 2``; ``x0`` warm-starts it.
        The iteration count is left in ``last_iterations``. Raises ``RuntimeError`` if the
        relative residual does not reach ``rtol`` within ``maxiter`` iterations.
        """
        if self._preconditioner is None:
            stiff = PeriodicHalfSpace(self.shape, self.lengths, self.young, self.poisson).stiffness_symbol
            # the uniform mode gets the stiffness of the longest wave in the box
            stiff[0, 0] = self.contact_modulus * math.pi / max(self.lengths)
            self._preconditioner = stiff

        def precondition(v):
            return self._irfft(self._rfft(v) * self._preconditioner, self.shape)

        return _conjugate_gradients(self, displacement, precondition, rtol, maxiter, x0)


def _conjugate_gradients(op, displacement, precondition, rtol, maxiter, x0):
    """Solve ``op.displacement(q) = displacement`` for q by preconditioned CG (see
    ``FreeHalfSpace.traction``); ``precondition`` maps a grid field to a grid field."""
    w = op._field("displacement", displacement)
    n, shape = w.size, op.shape
    A = scipy.sparse.linalg.LinearOperator(
        (n, n), matvec=lambda v: op.displacement(v.reshape(shape)).ravel(), dtype=np.float64)
    M = scipy.sparse.linalg.LinearOperator(
        (n, n), matvec=lambda v: precondition(v.reshape(shape)).ravel(), dtype=np.float64)
    count = [0]

    def callback(_):
        count[0] += 1

    x0 = None if x0 is None else op._field("x0", x0).ravel()
    q, info = scipy.sparse.linalg.cg(A, w.ravel(), x0=x0, rtol=rtol, atol=0.0,
                                     maxiter=maxiter, M=M, callback=callback)
    op.last_iterations = count[0]
    if info != 0:
        raise RuntimeError(f"{type(op).__name__}.traction: conjugate gradients did not reach "
                           f"rtol={rtol} in maxiter={maxiter} iterations")
    return q.reshape(shape)


class MirroredFreeHalfSpace(_SurfaceOperator):
    """The free half-space of ``FreeHalfSpace`` for a traction even about x = 0 and y = 0,
    computed on the quarter [0, Lx] x [0, Ly] only (cell centres at ((i + 1/2) dx, (j + 1/2) dy)).

    ``shape`` (nx, ny) and ``lengths`` (Lx, Ly) in m are the quarter's; the full body sees
    the mirror-unfolded traction on [-Lx, Lx] x [-Ly, Ly], 2nx by 2ny cells. On the quarter
    the convolution with the even Love kernel K is Toeplitz plus Hankel,
    ``w_i = sum_j [K(x_i - x_j) + K(x_i + x_j)] q_j`` per axis, and is diagonalised by the
    DCT-II on the quarter zero-padded to 2n cells (symmetric convolution, Martucci, IEEE
    Trans. Signal Process. 42, 1038 (1994)): ``w = IDCT-II[DCT-II(q) H]`` cropped to the
    quarter, with ``H = DCT-I of K at distances m dx, m = 0..2n`` (the DFT of the kernel
    wrapped on the 4n padded grid of the unfolded field, its first 2n frequencies). The
    zero padding keeps the mirror images about x = 2Lx out of reach. The tangential
    kernels are odd along their own axis: DST-I there, DCT-II in, IDST-II out, so ux is
    odd in x and even in y, uy the reverse. Equal to unfold + FreeHalfSpace + fold to
    rounding, at a quarter of the transform size.
    """

    def __init__(self, shape, lengths, young, poisson, workers=None):
        super().__init__(shape, lengths, young, poisson, workers)
        nx, ny = self.shape
        dx, dy = self.spacing
        self.full_shape = (2 * nx, 2 * ny)
        self.full_lengths = (2 * self.lengths[0], 2 * self.lengths[1])
        self.padded_shape = mx, my = (2 * nx, 2 * ny)
        # kernel at cell distances 0..2n per axis (2n is the DCT-I end point)
        x, y = np.meshgrid(np.arange(mx + 1) * dx, np.arange(my + 1) * dy, indexing="ij")
        self._kernel = self._transform(love_influence(x, y, dx, dy, self.contact_modulus), (1, 1))[:mx, :my]
        c = -self._tangential_factor / (2 * np.pi)
        kx = c * _corner_sum(_radial_antiderivative, x, y, dx, dy)
        ky = c * _corner_sum(_radial_antiderivative, y.T, x.T, dy, dx).T
        # odd kernels: only the interior distances 1..2n-1 enter the DST-I; frequencies 1..2n-1
        self._tangential_kernels = (self._transform(kx[1:mx, :], (-1, 1))[:, :my],
                                    self._transform(ky[:, 1:my], (1, -1))[:mx, :])
        self._preconditioner = None
        self.last_iterations = 0

    def _transform(self, a, kinds, inverse=False, crop=None):
        """Separable transform along axes 0 and 1: kind 1 / -1 = DCT-I / DST-I (forward);
        2 / -2 = DCT-II / DST-II, inverse if ``inverse``. ``crop`` truncates each axis after
        its own inverse transform (the quarter of the padded result)."""
        axes = (1, 0) if inverse else (0, 1)
        for axis in axes:
            kind = kinds[axis]
            f = (scipy.fft.idct if kind > 0 else scipy.fft.idst) if inverse else \
                (scipy.fft.dct if kind > 0 else scipy.fft.dst)
            a = f(a, type=abs(kind), axis=axis, workers=self.workers)
            if crop is not None:
                a = a[:crop[0]] if axis == 0 else a[:, :crop[1]]
        return a

    def _spectrum(self, q):
        """DCT-II of the traction zero-padded to the 2n-by-2n grid."""
        mx, my = self.padded_shape
        a = scipy.fft.dct(q, type=2, n=mx, axis=0, workers=self.workers)
        return scipy.fft.dct(a, type=2, n=my, axis=1, workers=self.workers)

    def displacement(self, traction):
        """Normal surface displacement (m) on the quarter under the even normal ``traction`` (Pa)."""
        q_hat = self._spectrum(self._field("traction", traction))
        return self._transform(q_hat * self._kernel, (2, 2), inverse=True, crop=self.shape)

    def tangential_displacement(self, traction):
        """In-plane displacement ``(ux, uy)`` (m) on the quarter, ux odd about x = 0 and uy odd
        about y = 0 (``FreeHalfSpace.tangential_displacement`` of the unfolded traction)."""
        q_hat = self._spectrum(self._field("traction", traction))
        hx, hy = self._tangential_kernels
        # DST-II coefficient k holds frequency k + 1; the top frequency 2n carries nothing
        zx = np.zeros_like(q_hat)
        zx[:-1] = q_hat[1:] * hx
        zy = np.zeros_like(q_hat)
        zy[:, :-1] = q_hat[:, 1:] * hy
        return (self._transform(zx, (-2, 2), inverse=True, crop=self.shape),
                self._transform(zy, (2, -2), inverse=True, crop=self.shape))

    def traction(self, displacement, rtol=1e-10, maxiter=500, x0=None):
        """Traction (Pa) on the quarter whose displacement is ``displacement`` (m) there.

        Conjugate gradients as ``FreeHalfSpace.traction``, preconditioned by the periodic
        stiffness ``E* |k| / 2`` of the unfolded 2nx-by-2ny square, which for even fields is
        diagonal in the unpadded DCT-II of the quarter (``|k| = pi sqrt((i/Lx)^2 + (j/Ly)^2)``):
        in exact arithmetic the iterates are those of the unfolded solve (in floating point
        the two agree to the CG tolerance). ``last_iterations`` as there.
        """
        return _conjugate_gradients(self, displacement, self.precondition, rtol, maxiter, x0)

    def precondition(self, residual):
        """The CG preconditioner of ``traction`` applied to a displacement ``residual`` (m):
        the periodic stiffness ``E* |k| / 2`` (Pa) of the unfolded square, the uniform mode
        at ``E* pi / max(2 Lx, 2 Ly)`` as in ``FreeHalfSpace``."""
        if self._preconditioner is None:
            kx = np.pi * np.arange(self.shape[0]) / self.lengths[0]
            ky = np.pi * np.arange(self.shape[1]) / self.lengths[1]
            stiff = 0.5 * self.contact_modulus * np.hypot(kx[:, None], ky[None, :])
            stiff[0, 0] = self.contact_modulus * math.pi / max(self.full_lengths)
            self._preconditioner = stiff
        kinds = (2, 2)
        return self._transform(self._transform(residual, kinds) * self._preconditioner, kinds, inverse=True)
