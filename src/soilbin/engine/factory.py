"""Particle generation: fill a box or a vertical cylinder with a size distribution, no overlaps.

Two placements:

- ``random`` (the experiments' choice, like EDEM's fill section): random sequential
  addition — random positions accepted only where they overlap no sphere already placed,
  found through a cell grid — up to a target solid fraction of the room the centres have
  (default 0.3; the method jams near 0.38);
- ``lattice`` (the functions' default): a jittered simple-cubic lattice whose spacing exceeds
  the largest diameter. Beware that a lattice falling as a block lands as a stack of columns
  (coordination ≈ 2) that cohesion and rolling friction then hold up: use it for ordered
  test packings.

Radii follow a size factor on the nominal diameter: uniform, or normal (σ = 0.025) truncated
to the range (default 0.95–1.05, the paper's 7.6–8.4 mm for 8 mm particles).
"""

from __future__ import annotations

import numpy as np
from numba import njit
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


def _lattice_sites(lo, hi, diameter, size_range, spacing_factor, seed):
    """The ``lattice`` method's jittered sites (m) in the box ``lo``–``hi``, jitter drawn from
    *seed*, and the largest diameter d_max (m) whose multiple sets their spacing."""
    rng = np.random.default_rng(seed)
    d_max = diameter * size_range[1]
    spacing = spacing_factor * d_max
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
    return grid + rng.uniform(-0.5 * gap, 0.5 * gap, grid.shape), d_max


def _lattice_spheres(sites, diameter, density, material, distribution, size_range, seed):
    """Spheres at the ``lattice`` method's *sites* (m), sizes drawn from *seed* + 1."""
    radii = 0.5 * diameter * size_factors(len(sites), distribution, size_range, seed + 1)
    return Particles.from_spheres(sites, radii, density, material)


@njit(cache=True)
def _random_sequential_addition(lo, hi, radii, seed, max_attempts):
    np.random.seed(seed)  # noqa: NPY002 - nopython mode seeds its own per-thread state
    n = radii.shape[0]
    r_max = radii.max()
    cell = 2.0 * r_max
    dims = np.empty(3, np.int64)
    for k in range(3):
        dims[k] = max(int((hi[k] - lo[k]) / cell), 1)
    head = -np.ones(dims[0] * dims[1] * dims[2], np.int64)
    nxt = -np.ones(n, np.int64)
    pos = np.empty((n, 3))
    placed = 0
    attempts = 0
    while placed < n and attempts < max_attempts:
        attempts += 1
        r = radii[placed]
        p = np.empty(3)
        c = np.empty(3, np.int64)
        for k in range(3):
            p[k] = lo[k] + r + np.random.random() * (hi[k] - lo[k] - 2.0 * r)  # noqa: NPY002
            c[k] = min(int((p[k] - lo[k]) / cell), dims[k] - 1)
        ok = True
        for a in range(max(c[0] - 1, 0), min(c[0] + 2, dims[0])):
            for b in range(max(c[1] - 1, 0), min(c[1] + 2, dims[1])):
                for d in range(max(c[2] - 1, 0), min(c[2] + 2, dims[2])):
                    q = head[(a * dims[1] + b) * dims[2] + d]
                    while q >= 0 and ok:
                        dx = pos[q, 0] - p[0]
                        dy = pos[q, 1] - p[1]
                        dz = pos[q, 2] - p[2]
                        s = radii[q] + r
                        if dx * dx + dy * dy + dz * dz < s * s:
                            ok = False
                        q = nxt[q]
        if ok:
            pos[placed] = p
            key = (c[0] * dims[1] + c[1]) * dims[2] + c[2]
            nxt[placed] = head[key]
            head[key] = placed
            placed += 1
    return pos[:placed]


