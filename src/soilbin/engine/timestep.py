"""Time step: the Rayleigh criterion and the HSCM contact periods
(docs/contact_models.md, "Time step").

- Rayleigh: T_R = π R_min √(ρ/G) / (0.1631 ν + 0.8766).
- Contact period of the stiffest branch: T_c = 2π √(m*/K2), K2 = 5 R* min(Y) / e², for the
  smallest particles (particle pairs: R* = R/2, m* = m/2; against geometry: R*, m* of the
  particle).

Default Δt = min(0.2 T_R, T_c / n) with n = 20 steps per unloading period. Velocity Verlet
returns the unloading branch's energy with a relative error ≈ (2π/n)²/8, so the restitution of
an impact is within ≈ 1.2 % of e at n = 20 and 0.2 % at n = 50: raise
``steps_per_contact_period`` where restitution must be exact to 1e-3. The stable limit is
T_c / 8: a single spring is stable up to T_c/π, and a particle pressed by up to ~12 neighbours
stiffens its highest mode by up to √(12/2) ≈ 2.45, giving T_c/7.7. A requested Δt above the
limit is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from soilbin.errors import InputError


@dataclass(frozen=True)
class TimeStep:
    """The chosen time step and the quantities it came from (all in s)."""

    dt: float
    rayleigh: float
    contact_period: float
    stable_limit: float
    default: float


def rayleigh_time(radius_min, density, shear_modulus, poisson_ratio) -> float:
    """Rayleigh time T_R, s.

    Examples
    --------
    >>> round(rayleigh_time(0.0038, 2000.0, 1e6, 0.4) * 1e4, 3)
    5.669
    """
    return (
        math.pi
        * radius_min
        * math.sqrt(density / shear_modulus)
        / (0.1631 * poisson_ratio + 0.8766)
    )


def contact_period(r_star, m_star, k1_per_radius, inv_e2) -> float:
    """Period 2π √(m*/K2) of the HSCM unloading branch, s.

    Examples
    --------
    >>> round(contact_period(0.002, 2.68e-4, 232870.0, 1 / 0.208**2) * 1e3, 3)
    0.991
    """
    k2 = k1_per_radius * r_star * inv_e2
    return 2.0 * math.pi * math.sqrt(m_star / k2)


def choose_time_step(
    radius, mass, material, geometry_materials, table, requested=None, steps_per_contact_period=20.0
) -> TimeStep:
    """Pick Δt for these particles and materials; refuse a requested one above the stable limit.

    Parameters
    ----------
    radius, mass, material : ndarray
        Particle radii (m), masses (kg), material indices.
    geometry_materials : sequence of int or str
        Materials of the geometries in the scene.
    table : soilbin.materials.MaterialTable
    requested : float, optional
        User override, s.
    steps_per_contact_period : float
        n in Δt = T_c / n (≥ 8).
    """
    if not steps_per_contact_period >= 8.0:
        raise InputError("steps_per_contact_period", steps_per_contact_period, ">= 8")
    pairs = table.pair_arrays()
    mats = table.materials
    periods = []
    rayleigh = math.inf
    for a in np.unique(material):
        sel = material == a
        r_min = float(radius[sel].min())
        m_min = float(mass[sel][np.argmin(radius[sel])])
        mat = mats[int(a)]
        rayleigh = min(
            rayleigh, rayleigh_time(r_min, mat.density, mat.shear_modulus, mat.poisson_ratio)
        )
        others = [(int(b), False) for b in np.unique(material)]
        others += [(table.index(b) if isinstance(b, str) else int(b), True)
                   for b in geometry_materials]  # fmt: skip
        for b, against_geometry in others:
            if pairs["defined"][a, b] == 0.0:
                raise InputError("interactions", f"{mats[int(a)].name}-{mats[b].name}", "defined")
            r_star, m_star = (r_min, m_min) if against_geometry else (0.5 * r_min, 0.5 * m_min)
            periods.append(
                contact_period(r_star, m_star, pairs["k1_per_radius"][a, b], pairs["inv_e2"][a, b])
            )
    t_c = min(periods) if periods else math.inf
    default = min(0.2 * rayleigh, t_c / steps_per_contact_period)
    limit = t_c / 8.0
    dt = default
    if requested is not None:
        if not 0.0 < requested <= limit:
            raise InputError("dt", requested, f"in (0, {limit:.3g}] s (stable limit T_c/8)")
        dt = float(requested)
    return TimeStep(dt, rayleigh, t_c, limit, default)
