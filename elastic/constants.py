"""The paper's elastomer and pillar array (Langmuir 2020), SI units: the one home of these
numbers for the elastic defaults (:data:`elastic.unitcell.PAPER`, the ``elastic`` command)
and for filmflow's (filmflow.constants re-exports them). Imports nothing."""

#: Young's modulus E of the elastomer (Pa).
YOUNG = 1.365e6
#: Poisson ratio nu of the elastomer (nearly incompressible).
POISSON = 0.499
#: Pillar radius r_p (m).
PILLAR_RADIUS = 3.5e-6
#: Pillar height h_p (m).
PILLAR_HEIGHT = 1e-6
#: Width s_p of the smoothed pillar edge (m).
PILLAR_EDGE = 2.5e-6
#: Stiffness C_f of the pillar-top contact law (Pa m^-3/2).
CONTACT_STIFFNESS = 1e17
