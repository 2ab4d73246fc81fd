"""Narrow-tine draft after Godwin & Spoor (1977) and Godwin & O'Dogherty (2007).

A narrow tine (depth/width large) fails the soil in two ways: above a **critical depth** d_c the
soil is lifted forward and upward as a wedge with two side crescents; below it the soil flows
sideways around the tine (lateral failure) without reaching the surface. The model here:

- **Crescent (upward) failure** over a depth ``d_u = min(d, d_c)`` (Godwin & O'Dogherty's
  integrated form, docs/methods.md):
  ``P = (γ d_u² N_γ + c d_u N_c + q d_u N_q + c_a d_u N_ca)(w + d_u (m − (m − 1)/3))
  + (γ v²/g) N_a d_u (w + 0.6 d_u)``, ``H_c = P sin(α + δ) + c_a d_u w cot α``, with the plane
  wedge N-factors of :mod:`soilbin.analytic.wedge`, the rupture-distance ratio
  ``m = cot α + cot β`` (McKyes' forward rupture distance r = d (cot α + cot β)), the McKyes
  acceleration factor ``N_a = (tan β + cot(β+φ)) / [(cos(α+δ) + sin(α+δ) cot(β+φ))
  (1 + tan β cot α)]`` and β chosen to minimise P.
- **Lateral failure** from d_c to d: the soil in front of the tine fails like a deep strip
  footing turned on its side, with horizontal stress ``σ_h(z) = (γ z + q) N_q' + c N_c'`` on the
  tine face; ``H_l = w [γ N_q' (d² − d_c²)/2 + (q N_q' + c N_c')(d − d_c)]``. Godwin & Spoor use
  Meyerhof's deep-footing factors; here the Prandtl–Reissner factors
  ``N_q' = e^{π tan φ} tan²(45° + φ/2)``, ``N_c' = (N_q' − 1) cot φ`` (``2 + π`` at φ = 0) stand
  in for them.
- **Critical depth**: the depth at which one more increment of depth costs the same force in both
  mechanisms, ``dH_c/dd = w σ_h(d)``; the soil fails in the mechanism needing less force.

What is verified and what is not: the Reece/Hettiaratchi factors are checked against Rankine's
passive pressure (tests); the crescent form is the one in docs/methods.md, marked "(verify)"
there and not checked against the 2007 paper here; the lateral factors and the critical-depth
rule are this module's reconstruction of Godwin & Spoor's method, not their exact charts.
Treat the result as a screening estimate beside the DEM draft, not as a validation target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from soilbin.analytic.wedge import GRAVITY, SoilStrength, WedgeFactors, find_critical_wedge
from soilbin.errors import InputError

REGIME_CRESCENT = "crescent (upward) failure over the full depth"
REGIME_LATERAL = "crescent failure above the critical depth, lateral failure below it"


@dataclass(frozen=True)
class NarrowTineDraft:
    """Godwin–O'Dogherty draft estimate (SI).

    Attributes
    ----------
    draft_force : N — total horizontal force H = crescent_force + lateral_force.
    crescent_force : N — from the upward-failing wedge and crescents above min(d, d_c).
    lateral_force : N — from the lateral failure between d_c and d (0 above d_c).
    critical_depth : m.
    regime : str — REGIME_CRESCENT or REGIME_LATERAL.
    beta_deg : failure-plane angle of the crescent wedge, degrees.
    rupture_ratio : m = r / d_u, forward rupture distance over crescent depth.
    """

    draft_force: float
    crescent_force: float
    lateral_force: float
    critical_depth: float
    regime: str
    beta_deg: float
    rupture_ratio: float


def compute_lateral_factors(friction_angle_deg: float) -> tuple[float, float]:
    """Lateral-failure factors (N_q', N_c') from the Prandtl–Reissner bearing-capacity forms.

    Examples
    --------
    >>> [round(f, 2) for f in compute_lateral_factors(30.0)]
    [18.4, 30.14]
    """
    phi = np.radians(friction_angle_deg)
    n_q = float(np.exp(np.pi * np.tan(phi)) * np.tan(np.pi / 4 + phi / 2) ** 2)
    n_c = float((n_q - 1) / np.tan(phi)) if phi > 0 else 2 + np.pi
    return n_q, n_c


def compute_crescent_force(
    depth: float, width: float, rake_angle_deg: float, soil: SoilStrength, speed: float = 0.0
) -> tuple[float, WedgeFactors]:
    """Horizontal force of crescent (upward) failure to ``depth``, N, and its critical wedge.

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 0.0, 30.0, 0.0)
    >>> round(compute_crescent_force(0.1, 0.05, 90.0, soil)[0], 1)
    39.2
    """
    if depth == 0:
        return 0.0, find_critical_wedge(1.0, rake_angle_deg, soil, lambda f: f.n_q)
    a = np.radians(rake_angle_deg)
    phi = np.radians(soil.friction_angle_deg)
    delta = np.radians(soil.soil_metal_friction_deg)
    gamma = soil.unit_weight

    def p_of(f: WedgeFactors) -> float:
        b = np.radians(f.beta_deg)
        m = 1 / np.tan(a) + 1 / np.tan(b)
        wedge = (
            gamma * depth**2 * f.n_gamma
            + soil.cohesion * depth * f.n_c
            + soil.surcharge * depth * f.n_q
            + soil.adhesion * depth * f.n_ca
        )
        den = np.cos(a + delta) + np.sin(a + delta) / np.tan(b + phi)
        n_a = (np.tan(b) + 1 / np.tan(b + phi)) / (den * (1 + np.tan(b) / np.tan(a)))
        inertia = gamma * speed**2 / GRAVITY * n_a * depth * (width + 0.6 * depth)
        return wedge * (width + depth * (m - (m - 1) / 3)) + inertia

    factors = find_critical_wedge(depth, rake_angle_deg, soil, p_of)
    force = p_of(factors) * np.sin(a + delta) + soil.adhesion * depth * width / np.tan(a)
    return float(force), factors


def compute_lateral_force(
    depth: float, critical_depth: float, width: float, soil: SoilStrength
) -> float:
    """Horizontal force of lateral failure between ``critical_depth`` and ``depth``, N.

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 10000.0, 0.0, 0.0)
    >>> round(compute_lateral_force(0.3, 0.1, 0.05, soil), 1)    # c (2 + π) w Δd + γ w Δd²/2
    543.6
    """
    if depth <= critical_depth:
        return 0.0
    n_q, n_c = compute_lateral_factors(soil.friction_angle_deg)
    span = depth - critical_depth
    return float(
        width
        * (
            soil.unit_weight * n_q * (depth**2 - critical_depth**2) / 2
            + (soil.surcharge * n_q + soil.cohesion * n_c) * span
        )
    )


def find_critical_depth(
    width: float, rake_angle_deg: float, soil: SoilStrength, speed: float = 0.0
) -> float:
    """Depth where crescent and lateral failure cost the same force per unit depth, m.

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 10000.0, 30.0, 30.0)
    >>> 0.05 < find_critical_depth(0.025, 35.0, soil) < 0.3
    True
    """
    n_q, n_c = compute_lateral_factors(soil.friction_angle_deg)
    step = 1e-4 * (1 + width)

    def excess(d: float) -> float:
        upper = compute_crescent_force(d + step, width, rake_angle_deg, soil, speed)[0]
        lower = compute_crescent_force(max(d - step, 0.0), width, rake_angle_deg, soil, speed)[0]
        marginal = (upper - lower) / (d + step - max(d - step, 0.0))
        lateral = width * ((soil.unit_weight * d + soil.surcharge) * n_q + soil.cohesion * n_c)
        return marginal - lateral

    if excess(step) >= 0:
        return 0.0
    high = max(width, 0.01)
    while excess(high) < 0:
        high *= 2
        if high > 1e4:
            return float("inf")
    return float(brentq(excess, step, high, xtol=1e-7))


def godwin_odogherty_draft(
    depth: float,
    width: float,
    rake_angle_deg: float,
    soil: SoilStrength,
    speed: float = 0.0,
) -> NarrowTineDraft:
    """Draft of a narrow tine with the critical depth and the failure regime reported.

    Parameters
    ----------
    depth : float, m — working depth of the tine tip.
    width : float, m — tine (or share) width.
    rake_angle_deg : float — α, degrees from the horizontal (90 = vertical tine).
    soil : SoilStrength.
    speed : float, m/s — forward speed (inertia term).

    Examples
    --------
    >>> soil = SoilStrength(1500.0, 10000.0, 30.0, 35.0, adhesion=2000.0)
    >>> result = godwin_odogherty_draft(0.224, 0.04, 35.0, soil, speed=1.34)
    >>> result.regime == REGIME_LATERAL, result.critical_depth < 0.224
    (True, True)
    """
    if not depth >= 0:
        raise InputError("depth", depth, "≥ 0 m")
    if not width > 0:
        raise InputError("width", width, "> 0 m")
    if not speed >= 0:
        raise InputError("speed", speed, "≥ 0 m/s")
    critical = find_critical_depth(width, rake_angle_deg, soil, speed)
    upper = min(depth, critical)
    crescent, factors = compute_crescent_force(upper, width, rake_angle_deg, soil, speed)
    lateral = compute_lateral_force(depth, critical, width, soil)
    a, b = np.radians(rake_angle_deg), np.radians(factors.beta_deg)
    return NarrowTineDraft(
        draft_force=crescent + lateral,
        crescent_force=crescent,
        lateral_force=lateral,
        critical_depth=critical,
        regime=REGIME_CRESCENT if depth <= critical else REGIME_LATERAL,
        beta_deg=factors.beta_deg,
        rupture_ratio=float(1 / np.tan(a) + 1 / np.tan(b)),
    )
