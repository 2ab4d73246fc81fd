"""Bulk density in a box below the surface, before and after tillage (§3.5.2).

Bulk density = particle mass inside the box / box volume (kg/m³). Two ways to count mass:

- ``method="volume"`` (default): each particle contributes the share of its sphere volume that
  lies inside the box. Per axis the share of a sphere between two planes is exact (spherical
  segments); the three axes' shares are multiplied, which is exact when the sphere is cut by at
  most one face (nearly all cut particles in a box much larger than a particle) and a close
  approximation at edges and corners. Removes the ±(1 particle layer) noise of centre counting.
- ``method="centre"``: a particle counts fully when its centre is inside (EDEM-style).

The box must lie below the original surface (``z_max ≤ 0``): heaved soil above the original
surface is not bed soil, and including it would hide the loosening.
"""

from __future__ import annotations

import numpy as np

from soilbin.analysis.frames import AnalysisZone, check_array
from soilbin.errors import InputError


def compute_slab_fraction(centres, radii, lower: float, upper: float) -> np.ndarray:
    """Share of each sphere's volume between the planes ``lower`` and ``upper`` of one axis.

    Examples
    --------
    >>> compute_slab_fraction([0.0, 0.0, 5.0], [1.0, 1.0, 1.0], 0.0, 10.0).tolist()
    [0.5, 0.5, 1.0]
    """
    c = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)

    def below(plane):
        # volume fraction of the sphere below the plane: cap of height h = clip(plane − c + r)
        h = np.clip(plane - c + r, 0.0, 2.0 * r)
        return h**2 * (3.0 * r - h) / (4.0 * r**3)

    return below(upper) - below(lower)


def compute_bulk_density(positions, radii, masses, box: AnalysisZone, method="volume") -> float:
    """Bulk density of the particles in ``box``, kg/m³.

    Parameters
    ----------
    positions : (N, 3) array, m.
    radii : (N,) array, m.
    masses : (N,) array, kg.
    box : AnalysisZone — the measurement box (below the surface by construction).
    method : {"volume", "centre"} — see the module notes.

    Examples
    --------
    A 1 kg particle centred on the top face of a 1 m³ box counts half by volume:

    >>> box = AnalysisZone(0.0, 1.0, 0.0, 1.0, -1.0, 0.0)
    >>> round(compute_bulk_density([[0.5, 0.5, 0.0]], [0.01], [1.0], box), 12)
    0.5
    """
    p = check_array("positions", positions, (-1, 3))
    r = check_array("radii", radii, (len(p),))
    m = check_array("masses", masses, (len(p),))
    bounds = ((box.x_min, box.x_max), (box.y_min, box.y_max), (box.z_min, box.z_max))
    if method == "volume":
        share = np.ones(len(p))
        for axis, (lo, hi) in enumerate(bounds):
            share *= compute_slab_fraction(p[:, axis], r, lo, hi)
    elif method == "centre":
        share = box.contains(p).astype(float)
    else:
        raise InputError("method", method, "'volume' or 'centre'")
    return float(np.sum(m * share) / box.volume)


def compute_bulk_density_reduction(before: float, after: float) -> float:
    """Relative bulk-density reduction φ = (before − after) / before × 100, %.

    Examples
    --------
    >>> round(compute_bulk_density_reduction(1504.0, 1396.0), 2)
    7.18
    """
    if not before > 0:
        raise InputError("bulk_density_before", before, "a positive density in kg/m³")
    return 100.0 * (before - after) / before
