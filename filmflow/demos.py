"""The built-in demos as configurations (``filmflow demo --case NAME`` runs them)::

    import filmflow
    result = filmflow.run(filmflow.demos.dewetting(), out="dewetting")

- :func:`squeeze`: squeeze-out from a Hertz start onto a pillar array, fully wetting (no dry
  spot), 17 steps to 3 ms, about 15 s.
- :func:`dewetting`: a dry spot nucleating at a chemical defect and growing on a pillar array
  until it reaches the contact-spot edge, resolved (no ResolutionWarning), under a minute.
"""

from .config import demo_config
from .paper import case_config

DEWETTING_SETTINGS = {
    # the paper's material, array heights and radii, defect and contact pressure p0 = 145 kPa
    # (a/R = 0.125) on a small contact a = 25 um. h* = 70 nm makes the contact-line zone
    # E* h*^2 / W = 3.0 um, 2.2 cells of dx = 1.37 um; the pillar edge s_p = 5.6 um spans 4.1
    # cells. d_p = 15 um (the paper's densest array) puts 3 pillars across the contact radius.
    "contact_radius": 25e-6, "edge_width": 5.6e-6, "dx": 1.4e-6, "precursor": 70e-9, "end": 1.5,
    "dt_max": 0.05, "linear_tolerance": 1e-1,
}
DEWETTING_PERIOD = 15e-6


def squeeze():
    """Squeeze-out onto a pillar array, no wetting (see :func:`filmflow.config.demo_config`)."""
    return demo_config()


def dewetting():
    """Dewetting on a pillar array (d_p = 15 um, r_p = 3.5 um, h_p = 1 um) under a soft sphere
    at p0 = 145 kPa (a = 25 um, R = 0.2 mm), theta = 30 deg with a 5 um defect of 90 deg at
    the origin; stops when the dry spot reaches the contact-spot edge, a snapshot every step.
    Measured on 2 cores: nucleation at t = 0.036 s, the edge at 0.22 s, 96 steps (18 rejected),
    48 s wall with the figures."""
    return case_config(DEWETTING_PERIOD, DEWETTING_SETTINGS)


DEMOS = {"squeeze": squeeze, "dewetting": dewetting}
