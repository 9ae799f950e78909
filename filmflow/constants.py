"""The parameters of the paper's cases (Langmuir 2020), SI units: the one home of these numbers
for the configuration's defaults (filmflow.config) and the paper's cases (filmflow.paper).
The elastomer's and the pillar array's are elastic.constants', re-exported here. Light: it
imports nothing else, so the configuration can take its defaults from it."""

from elastic.constants import PILLAR_EDGE, PILLAR_HEIGHT, PILLAR_RADIUS, POISSON, YOUNG

__all__ = ["YOUNG", "POISSON", "PILLAR_RADIUS", "PILLAR_HEIGHT", "PILLAR_EDGE", "VISCOSITY", "SURFACE_TENSION",
           "CONTACT_ANGLE", "DEFECT_CONTACT_ANGLE", "DEFECT_RADIUS", "CONTACT_OVER_RADIUS"]

#: Dynamic viscosity eta of the liquid (Pa s).
VISCOSITY = 0.2646
#: Surface tension gamma_L of the liquid (N/m).
SURFACE_TENSION = 0.022
#: Equilibrium contact angle theta on the substrate (deg). With gamma_L it sets the spreading
#: energy W = gamma_L (1 - cos theta); the paper gives neither, these are the project's choice
#: (docs/calibration.md).
CONTACT_ANGLE = 30.0
#: Contact angle theta_d (deg) on the paper's chemical defect, and its radius (m).
DEFECT_CONTACT_ANGLE = 90.0
DEFECT_RADIUS = 5e-6
#: a/R of the paper's contact (a = 250 um, R = 2 mm): keeps the Hertz peak pressure
#: p0 = 2 E* a / (pi R) = 145 kPa at any contact radius a.
CONTACT_OVER_RADIUS = 0.125
