"""Partial wetting: the disjoining pressure of docs/model.md section 3 (SI units).

``Pi(h) = B [(h*/h)^n - (h*/h)^m]`` with ``n > m > 1`` and
``B = (n - 1)(m - 1) W / ((n - m) h*)``, so that ``integral_{h*}^inf Pi dh = -W``: the energy
per area gained when the film dewets to the precursor thickness h* (the "dry" state, where
Pi = 0). Pi enters the film pressure ``p_f = q - Pi(h)`` and the traction on the elastomer
``q = p_f + Pi``.
"""

import math
from dataclasses import dataclass

import numpy as np

from elastic import validation


def spreading_energy(contact_angle, surface_tension):
    """``W = gamma_L (1 - cos theta)`` (J/m^2) for ``contact_angle`` theta in degrees, (0, 180):
    a number, or a field (elementwise; a contact-angle field)."""
    theta = np.asarray(contact_angle, dtype=float)
    if not np.all((0 < theta) & (theta < 180)):
        raise ValueError(f"contact_angle must lie in (0, 180) degrees, got {contact_angle!r}")
    gamma = validation.positive("surface_tension", surface_tension)
    if theta.ndim == 0:
        # a number by the math library, as a configuration's W has always been computed
        return gamma * (1 - math.cos(math.radians(contact_angle)))
    return gamma * (1 - np.cos(np.radians(theta)))


def spinodal_thickness(precursor, n, m):
    """``h* (n/m)^(1/(n-m))`` (m): where ``dPi/dh`` changes sign (1.5 h* for n, m = 3, 2)."""
    return precursor * (n / m) ** (1 / (n - m))


@dataclass(frozen=True, eq=False)
class DisjoiningPressure:
    """``Pi(h)`` (Pa) for spreading energy ``W`` (J/m^2), precursor ``h*`` (m), exponents n > m > 1.

    ``adhesion_energy`` is a number or a field on the film grid (a heterogeneous substrate: a
    chemical defect, a contact-angle field); every method is then elementwise.
    """

    adhesion_energy: object
    precursor: float
    n: float = 3.0
    m: float = 2.0

    def __post_init__(self):
        w = np.asarray(self.adhesion_energy, dtype=float)
        if w.size == 0 or not np.all(np.isfinite(w) & (w > 0)):
            bad = w[~(np.isfinite(w) & (w > 0))] if w.size else w
            raise ValueError(f"adhesion_energy must be finite and > 0 J/m^2 everywhere, got "
                             f"{bad.ravel()[:1].tolist() if bad.size else 'an empty field'}")
        object.__setattr__(self, "adhesion_energy", float(w) if w.ndim == 0 else w)
        validation.positive("precursor", self.precursor)
        if not self.n > self.m > 1:
            raise ValueError(f"exponents (n, m) = ({self.n!r}, {self.m!r}) not allowed: need n > m > 1")

    @property
    def amplitude(self):
        """``B = (n - 1)(m - 1) W / ((n - m) h*)`` (Pa)."""
        n, m = self.n, self.m
        return (n - 1) * (m - 1) * self.adhesion_energy / ((n - m) * self.precursor)

    def pressure(self, h):
        """``Pi(h)`` (Pa): repulsive (> 0) below h*, attractive (< 0) above."""
        s = self.precursor / np.asarray(h, dtype=float)
        return self.amplitude * (s**self.n - s**self.m)

    def derivative(self, h):
        """``dPi/dh = (B / h) [m (h*/h)^m - n (h*/h)^n]`` (Pa/m)."""
        h = np.asarray(h, dtype=float)
        s = self.precursor / h
        return self.amplitude / h * (self.m * s**self.m - self.n * s**self.n)

    @property
    def spinodal_thickness(self):
        """Thickness where ``dPi/dh = 0``, ``h* (n/m)^(1/(n-m))`` (m): thicker films have
        ``dPi/dh > 0`` and are unstable to long waves (see :meth:`growth_rate`)."""
        return spinodal_thickness(self.precursor, self.n, self.m)

    def growth_rate(self, k, thickness, viscosity, contact_modulus):
        """Linear growth rate (1/s) of a mode of wavenumber k (rad/m) on a flat film of
        ``thickness`` h0 under the elastic half-space:
        ``sigma = -(h0^3 / (12 eta)) k^2 (E* k / 2 - Pi'(h0))``; growth for ``k < 2 Pi'(h0) / E*``."""
        k = np.asarray(k, dtype=float)
        mobility = thickness**3 / (12 * viscosity)
        return -mobility * k**2 * (contact_modulus * k / 2 - self.derivative(thickness))


