"""Furrow cross-section from a lattice of particle counts (paper section 2.5).

The analysis zone is cut into cells ``2.4 × nominal radius`` wide (y) and high (z) and as long
as the zone (x, 600 mm in the paper). The particle count per cell is a 2-D heat map
``counts[iz, iy]`` (row 0 at the bottom, z increasing with the row). Loosened soil has fewer
particles per cell, so the furrow boundary is where the count changes sharply: the gradient
magnitude of the heat map above a threshold.

Gradient scaling: MATLAB's ``imgradient`` (Sobel) returns ``hypot(Gx, Gy)`` with the unnormalised
kernel ``[1 2 1]ᵀ[1 0 −1]``. ``skimage.filters.sobel`` divides that kernel by 4 and the magnitude
by √2 (√ndim), so ``MATLAB = 4·√2 × skimage``. Both pad a 3 × 3 kernel with the edge value
(MATLAB 'replicate', scikit-image 'reflect', identical for one pixel). A threshold read off a
MATLAB figure therefore needs ``scale="matlab"`` here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from skimage.filters import sobel

from soilbin.analysis.frames import AnalysisZone, check_array
from soilbin.errors import InputError

CELL_SIZE_FACTOR = 2.4
"""Cell width and height as a multiple of the nominal particle radius (Aikins et al. 2021)."""

MATLAB_SOBEL_SCALE = 4.0 * np.sqrt(2.0)
"""Factor from ``skimage.filters.sobel`` to MATLAB ``imgradient`` (Sobel) magnitudes."""

GRADIENT_SCALES = {"skimage": 1.0, "matlab": MATLAB_SOBEL_SCALE}


@dataclass(frozen=True)
class HeatMap:
    """Particle counts per lattice cell.

    Attributes
    ----------
    counts : (nz, ny) int array — particles whose centre lies in each cell; row 0 is the deepest.
    y_edges : (ny + 1,) array, m.
    z_edges : (nz + 1,) array, m — the top edge is the zone's ``z_max`` (the original surface).
    """

    counts: np.ndarray
    y_edges: np.ndarray
    z_edges: np.ndarray

    @property
    def y_centres(self) -> np.ndarray:
        """Cell centres in y, m."""
        return 0.5 * (self.y_edges[1:] + self.y_edges[:-1])

    @property
    def z_centres(self) -> np.ndarray:
        """Cell centres in z, m."""
        return 0.5 * (self.z_edges[1:] + self.z_edges[:-1])


@dataclass(frozen=True)
class HeatMapPair:
    """Undisturbed (before) and tilled (after) heat maps on the same lattice."""

    before: HeatMap
    after: HeatMap


@dataclass(frozen=True)
class FurrowBoundary:
    """A furrow boundary extracted from a heat map.

    Attributes
    ----------
    y : (ny,) array, m — cell-column centres.
    depth : (ny,) array, m — depth of the failure boundary below the zone top (NaN: no furrow).
    area : float, m² — furrow cross-sectional area, ``Σ depth · Δy``.
    region : (nz, ny) bool array — cells enclosed by the boundary (boundary band included).
    threshold : float — the gradient threshold used, in the units of ``scale``.
    scale : str — "skimage" or "matlab".
    """

    y: np.ndarray
    depth: np.ndarray
    area: float
    region: np.ndarray
    threshold: float
    scale: str


@dataclass(frozen=True)
class FurrowCrossSection:
    """Furrow boundary plus the threshold sensitivity the paper reports.

    ``area_change_percent`` holds the area change (%) at 0.85 × and 1.15 × the threshold
    (``sensitivity`` = 0.15 by default), relative to the area at the chosen threshold.
    ``area_at`` holds the areas themselves (m²). ``profile_deviation`` is the cumulative
    absolute deviation (m) from the measured profile, or None when no profile was given;
    ``method`` says where the threshold came from: ``"given"``, ``"profile"`` (the least
    deviation from a measured failure profile, the paper's choice) or ``"otsu"``.
    """

    boundary: FurrowBoundary
    area_change_percent: tuple[float, float]
    profile_deviation: float | None
    area_at: tuple[float, float] = (np.nan, np.nan)
    method: str = "given"


def make_lattice(zone: AnalysisZone, nominal_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell edges in y and z for the zone: cells ``2.4 × nominal_radius`` square.

    The grid is anchored at ``zone.z_max`` (the surface) and centred on y = 0 (the tool plane),
    so a cell column straddles the tool centre plane; the zone is extended outward to whole cells.

    Examples
    --------
    >>> y, z = make_lattice(AnalysisZone(0.0, 0.6, -0.0096, 0.0096, -0.0192, 0.0), 0.004)
    >>> len(y) - 1, len(z) - 1
    (3, 2)
    """
    if not nominal_radius > 0:
        raise InputError("nominal_radius", nominal_radius, "a positive radius in m")
    h = CELL_SIZE_FACTOR * nominal_radius
    half = max(abs(zone.y_min), abs(zone.y_max))
    ny_half = int(np.ceil(half / h - 0.5 - 1e-9))
    y_edges = h * (np.arange(-ny_half, ny_half + 2) - 0.5)
    y_edges = y_edges[(y_edges[1:] > zone.y_min - 1e-12).argmax() :]
    y_edges = y_edges[: len(y_edges) - (y_edges[::-1][1:] < zone.y_max + 1e-12).argmax()]
    nz = int(np.ceil(zone.depth / h - 1e-9))
    z_edges = zone.z_max - h * np.arange(nz, -1, -1)
    return y_edges, z_edges


def compute_heat_map(
    positions, zone: AnalysisZone, nominal_radius: float, *, edges=None
) -> HeatMap:
    """Count particle centres per lattice cell over the zone's x range.

    Parameters
    ----------
    positions : (N, 3) array, m.
    zone : AnalysisZone — the cells span ``zone.x_min``–``zone.x_max`` in x.
    nominal_radius : float, m — sets the cell size (2.4 × radius).
    edges : (y_edges, z_edges), optional — reuse a lattice (default :func:`make_lattice`).

    Examples
    --------
    >>> zone = AnalysisZone(0.0, 0.6, -0.0048, 0.0048, -0.0096, 0.0)
    >>> compute_heat_map([[0.3, 0.0, -0.001], [0.3, 0.0, -0.002]], zone, 0.004).counts
    array([[2]])
    """
    p = check_array("positions", positions, (-1, 3))
    y_edges, z_edges = make_lattice(zone, nominal_radius) if edges is None else edges
    in_x = (p[:, 0] >= zone.x_min) & (p[:, 0] < zone.x_max)
    counts, _, _ = np.histogram2d(p[in_x, 2], p[in_x, 1], bins=(z_edges, y_edges))
    return HeatMap(counts.astype(int), np.asarray(y_edges), np.asarray(z_edges))


def compute_heat_maps(
    before_positions, after_positions, zone: AnalysisZone, nominal_radius: float
) -> HeatMapPair:
    """Heat maps of the undisturbed bed and of the tilled bed on one lattice, for comparison.

    Examples
    --------
    >>> zone = AnalysisZone(0.0, 0.6, -0.0048, 0.0048, -0.0096, 0.0)
    >>> pair = compute_heat_maps([[0.3, 0, -0.001]], np.empty((0, 3)), zone, 0.004)
    >>> int(pair.before.counts.sum()), int(pair.after.counts.sum())
    (1, 0)
    """
    edges = make_lattice(zone, nominal_radius)
    return HeatMapPair(
        before=compute_heat_map(before_positions, zone, nominal_radius, edges=edges),
        after=compute_heat_map(after_positions, zone, nominal_radius, edges=edges),
    )


def compute_gradient_magnitude(image, scale: str = "skimage") -> np.ndarray:
    """Sobel gradient magnitude of a heat map.

    Parameters
    ----------
    image : (nz, ny) array.
    scale : {"skimage", "matlab"} — "matlab" multiplies by 4·√2 to match ``imgradient``.

    Examples
    --------
    >>> ramp = np.tile(np.arange(6.0), (5, 1))       # slope 1 per cell along a row
    >>> float(compute_gradient_magnitude(ramp, "matlab")[2, 2])
    8.0
    """
    if scale not in GRADIENT_SCALES:
        raise InputError("scale", scale, f"one of {sorted(GRADIENT_SCALES)}")
    return GRADIENT_SCALES[scale] * sobel(np.asarray(image, dtype=float))


def find_furrow_boundary(
    heat_map: HeatMap,
    threshold: float,
    *,
    scale: str = "skimage",
    background: HeatMap | None = None,
    tool_y: float = 0.0,
) -> FurrowBoundary:
    """Extract the furrow boundary and cross-sectional area at a gradient threshold.

    Steps: (1) edge cells = gradient magnitude ≥ ``threshold``; when ``background`` (the undisturbed
    heat map on the same lattice) is given, the gradient is taken of the count change ``after −
    before`` instead, so that features of the bed present before tillage (a sparse surface layer,
    packing noise of unmoved particles) cancel; the Sobel filter is linear, so for a uniform bed
    this is the same as the gradient of the after map. (2) The zone top is closed by a virtual edge
    row and the holes of the edge mask are filled (MATLAB ``imfill(…, 'holes')``): this yields the
    edge band plus everything it encloses. (3) Only the connected part that crosses the tool path
    (the column holding ``tool_y``) and touches the top is kept: the loosened region connected to
    the surface and the tool. (4) In each column of that region the boundary lies at the middle of
    the deepest run of edge cells (for a sharp count step the Sobel band is two cells thick and its
    middle is the step). (5) Area = Σ depth × cell width. Flat parts of the boundary are located
    exactly; the Sobel band rounds each sharp corner outward by about one cell area.

    Parameters
    ----------
    heat_map : HeatMap — after tillage.
    threshold : float — in the units of ``scale`` (counts per cell, Sobel-weighted).
    scale : {"skimage", "matlab"}.
    background : HeatMap, optional — undisturbed heat map on the same lattice.
    tool_y : float, m — lateral position of the tool centre plane.

    Returns
    -------
    FurrowBoundary — area 0 and all-NaN depth when no edge crosses the tool path.

    Examples
    --------
    >>> counts = np.full((10, 11), 10); counts[6:, 3:8] = 3   # 4 rows × 5 columns loosened
    >>> edges = np.arange(12) * 0.01 - 0.055, np.arange(11) * 0.01 - 0.1
    >>> b = find_furrow_boundary(HeatMap(counts, *edges), threshold=1.0)
    >>> round(b.area / 1e-4, 6)    # 4 × 5 cells of 1 cm², plus 1 cell at each bottom corner
    22.0
    """
    if not np.isfinite(threshold) or threshold <= 0:
        raise InputError("threshold", threshold, "a positive gradient magnitude")
    image = np.asarray(heat_map.counts, dtype=float)
    if background is not None:
        if background.counts.shape != heat_map.counts.shape:
            raise InputError("background", background.counts.shape, "the same lattice")
        image = image - background.counts
    edge = compute_gradient_magnitude(image, scale) >= threshold
    y = heat_map.y_centres
    if not heat_map.y_edges[0] <= tool_y < heat_map.y_edges[-1]:
        raise InputError("tool_y", tool_y, "inside the lattice's y range")
    tool_column = int(np.searchsorted(heat_map.y_edges, tool_y, side="right") - 1)
    closed = np.vstack([edge, np.ones((1, edge.shape[1]), dtype=bool)])
    filled = ndimage.binary_fill_holes(closed)[:-1]
    labels, _ = ndimage.label(filled, structure=np.ones((3, 3)))
    keep = np.intersect1d(labels[:, tool_column], labels[-1])
    region = np.isin(labels, keep[keep > 0])
    depth = np.full(len(y), np.nan)
    z_edges = heat_map.z_edges
    top = z_edges[-1]
    for j in np.flatnonzero(region.any(axis=0)):
        rows = np.flatnonzero(region[:, j] & edge[:, j])
        if len(rows) == 0:
            continue
        low = rows[0]
        high = low
        while high + 1 < edge.shape[0] and edge[high + 1, j] and region[high + 1, j]:
            high += 1
        depth[j] = top - 0.5 * (z_edges[low] + z_edges[high + 1])
    widths = np.diff(heat_map.y_edges)
    area = float(np.nansum(depth * widths))
    return FurrowBoundary(y, depth, area, region, float(threshold), scale)


def measure_profile_deviation(boundary: FurrowBoundary, profile_y, profile_depth) -> float:
    """Cumulative absolute deviation (m) of a boundary from a measured failure profile.

    The boundary depth (0 where there is no furrow) is interpolated linearly at each measured
    lateral position and ``Σ |depth_boundary(y_i) − depth_measured(y_i)|`` is returned.

    Examples
    --------
    >>> b = FurrowBoundary(np.array([0.0, 1.0]), np.array([0.1, np.nan]), 0.1, None, 1.0, "skimage")
    >>> round(measure_profile_deviation(b, [0.0, 1.0], [0.2, 0.0]), 6)
    0.1
    """
    py = check_array("profile_y", profile_y, (-1,))
    pd = check_array("profile_depth", profile_depth, (len(py),))
    model = np.interp(py, boundary.y, np.nan_to_num(boundary.depth, nan=0.0))
    return float(np.sum(np.abs(model - pd)))


def select_threshold(
    heat_map: HeatMap,
    profile_y,
    profile_depth,
    *,
    scale: str = "skimage",
    background: HeatMap | None = None,
    tool_y: float = 0.0,
) -> float:
    """Gradient threshold whose boundary deviates least from a measured failure profile.

    The boundary only changes where the threshold passes a gradient value of the image, so every
    distinct positive gradient value is tried and the one with the smallest cumulative deviation
    (:func:`measure_profile_deviation`) wins; ties go to the smallest threshold.

    Parameters
    ----------
    profile_y, profile_depth : (M,) arrays, m — measured depth of the failure boundary below the
        original surface against lateral position (0 outside the furrow).

    Examples
    --------
    >>> counts = np.full((10, 11), 10); counts[6:, 3:8] = 3
    >>> hm = HeatMap(counts, np.arange(12) * 0.01 - 0.055, np.arange(11) * 0.01 - 0.1)
    >>> t = select_threshold(hm, hm.y_centres, np.where(abs(hm.y_centres) < 0.025, 0.04, 0.0))
    >>> round(float(find_furrow_boundary(hm, t).depth[5]), 6)   # the measured 40 mm
    0.04
    """
    image = heat_map.counts.astype(float)
    if background is not None:  # the same image find_furrow_boundary thresholds
        image = image - background.counts
    gradient = compute_gradient_magnitude(image, scale)
    candidates = np.unique(gradient[gradient > 0])
    if len(candidates) == 0:
        raise InputError("heat_map", "uniform counts", "a heat map with a furrow to detect")
    deviations = [
        measure_profile_deviation(
            find_furrow_boundary(heat_map, t, scale=scale, background=background, tool_y=tool_y),
            profile_y,
            profile_depth,
        )
        for t in candidates
    ]
    return float(candidates[int(np.argmin(deviations))])


def select_threshold_otsu(
    heat_map: HeatMap, *, scale: str = "skimage", background: HeatMap | None = None
) -> float:
    """Otsu's threshold of the gradient magnitude of the count map (minus *background*).

    Examples
    --------
    >>> counts = np.full((10, 11), 10); counts[6:, 3:8] = 3
    >>> hm = HeatMap(counts, np.arange(12) * 0.01 - 0.055, np.arange(11) * 0.01 - 0.1)
    >>> bool(0 < select_threshold_otsu(hm) < compute_gradient_magnitude(counts).max())
    True
    """
    from skimage.filters import threshold_otsu

    image = heat_map.counts.astype(float)
    if background is not None:
        image = image - background.counts
    gradient = compute_gradient_magnitude(image, scale=scale)
    if np.ptp(gradient) == 0:
        raise InputError("heat_map", "uniform", "a map with a furrow edge to threshold")
    return float(threshold_otsu(gradient))


def measure_furrow_cross_section(
    heat_map: HeatMap,
    *,
    threshold: float | None = None,
    profile_y=None,
    profile_depth=None,
    scale: str = "skimage",
    background: HeatMap | None = None,
    tool_y: float = 0.0,
    sensitivity: float = 0.15,
) -> FurrowCrossSection:
    """Furrow boundary and area, with the ±15 % threshold sensitivity always reported.

    Give ``threshold``, or a measured profile (``profile_y``, ``profile_depth``) from which
    :func:`select_threshold` picks it; when both are given the threshold is used and the
    deviation from the profile is reported. With neither, the threshold is Otsu's (the value
    that best separates the gradient magnitudes into two classes,
    :func:`select_threshold_otsu`), a reproducible default where no field profile exists.

    Examples
    --------
    >>> counts = np.full((10, 11), 10); counts[6:, 3:8] = 3
    >>> hm = HeatMap(counts, np.arange(12) * 0.01 - 0.055, np.arange(11) * 0.01 - 0.1)
    >>> result = measure_furrow_cross_section(hm, threshold=3.0)   # a sharp step: insensitive
    >>> result.area_change_percent
    (0.0, 0.0)
    """
    has_profile = profile_y is not None and profile_depth is not None
    if not 0 < sensitivity < 1:
        raise InputError("sensitivity", sensitivity, "a fraction in (0, 1)")
    options = {"scale": scale, "background": background, "tool_y": tool_y}
    method = "given"
    if threshold is None and has_profile:
        threshold = select_threshold(heat_map, profile_y, profile_depth, **options)
        method = "profile"
    elif threshold is None:
        threshold = select_threshold_otsu(heat_map, scale=scale, background=background)
        method = "otsu"
    boundary = find_furrow_boundary(heat_map, threshold, **options)
    changes, areas = [], []
    for factor in (1 - sensitivity, 1 + sensitivity):
        area = find_furrow_boundary(heat_map, threshold * factor, **options).area
        areas.append(float(area))
        changes.append(100.0 * (area - boundary.area) / boundary.area if boundary.area else np.nan)
    deviation = (
        measure_profile_deviation(boundary, profile_y, profile_depth) if has_profile else None
    )
    return FurrowCrossSection(boundary, (float(changes[0]), float(changes[1])), deviation,
                              (areas[0], areas[1]), method)  # fmt: skip