def random_fill(lo, hi, radii, seed=0) -> np.ndarray:
    """Positions (m) for spheres of *radii* placed at random in the box, without overlaps.

    Raises :class:`InputError` when they do not fit (random sequential addition jams near a
    solid fraction of 0.38).

    Examples
    --------
    >>> x = random_fill([0, 0, 0], [0.1, 0.1, 0.1], np.full(500, 0.004), seed=2)
    >>> x.shape
    (500, 3)
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    radii = np.ascontiguousarray(radii, dtype=float)
    pos = _random_sequential_addition(lo, hi, radii, int(seed), 200 * len(radii) + 1000)
    if len(pos) < len(radii):
        fraction = (4 / 3 * np.pi * radii**3).sum() / np.prod(hi - lo)
        raise InputError("solid_fraction", round(float(fraction), 3), "<= 0.38 for a random fill")
    return pos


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
    method="lattice",
    solid_fraction=0.3,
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
    method : {"lattice", "random"}
        Placement (module docstring).
    solid_fraction : float
        Target solid fraction of the ``random`` method.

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
    if method == "random":
        lo_, hi_ = np.asarray(lo, float), np.asarray(hi, float)
        mean_volume = np.pi / 6 * diameter**3 * np.mean(np.asarray(size_range) ** 3)
        free = np.clip(hi_ - lo_ - diameter * size_range[1], 0.0, None)  # centres' room
        n = int(solid_fraction * np.prod(free) / mean_volume)
        radii = 0.5 * diameter * size_factors(n, distribution, size_range, seed + 1)
        radii = np.sort(radii)[::-1]  # large first: random addition packs them more easily
        return Particles.from_spheres(random_fill(lo_, hi_, radii, seed), radii, density,
                                      material)  # fmt: skip
    if method != "lattice":
        raise InputError("method", method, "'lattice' or 'random'")
    sites, _ = _lattice_sites(lo, hi, diameter, size_range, spacing_factor, seed)
    if count is not None:
        if count > len(sites):
            raise InputError("count", count, f"<= {len(sites)} sites that fit in the box")
        sites = sites[np.argsort(sites[:, 2], kind="stable")[:count]]
    return _lattice_spheres(sites, diameter, density, material, distribution, size_range, seed)


def fill_cylinder(center, radius, z_range, diameter, density, **fill) -> Particles:
    """Fill a vertical cylinder with spheres of nominal *diameter* (m), without overlaps:
    :func:`fill_box` over the cylinder's bounding box, keeping the spheres wholly inside it.

    Parameters
    ----------
    center : sequence of 2 floats
        The axis's (x, y), m.
    radius : float
        Inner radius of the cylinder, m.
    z_range : sequence of 2 floats
        Bottom and top of the fill, m.
    diameter, density : float
        Nominal diameter (m) and particle density (kg/m³).
    **fill
        The other keywords of :func:`fill_box` (``material``, ``distribution``, ``size_range``,
        ``spacing_factor``, ``seed``, ``method``, ``solid_fraction``), except ``count``.

    Examples
    --------
    >>> p = fill_cylinder((0, 0), 0.045, (0, 0.15), 0.008, 2000.0)
    >>> bool((np.hypot(p.position[:, 0], p.position[:, 1]) + p.radius <= 0.045).all())
    True
    >>> loose = fill_cylinder((0, 0), 0.045, (0, 0.15), 0.008, 2000.0, method="random")
    >>> bool(len(loose) < len(p))  # a solid fraction of 0.3 of the room, not a lattice
    True
    """
    if not radius > 0.0:
        raise InputError("radius", radius, "> 0")
    if "count" in fill:
        raise InputError("count", fill["count"], "fill_box only (a cylinder is filled whole)")
    cx, cy = center
    box = fill_box((cx - radius, cy - radius, z_range[0]), (cx + radius, cy + radius, z_range[1]),
                   diameter, density, **fill)  # fmt: skip
    off_axis = np.hypot(box.position[:, 0] - cx, box.position[:, 1] - cy)
    return box.take(off_axis + box.radius <= radius)