def fastest_growth_rate(dpi, mobility, contact_modulus, k_max):
    """The growth rate (1/s) of the fastest spinodal mode of each cell, read as a flat film of
    its own thickness under the elastic half-space (:meth:`DisjoiningPressure.growth_rate`):

        sigma(k) = M k^2 (Pi' - E* k / 2),   max at k* = 4 Pi' / (3 E*):   sigma* = 16 M Pi'^3 / (27 E*^2)

    with k* held at most ``k_max`` (rad/m, the grid's pi/dx); 0 where ``Pi' <= 0`` (stable).
    ``dpi`` Pi'(h) (Pa/m), ``mobility`` M(h) (m^3/(Pa s)), ``contact_modulus`` E* (Pa); arrays
    or numbers, elementwise."""
    dpi = np.maximum(np.asarray(dpi, dtype=float), 0.0)
    k = np.minimum(4.0 * dpi / (3.0 * contact_modulus), k_max)
    return mobility * k**2 * np.maximum(dpi - contact_modulus * k / 2.0, 0.0)


PACKET_WIDTH = 0.4
"""Width of the wave packets of :func:`packet_growth_rate`: a Gaussian envelope of standard
deviation ``PACKET_WIDTH / k`` about a mode of wavenumber k. Chosen against the exact largest
eigenvalue of the linearised film equation across a Gaussian band of Pi' (0.3-5 um wide,
peak Pi' 0.3-3e12 Pa/m; docs/numerics.md section 5.2): at 0.4 the estimate lies between 1.05
and 2.91 times the exact rate on every band whose rate is not negligible; at 0.5 it fell below
the exact rate on the narrow bands, at 0.3 it reached 8 times it."""


def packet_growth_rate(dpi, mobility, contact_modulus, dx, ratio=1.25, width=PACKET_WIDTH):
    """The growth rate (1/s) of the fastest spinodal wave packet on a film of 2-D fields
    ``dpi`` Pi'(h) (Pa/m) and ``mobility`` M(h) (m^3/(Pa s)) on square cells of ``dx`` (m),
    mirror planes at the edges::

        sigma = max over k, x of  k^2 [G_l * (M Pi')](x) - (E* k^3 / 2) [G_l * M](x),   l = width / k

    the dispersion relation of :func:`fastest_growth_rate` averaged over a Gaussian envelope
    G_l of the packet's own size: an average of the cells' own rates, so never above their
    largest. A mode needs room: across a contact line's narrow band of large Pi' the
    cell-local maximum overstates the film's largest growth rate up to a thousandfold, while on
    a film unstable over many wavelengths this is that maximum (within 5%: the wavenumbers are
    ``pi/dx`` divided by powers of ``ratio``). G_l is the discrete heat kernel of variance l^2
    per axis, ``exp(-l^2 (1 - cos q dx) / dx^2)`` in the cosine transform (the mirror planes'
    even extension): positive, as a sampled Gaussian cut at the grid's wavenumber is not (its
    ringing made the average mobility negative beside dry cells)."""
    import scipy.fft

    dpi = np.asarray(dpi, dtype=float)
    mobility = np.asarray(mobility, dtype=float)
    n = dpi.shape
    a = scipy.fft.dctn(mobility * dpi, type=2)
    b = scipy.fft.dctn(mobility, type=2)
    # the discrete Laplacian's symbol over dx^2: (1 - cos q dx) / dx^2 -> q^2 / 2
    symbol = sum(np.meshgrid(*[(1 - np.cos(np.pi * np.arange(m) / m)) / dx**2 for m in n], indexing="ij"))
    bound = float(np.max(mobility * np.maximum(dpi, 0.0)))  # no average exceeds it
    best, k, k_min = 0.0, np.pi / dx, np.pi / (max(n) * dx)
    while k >= k_min and k * k * bound > best:
        g = np.exp(-symbol * (width / k) ** 2)
        rate = k * k * (scipy.fft.idctn(a * g, type=2) - contact_modulus * k / 2 * scipy.fft.idctn(b * g, type=2))
        best = max(best, float(rate.max()))
        k /= ratio
    return best


