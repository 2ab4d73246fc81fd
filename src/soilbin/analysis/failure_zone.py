"""The failure zone: the soil the tool displaced, read from each particle's displacement.

The paper draws the furrow boundary on a heat map of particle counts (:mod:`.lattice`): the
loosened soil holds fewer particles per cell. That signal is the density change, a few per cent
of a cell's count, and where a cell holds tens of particles it is lost in the packing's own
scatter (√count): the count boundary then traces only the emptied trench. Here the same
lattice cells hold, instead of counts, the share of the cell's soil (by the particles'
*pre-tillage* centres) that moved more than a displacement threshold between the undisturbed
bed and the bed at rest after the pass. Soil the tool failed moved by centimetres; soil it did
not fail, by a fraction of a millimetre. The failure boundary is where that share crosses
one half — the counterpart of the field's failure boundary, measured with a pin profiler once
the loosened soil has been removed down to the undisturbed soil (the paper's section 2.5). The
paper credits Aikins et al. (2021, Soil Tillage Res. 213, 105123; the paper's reference 8) with a
particle displacement analysis that predicts the loosened furrow's boundary better; this is
soilbin's reading of that idea on the paper's lattice, not their procedure.

Steps: (1) displaced share per cell, on the lattice of :func:`.lattice.make_lattice`; (2)
cells of share ≥ 1/2, the top row closed and holes filled; (3) only the connected part that
crosses the tool's column and touches the top is kept; (4) in each column the boundary lies
where the share, interpolated linearly between the centres of the deepest kept cell and the
cell below it, is 1/2 (a sharp step puts it on the cell edge); (5) area = Σ depth × cell width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from soilbin.analysis.frames import AnalysisZone, check_array
from soilbin.analysis.lattice import make_lattice
from soilbin.errors import InputError

DISPLACEMENT_RADII = 1.0
"""Default displacement threshold, in nominal particle radii: a particle that moved farther
than its own radius between the undisturbed bed and the bed at rest counts as displaced."""

FAILED_SHARE = 0.5
"""Share of a cell's soil displaced at the failure boundary."""


@dataclass(frozen=True)
class FailureZone:
    """The soil the tool displaced, on the lattice of the furrow heat map.

    Attributes
    ----------
    share : (nz, ny) array — share of each cell's pre-tillage particles displaced (NaN: an
        empty cell); row 0 is the deepest.
    y_edges, z_edges : arrays, m — the lattice (the top edge is the original surface, z = 0).
    region : (nz, ny) bool array — the cells of the failure zone.
    depth : (ny,) array, m — depth of the failure boundary below the surface (NaN: none).
    area : float, m² — ``Σ depth · Δy``.
    width : float, m — lateral extent of the columns the zone reaches.
    displacement : float, m — the displacement threshold used.
    """

    share: np.ndarray
    y_edges: np.ndarray
    z_edges: np.ndarray
    region: np.ndarray
    depth: np.ndarray
    area: float
    width: float
    displacement: float

    @property
    def y_centres(self) -> np.ndarray:
        """Cell-column centres, m."""
        return 0.5 * (self.y_edges[1:] + self.y_edges[:-1])

    @property
    def max_depth(self) -> float:
        """Deepest point of the boundary, m (0 without a zone)."""
        return float(np.nanmax(self.depth)) if np.isfinite(self.depth).any() else 0.0


def compute_displaced_share(
    original_positions, positions, y_edges, z_edges, x_range, displacement: float
) -> np.ndarray:
    """Share of each lattice cell's particles (by *original_positions*, m) that moved more
    than *displacement* (m) to *positions* (m, the same particles in the same order); NaN for
    a cell without particles. Cells span *x_range* (m) along the travel.

    Examples
    --------
    >>> original = np.array([[0.1, 0.005, -0.005], [0.1, 0.005, -0.006], [0.1, 0.015, -0.005]])
    >>> moved = original + [[0, 0, 0.02], [0, 0, 0.0], [0, 0, 0.0]]
    >>> compute_displaced_share(original, moved, [0, 0.01, 0.02], [-0.01, 0.0], (0, 1), 0.004)
    array([[0.5, 0. ]])
    """
    original = check_array("original_positions", original_positions, (-1, 3))
    moved = check_array("positions", positions, (len(original), 3))
    if not displacement > 0:
        raise InputError("displacement", displacement, "a positive distance in m")
    y_edges, z_edges = np.asarray(y_edges, float), np.asarray(z_edges, float)
    inside = (original[:, 0] >= x_range[0]) & (original[:, 0] < x_range[1])
    original, moved = original[inside], moved[inside]
    displaced = np.linalg.norm(moved - original, axis=1) > displacement
    bins = (z_edges, y_edges)
    cells = np.c_[original[:, 2], original[:, 1]]
    total, _, _ = np.histogram2d(cells[:, 0], cells[:, 1], bins=bins)
    hits, _, _ = np.histogram2d(cells[displaced, 0], cells[displaced, 1], bins=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, hits / total, np.nan)


