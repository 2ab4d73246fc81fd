"""Closed-form draft estimates for quick screening beside the DEM draft."""

from soilbin.analytic.godwin_odogherty import (
    REGIME_CRESCENT,
    REGIME_LATERAL,
    NarrowTineDraft,
    godwin_odogherty_draft,
)
from soilbin.analytic.wedge import SoilStrength, WedgeFactors, compute_wedge_draft

__all__ = [
    "REGIME_CRESCENT",
    "REGIME_LATERAL",
    "NarrowTineDraft",
    "SoilStrength",
    "WedgeFactors",
    "compute_wedge_draft",
    "godwin_odogherty_draft",
]