def defect_field(X, Y, background, defect_energy, radius, edge_width, centre=(0.0, 0.0)):
    """Spreading energy W(x, y) (J/m^2) with a chemical defect: a disc of ``radius`` (m) about
    ``centre`` where W is ``defect_energy``, joined to ``background`` (number or field) by the
    C2 smoothed Heaviside of the pillars over ``edge_width`` (m):
    ``W = W_0 + (W_d - W_0) f_hs(2 (radius - |r - r_d|) / edge_width)``."""
    from elastic.topography import smoothed_heaviside

    r = np.hypot(X - centre[0], Y - centre[1])
    weight = smoothed_heaviside(2.0 * (radius - r) / edge_width) if edge_width > 0 else (r < radius) * 1.0
    return background + (defect_energy - background) * weight


def contact_angle_field(X, Y, mean, jitter, correlation, seed=0):
    """A smooth random contact-angle field (deg) on the grid ``X, Y`` (m): ``mean`` plus a
    zero-mean Gaussian random field of standard deviation ``jitter`` (deg; mean and standard
    deviation exact over the grid) with Gaussian correlation ``exp(-|dr|^2 / correlation^2)``
    (m), seeded; made by filtering white noise with FFT (periodic over the grid), clipped into
    [1, 179] deg."""
    if jitter == 0:
        return np.full(np.shape(X), float(mean))
    dx = X[1, 0] - X[0, 0]
    noise = np.random.default_rng(seed).standard_normal(np.shape(X))
    kx = 2 * np.pi * np.fft.fftfreq(X.shape[0], dx)
    ky = 2 * np.pi * np.fft.fftfreq(X.shape[1], dx)
    k2 = kx[:, None] ** 2 + ky[None, :] ** 2
    # amplitude filter exp(-k^2 l^2 / 8): its square is the spectrum of exp(-r^2 / l^2)
    field = np.fft.ifft2(np.fft.fft2(noise) * np.exp(-k2 * correlation**2 / 8)).real
    # exactly the requested mean and standard deviation over the grid
    field -= field.mean()
    field *= jitter / field.std()
    return np.clip(mean + field, 1.0, 179.0)


def adhesion_from_config(X, Y, wetting, defect, seed=0):
    """Spreading energy (J/m^2, number or field on ``X, Y``) of a ``[wetting]`` and ``[defect]``
    pair of config sections: ``gamma_L (1 - cos theta)`` of the contact-angle field (or
    ``wetting.adhesion_energy``), then the defect if enabled."""
    if wetting.contact_angle_jitter > 0:
        theta = contact_angle_field(X, Y, wetting.contact_angle, wetting.contact_angle_jitter,
                                    wetting.contact_angle_correlation, seed)
        energy = spreading_energy(theta, wetting.surface_tension)
        if wetting.adhesion_energy > 0:
            energy *= wetting.adhesion_energy / wetting.spreading_energy
    else:
        energy = wetting.spreading_energy
    if defect.enabled:
        energy = defect_field(X, Y, energy, defect.spreading_energy(wetting.surface_tension), defect.radius,
                              defect.edge_width, (defect.x, defect.y))
    return energy