def find_failure_zone(
    original_positions,
    positions,
    zone: AnalysisZone,
    nominal_radius: float,
    *,
    displacement_radii: float = DISPLACEMENT_RADII,
    tool_y: float = 0.0,
) -> FailureZone:
    """The failure zone of a pass and its boundary (module docstring).

    Parameters
    ----------
    original_positions : (N, 3) array, m
        Each particle's centre in the undisturbed bed (surface at z = 0).
    positions : (N, 3) array, m
        The same particles, in the same order, at rest after the pass.
    zone : AnalysisZone
        The x–y stretch measured and the depth of the lattice (``z_min``; ``z_max`` is the
        surface, 0).
    nominal_radius : float
        Nominal particle radius, m: the lattice cell is 2.4 of it and the displacement
        threshold ``displacement_radii`` of it.
    displacement_radii : float
        Displacement threshold in nominal radii.
    tool_y : float
        Lateral position of the tool's centre plane, m.

    Returns
    -------
    FailureZone
        Area 0, width 0 and all-NaN depth where no displaced soil crosses the tool's column.

    Examples
    --------
    A 45 mm wide, 30 mm deep block of a grid of particles lifted by 10 mm, on 5 mm cells:

    >>> g = np.arange(0.00025, 0.1, 0.0005)
    >>> x, y, z = np.meshgrid([0.3], g - 0.05, -g, indexing="ij")
    >>> original = np.c_[x.ravel(), y.ravel(), z.ravel()]
    >>> lifted = (np.abs(original[:, 1]) < 0.0225) & (original[:, 2] > -0.03)
    >>> after = original + np.where(lifted, 0.01, 0.0)[:, None] * [0, 0, 1]
    >>> zone = AnalysisZone(0.0, 0.6, -0.05, 0.05, -0.1, 0.0)
    >>> found = find_failure_zone(original, after, zone, 0.005 / 2.4)
    >>> round(found.area * 1e6, 6), round(found.width, 6), round(found.max_depth, 6)
    (1350.0, 0.045, 0.03)
    """
    if not nominal_radius > 0:
        raise InputError("nominal_radius", nominal_radius, "a positive radius in m")
    if not displacement_radii > 0:
        raise InputError("analysis.failure_displacement_radii", displacement_radii, "> 0")
    y_edges, z_edges = make_lattice(zone, nominal_radius)
    if not y_edges[0] <= tool_y < y_edges[-1]:
        raise InputError("tool_y", tool_y, "inside the lattice's y range")
    threshold = displacement_radii * nominal_radius
    share = compute_displaced_share(original_positions, positions, y_edges, z_edges,
                                    (zone.x_min, zone.x_max), threshold)  # fmt: skip
    failed = np.nan_to_num(share) >= FAILED_SHARE
    closed = np.vstack([failed, np.ones((1, failed.shape[1]), dtype=bool)])
    filled = ndimage.binary_fill_holes(closed)[:-1]
    labels, _ = ndimage.label(filled, structure=np.ones((3, 3)))
    tool_column = int(np.searchsorted(y_edges, tool_y, side="right") - 1)
    keep = np.intersect1d(labels[:, tool_column], labels[-1])
    region = np.isin(labels, keep[keep > 0])
    depth = np.full(len(y_edges) - 1, np.nan)
    z_centres = 0.5 * (z_edges[1:] + z_edges[:-1])
    for j in np.flatnonzero(region.any(axis=0)):
        low = int(np.flatnonzero(region[:, j])[0])
        bottom = z_edges[low]
        above, below = share[low, j], share[low - 1, j] if low > 0 else np.nan
        if np.isfinite(below) and above >= FAILED_SHARE > below:
            step = (above - FAILED_SHARE) / (above - below)
            bottom = z_centres[low] + step * (z_centres[low - 1] - z_centres[low])
        depth[j] = z_edges[-1] - bottom
    widths = np.diff(y_edges)
    reached = np.isfinite(depth)
    return FailureZone(share, y_edges, z_edges, region, depth,
                       float(np.sum(depth[reached] * widths[reached])),
                       float(widths[reached].sum()), float(threshold))  # fmt: skip
