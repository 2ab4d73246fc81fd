"""Particle generation: fill a box or a vertical cylinder with a size distribution, no overlaps.

Particles are placed on a jittered simple-cubic lattice whose spacing exceeds the largest
diameter, so no two spheres overlap whatever the jitter; the result is a loose fill (solid
fraction ≈ 0.40–0.45) that gravity then settles. Radii follow a size factor on the nominal
diameter: uniform, or normal (σ = 0.025) truncated to the range (default 0.95–1.05, the
paper's 7.6–8.4 mm for 8 mm particles).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import truncnorm

from soilbin.engine.state import Particles
from soilbin.errors import InputError

NORMAL_SIZE_SIGMA = 0.025


def size_factors(n, distribution="uniform", size_range=(0.95, 1.05), seed=0) -> np.ndarray:
    """Size factors (diameter / nominal) of *n* particles.

    Examples
    --------
    >>> f = size_factors(1000, "normal", seed=1)
    >>> bool(f.min() >= 0.95 and f.max() <= 1.05)
    True
    """
    lo, hi = size_range
    if not 0.0 < lo <= hi:
        raise InputError("size_range", size_range, "0 < min <= max")
    rng = np.random.default_rng(seed)
    if distribution == "uniform":
        return rng.uniform(lo, hi, n)
    if distribution == "normal":
        mean = 0.5 * (lo + hi)
        a, b = (lo - mean) / NORMAL_SIZE_SIGMA, (hi - mean) / NORMAL_SIZE_SIGMA
        return truncnorm.rvs(a, b, loc=mean, scale=NORMAL_SIZE_SIGMA, size=n, random_state=rng)
    raise InputError("size_distribution", distribution, "'uniform' or 'normal'")


def _jittered_lattice(lo, hi, spacing, d_max, rng):
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    counts = np.floor((hi - lo - d_max) / spacing).astype(int) + 1
    if np.any(counts < 1):
        raise InputError("region", f"{lo.tolist()}..{hi.tolist()}", "larger than one particle")
    axes = [lo[k] + 0.5 * d_max + spacing * np.arange(counts[k]) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    # centre the lattice in the region, then jitter within the free gap
    grid += 0.5 * ((hi - lo) - (d_max + spacing * (counts - 1)))
    gap = spacing - d_max
    return grid + rng.uniform(-0.5 * gap, 0.5 * gap, grid.shape)


def fill_box(
    lo,
    hi,
    diameter,
    density,
    material=0,
    distribution="uniform",
    size_range=(0.95, 1.05),
    spacing_factor=1.1,
    count=None,
    seed=0,
) -> Particles:
    """Fill the box ``lo``–``hi`` (m) with spheres of nominal *diameter* (m), without overlaps.

    Parameters
    ----------
    lo, hi : sequence of 3 floats
        Opposite corners of the box, m.
    diameter : float
        Nominal diameter, m.
    density : float
        Particle density, kg/m³.
    spacing_factor : float
        Lattice spacing over the largest diameter (> 1 leaves room for jitter).
    count : int, optional
        Keep only the lowest *count* sites (fill from the bottom); default: the whole box.
    seed : int
        Seed of the jitter and the sizes.

    Examples
    --------
    >>> p = fill_box([0, 0, 0], [0.1, 0.1, 0.1], 0.008, 2000.0, seed=1)
    >>> len(p), bool(p.position[:, 2].min() >= 0.0)
    (1000, True)
    """
    if not diameter > 0.0:
        raise InputError("diameter", diameter, "> 0")
    if not spacing_factor >= 1.0:
        raise InputError("spacing_factor", spacing_factor, ">= 1")
    rng = np.random.default_rng(seed)
    d_max = diameter * size_range[1]
    sites = _jittered_lattice(lo, hi, spacing_factor * d_max, d_max, rng)
    if count is not None:
        if count > len(sites):
            raise InputError("count", count, f"<= {len(sites)} sites that fit in the box")
        sites = sites[np.argsort(sites[:, 2], kind="stable")[:count]]
    radii = 0.5 * diameter * size_factors(len(sites), distribution, size_range, seed + 1)
    return Particles.from_spheres(sites, radii, density, material)


def fill_cylinder(
    center,
    radius,
    z_range,
    diameter,
    density,
    material=0,
    distribution="uniform",
    size_range=(0.95, 1.05),
    spacing_factor=1.1,
    seed=0,
) -> Particles:
    """Fill a vertical cylinder (axis through *center* (x, y), m) of *radius* between *z_range*.

    Examples
    --------
    >>> p = fill_cylinder((0, 0), 0.045, (0, 0.15), 0.008, 2000.0)
    >>> bool(np.hypot(p.position[:, 0], p.position[:, 1]).max() + p.radius.max() <= 0.045)
    True
    """
    cx, cy = center
    lo = (cx - radius, cy - radius, z_range[0])
    hi = (cx + radius, cy + radius, z_range[1])
    rng = np.random.default_rng(seed)
    d_max = diameter * size_range[1]
    sites = _jittered_lattice(lo, hi, spacing_factor * d_max, d_max, rng)
    inside = np.hypot(sites[:, 0] - cx, sites[:, 1] - cy) <= radius - 0.5 * d_max
    sites = sites[inside]
    radii = 0.5 * diameter * size_factors(len(sites), distribution, size_range, seed + 1)
    return Particles.from_spheres(sites, radii, density, material)
