"""Reece (1965) earthmoving equation for a wide blade failing a plane soil wedge.

Per unit width ``P = γ d² N_γ + c d N_c + q d N_q + c_a d N_ca`` acts on the blade at the
soil–metal friction angle δ from its normal, so its horizontal component is
``H = P sin(α + δ) + c_a d cot α`` (the adhesion along the blade face). With
``den = cos(α+δ) + sin(α+δ) cot(β+φ)``:
``N_γ = (cot α + cot β) / (2 den)``, ``N_c = (1 + cot β cot(β+φ)) / den``,
``N_q = (cot α + cot β) / den``, ``N_ca = (1 − cot α cot(β+φ)) / den``; the failure-plane angle
β (to the horizontal) is the one that minimises the force. The factors are Hettiaratchi &
Reece's plane-wedge forms as given in docs/methods.md; they reduce to Rankine's passive
pressure for a smooth vertical wall (α = 90°, δ = c = 0: ``H = γ d² K_p / 2``), which the tests
check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from soilbin.errors import InputError

GRAVITY = 9.81
"""Standard gravity, m/s²."""


@dataclass(frozen=True)
class SoilStrength:
    """Soil and soil–tool strength for closed-form models (SI).

    Attributes
    ----------
    bulk_density : kg/m³ (unit weight γ = ρ g).
    cohesion : Pa.
    friction_angle_deg : internal friction angle φ, degrees.
    soil_metal_friction_deg : δ, degrees.
    adhesion : c_a, Pa.
    surcharge : q, Pa, on the surface ahead of the tool.
    """

    bulk_density: float
    cohesion: float
    friction_angle_deg: float
    soil_metal_friction_deg: float
    adhesion: float = 0.0
    surcharge: float = 0.0

    def __post_init__(self):
        if not self.bulk_density >= 0:
            raise InputError("bulk_density", self.bulk_density, "≥ 0 kg/m³")
        for name in ("cohesion", "adhesion", "surcharge"):
            if not getattr(self, name) >= 0:
                raise InputError(name, getattr(self, name), "≥ 0 Pa")
        if not 0 <= self.friction_angle_deg < 90:
            raise InputError("friction_angle_deg", self.friction_angle_deg, "in [0, 90) degrees")
        if not 0 <= self.soil_metal_friction_deg < 90:
            raise InputError(
                "soil_metal_friction_deg", self.soil_metal_friction_deg, "in [0, 90) degrees"
            )

    @property
    def unit_weight(self) -> float:
        """γ = ρ g, N/m³."""
        return self.bulk_density * GRAVITY


@dataclass(frozen=True)
class WedgeFactors:
    """Dimensionless N-factors of the wedge at failure-plane angle ``beta_deg``."""

    beta_deg: float
    n_gamma: float
    n_c: float
    n_q: float
    n_ca: float


def compute_wedge_factors(rake_angle_deg: float, beta_deg: float, soil: SoilStrength):
    """N-factors of a plane wedge for a given failure-plane angle β.

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 0.0, 30.0, 0.0)
    >>> round(compute_wedge_factors(90.0, 30.0, soil).n_gamma, 4)   # Rankine K_p / 2 = 1.5
    1.5
    """
    a, b = np.radians(rake_angle_deg), np.radians(beta_deg)
    phi, delta = np.radians(soil.friction_angle_deg), np.radians(soil.soil_metal_friction_deg)
    cot = lambda t: np.cos(t) / np.sin(t)  # noqa: E731
    den = np.cos(a + delta) + np.sin(a + delta) * cot(b + phi)
    return WedgeFactors(
        beta_deg=float(beta_deg),
        n_gamma=float((cot(a) + cot(b)) / (2 * den)),
        n_c=float((1 + cot(b) * cot(b + phi)) / den),
        n_q=float((cot(a) + cot(b)) / den),
        n_ca=float((1 - cot(a) * cot(b + phi)) / den),
    )


def find_critical_wedge(depth: float, rake_angle_deg: float, soil: SoilStrength, force_of):
    """The failure-plane angle minimising ``force_of(factors)``; returns the WedgeFactors.

    β is searched over (1°, 89° − φ) where the wedge is statically admissible (den > 0).

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 0.0, 30.0, 0.0)
    >>> round(find_critical_wedge(0.2, 90.0, soil, lambda f: f.n_gamma).beta_deg, 2)
    30.0
    """
    if not 0 < rake_angle_deg < 180:
        raise InputError("rake_angle_deg", rake_angle_deg, "in (0, 180) degrees")
    upper = 89.0 - soil.friction_angle_deg

    def objective(beta):
        factors = compute_wedge_factors(rake_angle_deg, beta, soil)
        den_ok = np.isfinite(factors.n_q) and factors.n_q > 0
        return force_of(factors) if den_ok else np.inf

    best = minimize_scalar(
        objective, bounds=(1.0, upper), method="bounded", options={"xatol": 1e-6}
    )
    return compute_wedge_factors(rake_angle_deg, float(best.x), soil)


def compute_wedge_draft(depth: float, width: float, rake_angle_deg: float, soil: SoilStrength):
    """Horizontal force of a wide blade (Reece), N, and the critical wedge.

    Parameters
    ----------
    depth : float, m. width : float, m. rake_angle_deg : α, degrees to the horizontal.
    soil : SoilStrength.

    Returns
    -------
    (float, WedgeFactors) — horizontal force H = w [P sin(α+δ) + c_a d cot α], N.

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 0.0, 30.0, 0.0)
    >>> round(compute_wedge_draft(0.2, 1.0, 90.0, soil)[0], 1)   # γ d² K_p / 2
    882.9
    """
    if not depth >= 0:
        raise InputError("depth", depth, "≥ 0 m")
    if not width > 0:
        raise InputError("width", width, "> 0 m")
    if depth == 0:
        return 0.0, compute_wedge_factors(rake_angle_deg, 45.0, soil)
    a = np.radians(rake_angle_deg)
    delta = np.radians(soil.soil_metal_friction_deg)

    def p_of(f):
        return (
            soil.unit_weight * depth**2 * f.n_gamma
            + soil.cohesion * depth * f.n_c
            + soil.surcharge * depth * f.n_q
            + soil.adhesion * depth * f.n_ca
        )

    factors = find_critical_wedge(depth, rake_angle_deg, soil, p_of)
    h = p_of(factors) * np.sin(a + delta) + soil.adhesion * depth * np.cos(a) / np.sin(a)
    return float(width * h), factors
