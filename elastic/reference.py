"""Analytic reference solutions of elastic half-space and layer problems (SI units).

Used by the tests and available to users. ``E*`` is the contact modulus
``E / (1 - nu^2)``; displacements are positive into the body under a positive
(compressive) normal traction. References: K. L. Johnson, *Contact Mechanics* (1985),
ch. 3 and 13; Sneddon, Int. J. Eng. Sci. 3, 47 (1965); Westergaard, J. Appl. Mech. 6,
A49 (1939).
"""

import numpy as np


def contact_modulus(young, poisson):
    """Plane-strain (contact) modulus ``E* = E / (1 - nu^2)`` in Pa."""
    return young / (1.0 - poisson**2)


def boussinesq_disc_displacement(r, pressure, radius, contact_modulus):
    """Normal displacement under uniform ``pressure`` on a disc of ``radius`` (Johnson 3.39-3.40).

    ``w = 4 p a E(r/a) / (pi E*)`` inside, ``w = 4 p r [E(a/r) - (1 - a^2/r^2) K(a/r)] / (pi E*)``
    outside (complete elliptic integrals of modulus r/a or a/r). Centre ``2 p a / E*``,
    edge ``4 p a / (pi E*)``.
    """
    import scipy.special  # here: the module stays light for filmflow's configuration

    r = np.abs(np.asarray(r, dtype=float))
    a = radius
    inside = r <= a
    m_in = np.where(inside, (r / a) ** 2, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        m_out = np.where(inside, 0.0, (a / np.where(inside, 1.0, r)) ** 2)
    w_in = 4 * pressure * a * scipy.special.ellipe(m_in) / (np.pi * contact_modulus)
    w_out = 4 * pressure * r * (scipy.special.ellipe(m_out) - (1 - m_out) * scipy.special.ellipk(m_out)) / (
        np.pi * contact_modulus)
    return np.where(inside, w_in, w_out)


def boussinesq_disc_radial_displacement(r, pressure, radius, young, poisson):
    """In-plane (radial) displacement under uniform ``pressure`` on a disc (Johnson 3.41).

    ``u_r = -(1 - 2nu)(1 + nu) p r / (2 E)`` for r <= a and ``-(1 - 2nu)(1 + nu) p a^2 / (2 E r)``
    outside; negative = towards the centre.
    """
    r = np.abs(np.asarray(r, dtype=float))
    c = -(1 - 2 * poisson) * (1 + poisson) * pressure / (2 * young)
    with np.errstate(divide="ignore"):
        return np.where(r <= radius, c * r, c * radius**2 / np.where(r == 0, 1.0, r))


def hertz_contact_radius(force, sphere_radius, contact_modulus):
    """Hertz contact radius ``a = (3 F R / (4 E*))^(1/3)`` (m)."""
    return (3 * force * sphere_radius / (4 * contact_modulus)) ** (1 / 3)


def hertz_peak_pressure(contact_radius, sphere_radius, contact_modulus):
    """Hertz peak pressure ``p0 = 2 E* a / (pi R)`` (Pa)."""
    return 2 * contact_modulus * contact_radius / (np.pi * sphere_radius)


def hertz_force(contact_radius, sphere_radius, contact_modulus):
    """Hertz load ``F = 4 E* a^3 / (3 R)`` (N)."""
    return 4 * contact_modulus * contact_radius**3 / (3 * sphere_radius)


def hertz_approach(contact_radius, sphere_radius):
    """Hertz approach ``delta = a^2 / R`` (m): how far the sphere's apex moves into the body."""
    return contact_radius**2 / sphere_radius


def hertz_gap(r, force, sphere_radius, contact_modulus):
    """Gap (m) between the sphere pressed by ``force`` (Hertz) and the plane it touches:
    ``r^2 / (2R) - delta + w(r)``, zero (to rounding) inside the contact, positive outside."""
    a = hertz_contact_radius(force, sphere_radius, contact_modulus)
    p0 = hertz_peak_pressure(a, sphere_radius, contact_modulus)
    return r**2 / (2 * sphere_radius) - hertz_approach(a, sphere_radius) + hertz_displacement(r, p0, a,
                                                                                            contact_modulus)


def hertz_pressure(r, peak_pressure, contact_radius):
    """Hertz pressure ``p = p0 sqrt(1 - r^2/a^2)`` inside the contact, 0 outside (Pa)."""
    s = 1 - (np.asarray(r, dtype=float) / contact_radius) ** 2
    return peak_pressure * np.sqrt(np.clip(s, 0.0, None))


def hertz_displacement(r, peak_pressure, contact_radius, contact_modulus):
    """Normal displacement under the Hertz pressure (Johnson 3.42-3.43).

    Inside: exactly quadratic, ``w = pi p0 (2 a^2 - r^2) / (4 a E*)``. Outside:
    ``w = p0 [(2 a^2 - r^2) asin(a/r) + a sqrt(r^2 - a^2)] / (2 a E*)``.
    """
    r = np.abs(np.asarray(r, dtype=float))
    a = contact_radius
    inside = r <= a
    ro = np.where(inside, a, r)
    w_out = peak_pressure * ((2 * a**2 - ro**2) * np.arcsin(a / ro) + a * np.sqrt(ro**2 - a**2)) / (
        2 * a * contact_modulus)
    w_in = np.pi * peak_pressure * (2 * a**2 - r**2) / (4 * a * contact_modulus)
    return np.where(inside, w_in, w_out)


def sneddon_punch_force(indentation, radius, contact_modulus):
    """Load on a rigid flat cylindrical punch, ``F = 2 a E* d`` (N)."""
    return 2 * radius * contact_modulus * indentation


def sneddon_punch_pressure(r, indentation, radius, contact_modulus):
    """Punch pressure ``p = E* d / (pi sqrt(a^2 - r^2))`` for r < a, 0 outside (Pa)."""
    r = np.asarray(r, dtype=float)
    inside = r < radius
    s = np.where(inside, radius**2 - r**2, 1.0)
    return np.where(inside, contact_modulus * indentation / (np.pi * np.sqrt(s)), 0.0)


def sneddon_punch_displacement(r, indentation, radius):
    """Surface displacement of the punch problem: ``d`` inside, ``(2 d / pi) asin(a / r)`` outside."""
    r = np.abs(np.asarray(r, dtype=float))
    ro = np.where(r <= radius, radius, r)
    return np.where(r <= radius, indentation, 2 * indentation / np.pi * np.arcsin(radius / ro))


def fourier_mode_displacement(amplitude, wavenumber, contact_modulus, thickness=None, poisson=None):
    """Displacement amplitude of the traction mode ``q = amplitude cos(k . r)``.

    Half-space: ``2 q0 / (E* k)``; layer of ``thickness`` H bonded to a rigid base
    (frictionless top): multiplied by ``S(kH)`` (see :func:`layer_shape_factor`).
    """
    w = 2 * amplitude / (contact_modulus * wavenumber)
    if thickness is not None:
        w = w * layer_shape_factor(wavenumber * thickness, poisson)
    return w


def layer_shape_factor(kh, poisson):
    """Layer correction ``S(x) = [(3-4nu) sinh 2x - 2x] / [(3-4nu) cosh 2x + 2x^2 + 5 - 12nu + 8nu^2]``,
    written directly with float64 hyperbolics (no cancellation guards: use moderate kH)."""
    x = np.asarray(kh, dtype=float)
    a = 3 - 4 * poisson
    return (a * np.sinh(2 * x) - 2 * x) / (a * np.cosh(2 * x) + 2 * x**2 + 5 - 12 * poisson + 8 * poisson**2)


def thin_layer_compliance(wavenumber, thickness, young, poisson):
    """Thin-layer limit (kH -> 0) of ``w_hat / q_hat`` for a layer bonded to a rigid base.

    Compressible: uniaxial strain, ``H (1 + nu)(1 - 2nu) / (E (1 - nu))``.
    Incompressible (nu = 1/2): lubrication-like squeeze of the layer with a no-slip base and
    a shear-free top, ``H^3 k^2 / (3 mu)`` with ``mu = E / (2 (1 + nu))``.
    """
    if poisson == 0.5:
        mu = young / (2 * (1 + poisson))
        return thickness**3 * wavenumber**2 / (3 * mu)
    return thickness * (1 + poisson) * (1 - 2 * poisson) / (young * (1 - poisson))


def westergaard_mean_pressure(contact_half_width, wavelength, amplitude, contact_modulus):
    """Mean pressure for a 1D sinusoidal indenter ``z = amplitude (1 - cos(2 pi x / lambda))``
    in partial contact over ``|x| < a`` (Westergaard; Johnson 13.2):
    ``p_mean = p* sin^2(pi a / lambda)``, ``p* = pi E* amplitude / lambda`` (full-contact pressure)."""
    p_star = np.pi * contact_modulus * amplitude / wavelength
    return p_star * np.sin(np.pi * contact_half_width / wavelength) ** 2


def westergaard_pressure(x, contact_half_width, wavelength, amplitude, contact_modulus):
    """Westergaard contact pressure
    ``p = 2 p* cos(pi x / lambda) sqrt(sin^2(pi a / lambda) - sin^2(pi x / lambda))`` for ``|x| < a``."""
    p_star = np.pi * contact_modulus * amplitude / wavelength
    s2 = np.sin(np.pi * contact_half_width / wavelength) ** 2 - np.sin(np.pi * np.asarray(x) / wavelength) ** 2
    return np.where(s2 > 0, 2 * p_star * np.cos(np.pi * np.asarray(x) / wavelength) * np.sqrt(np.clip(s2, 0, None)),
                    0.0)
