"""Calibration toolkit: lab-test fits, face-centred CCDs and quadratic response surfaces.

- :mod:`.shear`: Mohr–Coulomb envelopes from direct shear tests (cohesion/adhesion, friction).
- :mod:`.friction`: friction coefficients from inclined-plane tests.
- :mod:`.doe`: face-centred central composite designs.
- :mod:`.rsm`: quadratic response surfaces with ANOVA, lack of fit, hierarchical reduction and
  optimisation to a target response.
- :mod:`.rsm_figures`: contour plots of a response surface.
"""

from soilbin.calibration.doe import face_centred_ccd
from soilbin.calibration.friction import InclineFriction, friction_from_incline
from soilbin.calibration.rsm import ResponseSurface, fit_response_surface, optimize_to_target
from soilbin.calibration.shear import MohrCoulombFit, fit_mohr_coulomb

__all__ = [
    "InclineFriction",
    "MohrCoulombFit",
    "ResponseSurface",
    "face_centred_ccd",
    "fit_mohr_coulomb",
    "fit_response_surface",
    "friction_from_incline",
    "optimize_to_target",
]
