"""Reference solutions of thin-film flows (SI units), used by the tests: analytic squeeze
flows and the exact linear growth rate of a film unstable in a band.

Lubrication (Reynolds) theory; the liquid is Newtonian with viscosity ``eta`` (Pa s).
"""

import numpy as np


def taylor_force(viscosity, sphere_radius, gap, gap_rate):
    """Force on a rigid sphere approaching a plane (Taylor): ``F = 6 pi eta R^2 (-dh/dt) / h`` (N)."""
    return 6 * np.pi * viscosity * sphere_radius**2 * (-gap_rate) / gap


def taylor_gap(time, initial_gap, viscosity, sphere_radius, force):
    """Central gap of a rigid sphere under constant ``force``: ``h = h0 exp(-F t / (6 pi eta R^2))`` (m)."""
    return initial_gap * np.exp(-force * np.asarray(time) / (6 * np.pi * viscosity * sphere_radius**2))


def taylor_pressure(r, viscosity, sphere_radius, gap, gap_rate):
    """Film pressure under the approaching sphere, ``p = 3 eta R (-dh/dt) / (h + r^2/2R)^2`` (Pa)."""
    return 3 * viscosity * sphere_radius * (-gap_rate) / (gap + np.asarray(r) ** 2 / (2 * sphere_radius)) ** 2



def band_growth_rate(dpi, mobility, contact_modulus, dx, wavenumbers_y):
    """The exact largest growth rate (1/s) of the linearised film equation on a film that
    varies in x only (periodic, cells of ``dx`` m; ``dpi`` Pi'(x) in Pa/m, ``mobility`` M in
    m^3/(Pa s), a number), over the modes ``f(x) exp(i k_y y)`` with ``k_y`` in
    ``wavenumbers_y`` (rad/m)::

        sigma f = d/dx(M d/dx P f) - M k_y^2 P f,    P f = (E*/2) |k| f - Pi'(x) f,   |k| = sqrt(k_x^2 + k_y^2)

    (on a uniform film, ``sigma = M k^2 (Pi' - E* k / 2)``). The largest real part of the
    eigenvalues of the spectral (Fourier) matrix, for each ``k_y``; returns ``(sigma, k_y)``.
    A numerical reference for the spinodal step limit's estimate, not an analytic one."""
    dpi = np.asarray(dpi, dtype=float)
    n = dpi.size
    kx = 2 * np.pi * np.fft.fftfreq(n, dx)
    eye = np.eye(n)
    spectrum = np.fft.fft(eye, axis=0)

    def ddx(a):
        return np.fft.ifft(1j * kx[:, None] * np.fft.fft(a, axis=0), axis=0).real

    best = (-np.inf, None)
    for ky in wavenumbers_y:
        k = np.sqrt(kx**2 + ky**2)
        p = np.fft.ifft(contact_modulus / 2 * k[:, None] * spectrum, axis=0).real - dpi[:, None] * eye
        rate = np.linalg.eigvals(ddx(mobility * ddx(p)) - ky**2 * mobility * p).real.max()
        best = max(best, (float(rate), float(ky)), key=lambda v: v[0])
    return best
