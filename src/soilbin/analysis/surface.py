"""Post-tillage surface profile and the paper's Figure 7b furrow measures (Table 4).

One definition of furrow width, lateral soil throw and ridge height serves the DEM and the field:
the functions take a profile as two arrays, lateral position ``y`` (m) and surface height ``z``
(m), so the same code measures a DEM top surface (:func:`extract_surface_profile`) and a
pin-profiler surface scan (:mod:`soilbin.field.profiler`).

``level`` is the original (undisturbed) surface height, 0 m by default, and ``tolerance`` (m) the
deviation from it that still counts as level, to ignore surface roughness and reading noise.
The profile is read as the piecewise-linear curve through its points.

Definitions
-----------
disturbed surface
    the stretch between the outermost profile points that lie more than ``tolerance`` above or
    below ``level``. Each of its ends is interpolated linearly where the profile enters the band
    ``level ± tolerance`` (at the profile's end if the disturbance reaches it).
furrow width
    the width of the disturbed surface: from the outer foot of one ridge to the outer foot of
    the other, the trench included (0 when nothing deviates).
ridge crest
    on each side of the tool centre plane ``tool_y`` (a point on the plane belongs to both
    sides), the highest point of the profile if it lies more than ``tolerance`` above
    ``level`` (the middle one where consecutive points share the highest height). A side whose
    surface never rises above the band has no crest.
lateral soil throw
    the lateral distance between the two ridge crests: the soil is thrown from the tool plane
    out to the crests, on both sides. A side without a crest counts from the tool plane.
ridge height
    the height of the higher of the two crests above ``level`` (0 without a crest). Both crest
    heights are in :class:`SurfaceMetrics`, for their mean.

Interpretation. The paper's Figure 7b ("schematic of the disturbed soil boundary with the
corresponding evaluation parameters") is not available, so this reading is ours. The paper
reports furrow width > lateral soil throw on both sides: 540 > 410 mm in the field, 363 > 321 mm
(bioinspired) and 337 > 291 mm (conventional) in the DEM, with ridges 36, 43 and 54 mm high.

- The reading usual for narrow openers (furrow width = the trench opening at the original
  level, throw = the outer extent of the soil thrown onto the surface) always gives
  throw > width, because the thrown soil lies outside the trench: ruled out.
- The width of the failure boundary at the surface would suit the field (540 mm from the
  boundary scan), but the DEM takes width, throw and ridge from the particles of the top
  surface, and one width must serve both: the width is a feature of the surface.
- Width = the whole disturbed surface and throw = the crest-to-crest distance are two distinct
  features of the surface with width > throw by construction. The ridges' outer flanks are
  then (width − throw) / 2 wide: 65 mm in the field (a slope of about 30° under 36 mm ridges)
  and 21–23 mm in the DEM (about 65°, steep, under 43–54 mm ridges of cohesive soil). The same
  pair (width of soil distribution, ridge spacing) describes the soil profile behind a sweep
  in the model of Liu and Kushwaha.

The ridge height takes the higher crest, what a straight edge on the original surface reads at
the top of the profile, so that a side without a ridge does not halve it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soilbin.analysis.frames import check_array
from soilbin.errors import InputError


@dataclass(frozen=True)
class SurfaceMetrics:
    """Figure 7b measures of one surface profile, m (see the module's definitions).

    Attributes
    ----------
    furrow_width, lateral_soil_throw, ridge_height : float
    furrow_range : (y_left, y_right) or None — the ends of the disturbed surface.
    left_crest, right_crest : (y, height above level) or None — the ridge crests.
    throw_range : (y_left, y_right) or None — the ends of the lateral soil throw (a crest, or
        the tool plane on a side without one); None without any crest.
    """

    furrow_width: float
    lateral_soil_throw: float
    ridge_height: float
    furrow_range: tuple[float, float] | None
    left_crest: tuple[float, float] | None
    right_crest: tuple[float, float] | None
    throw_range: tuple[float, float] | None


def extract_surface_profile(
    positions, radii, *, bin_width: float, y_range: tuple[float, float], x_range=None
) -> tuple[np.ndarray, np.ndarray]:
    """Top-surface height per lateral bin, robust to single perched particles.

    The plan is cut into cells about ``bin_width`` wide in x and y (e.g. one particle
    diameter), starting at ``x_range[0]`` (or the smallest x) and ``y_range[0]``. The y bins
    tile ``y_range`` exactly: their number is ``y_range``'s span over ``bin_width``, rounded,
    and their width that span over their number, so no bin hangs over a side wall (a bin
    cut short by the wall would hold only the few particles pressed against it). Each cell's
    height is the highest particle top (z + r) among the particles whose centre lies in it; the
    surface height of a y bin is the **median over its non-empty x cells**. A particle perched
    on the surface raises one cell, which moves the median by at most one rank of the cells'
    heights, while a ridge that runs along the travel direction raises every cell. Where the
    crest of a ridge wanders across the bins along x, the median's crest is lower than that of
    single cross-sections.

    Parameters
    ----------
    positions : (N, 3) array, m.
    radii : (N,) array, m.
    bin_width : float, m — width of the x cells and, rounded to tile ``y_range``, of the y bins.
    y_range : (y_min, y_max), m.
    x_range : (x_min, x_max), optional, m — only particles in this stretch along travel.

    Returns
    -------
    y : (nb,) array, m — bin centres.
    z : (nb,) array, m — surface height (NaN for a bin without particles).

    Examples
    --------
    Three x cells per y bin; a particle perched over the first cell of the left bin does not
    move that bin's median:

    >>> pos = [[0.005, -0.005, 0.0], [0.015, -0.005, 0.0], [0.025, -0.005, 0.0],
    ...        [0.005, -0.005, 0.03], [0.005, 0.005, -0.01], [0.025, 0.005, -0.01]]
    >>> y, z = extract_surface_profile(pos, [0.004] * 6, bin_width=0.01,
    ...                                y_range=(-0.01, 0.01), x_range=(0.0, 0.03))
    >>> np.round(y, 3).tolist(), np.round(z, 3).tolist()
    ([-0.005, 0.005], [0.004, -0.006])
    """
    p = check_array("positions", positions, (-1, 3))
    r = check_array("radii", radii, (len(p),))
    if not bin_width > 0:
        raise InputError("bin_width", bin_width, "a positive width in m")
    y_min, y_max = map(float, y_range)
    if not y_min < y_max:
        raise InputError("y_range", y_range, "(y_min, y_max) with y_min < y_max")
    if x_range is not None:
        if not float(x_range[0]) < float(x_range[1]):
            raise InputError("x_range", x_range, "(x_min, x_max) with x_min < x_max")
        keep = (p[:, 0] >= x_range[0]) & (p[:, 0] < x_range[1])
        p, r = p[keep], r[keep]
    count = max(1, round((y_max - y_min) / bin_width))
    y_step = (y_max - y_min) / count
    centres = y_min + y_step * (np.arange(count) + 0.5)
    if len(p) == 0:
        return centres, np.full(count, np.nan)
    x_min = float(x_range[0]) if x_range is not None else float(p[:, 0].min())
    column = np.floor((p[:, 0] - x_min) / bin_width).astype(int)
    index = np.floor((p[:, 1] - y_min) / y_step).astype(int)
    inside = (index >= 0) & (index < count)
    top = np.full((int(column.max()) + 1, count), -np.inf)
    np.maximum.at(top, (column[inside], index[inside]), p[inside, 2] + r[inside])
    top[np.isinf(top)] = np.nan
    filled = np.isfinite(top).any(axis=0)
    z = np.full(count, np.nan)
    z[filled] = np.nanmedian(top[:, filled], axis=0)
    return centres, z


def find_surface_edges(
    y, z, *, level: float = 0.0, tolerance: float = 0.0
) -> tuple[float, float] | None:
    """Ends of the disturbed surface, m: where the profile enters ``level ± tolerance`` outside
    its outermost deviating points (see the module's definitions); None if nothing deviates.

    Parameters
    ----------
    y : (M,) array, m — lateral positions, increasing (points with a NaN height are dropped).
    z : (M,) array, m — surface height.
    level : float, m — original surface height.
    tolerance : float, m — deviations within ±tolerance of ``level`` count as level.

    Examples
    --------
    >>> y = [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
    >>> find_surface_edges(y, [0.0, 0.0, 0.04, -0.1, 0.04, 0.0, 0.0])
    (-0.2, 0.2)
    >>> left, right = find_surface_edges(y, [0.0, 0.0, 0.04, -0.1, 0.04, 0.0, 0.0], tolerance=0.01)
    >>> round(left, 6), round(right, 6)
    (-0.175, 0.175)
    """
    y, h = _height_profile(y, z, level, tolerance)
    outside = np.flatnonzero(np.abs(h) > tolerance)
    if outside.size == 0:
        return None
    return (
        _band_entry(y, h, int(outside[0]), -1, tolerance),
        _band_entry(y, h, int(outside[-1]), +1, tolerance),
    )


def find_ridge_crests(
    y, z, *, level: float = 0.0, tolerance: float = 0.0, tool_y: float = 0.0
) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """The ridge crest on each side of the tool plane, ``(y, height above level)`` in m, or None
    for a side whose surface stays within ``level + tolerance`` (see the module's definitions).

    Parameters
    ----------
    y, z, level, tolerance : see :func:`find_surface_edges`.
    tool_y : float, m — the tool centre plane, within the profile.

    Examples
    --------
    A flat-topped left ridge (its crest is the middle of the flat top) and no ridge on the
    right:

    >>> y = [-0.375, -0.25, -0.125, 0.0, 0.125, 0.25]
    >>> find_ridge_crests(y, [0.0, 0.03, 0.03, -0.1, 0.0, 0.0])
    ((-0.1875, 0.03), None)
    """
    y, h = _height_profile(y, z, level, tolerance)
    if not y[0] <= tool_y <= y[-1]:
        raise InputError("tool_y", tool_y, f"within the profile [{y[0]}, {y[-1]}]")
    left = np.flatnonzero(y <= tool_y)
    right = np.flatnonzero(y >= tool_y)
    return _crest(y, h, left, tolerance), _crest(y, h, right, tolerance)


def measure_surface_profile(
    y, z, *, level: float = 0.0, tolerance: float = 0.0, tool_y: float = 0.0
) -> SurfaceMetrics:
    """Furrow width, lateral soil throw and ridge height of a surface profile (Figure 7b).

    Parameters
    ----------
    y, z, level, tolerance : see :func:`find_surface_edges`.
    tool_y : float, m — the tool centre plane.

    Returns
    -------
    SurfaceMetrics

    Examples
    --------
    A trench 0.1 m wide between two triangular ridges 0.03 m high, crests at ±0.12 m, outer feet
    at ±0.18 m:

    >>> y = np.array([-0.3, -0.18, -0.12, -0.05, 0.0, 0.05, 0.12, 0.18, 0.3])
    >>> z = np.array([0.0, 0.0, 0.03, 0.0, -0.1, 0.0, 0.03, 0.0, 0.0])
    >>> m = measure_surface_profile(y, z)
    >>> round(m.furrow_width, 6), round(m.lateral_soil_throw, 6), round(m.ridge_height, 6)
    (0.36, 0.24, 0.03)
    """
    edges = find_surface_edges(y, z, level=level, tolerance=tolerance)
    left, right = find_ridge_crests(y, z, level=level, tolerance=tolerance, tool_y=tool_y)
    width = 0.0 if edges is None else float(edges[1] - edges[0])
    if left is None and right is None:
        return SurfaceMetrics(width, 0.0, 0.0, edges, None, None, None)
    throw_range = (
        left[0] if left is not None else float(tool_y),
        right[0] if right is not None else float(tool_y),
    )
    ridge = max(crest[1] for crest in (left, right) if crest is not None)
    return SurfaceMetrics(
        width, throw_range[1] - throw_range[0], ridge, edges, left, right, throw_range
    )


def _height_profile(y, z, level: float, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Checked profile as (y, height above level), NaN heights dropped."""
    y = check_array("y", y, (-1,))
    z = np.asarray(z, dtype=float)
    if z.shape != y.shape:
        raise InputError("z", f"array of shape {z.shape}", f"the shape of y {y.shape}")
    if not np.isfinite(level):
        raise InputError("level", level, "a finite height in m")
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise InputError("tolerance", tolerance, "a finite height ≥ 0 m")
    keep = np.isfinite(z)
    y, z = y[keep], z[keep]
    if len(y) < 2 or not np.all(np.isfinite(y)) or np.any(np.diff(y) <= 0):
        raise InputError("y", "fewer than 2 points or not increasing", "increasing positions")
    return y, z - level


def _band_entry(y: np.ndarray, h: np.ndarray, index: int, step: int, tolerance: float) -> float:
    """Where the profile, leaving point ``index`` (outside the band) by ``step``, reaches the
    band ``±tolerance``; the profile's end if it never does."""
    j = index + step
    if j < 0 or j >= len(y):
        return float(y[index])
    bound = np.sign(h[index]) * tolerance
    return float(y[j] + (y[index] - y[j]) * (bound - h[j]) / (h[index] - h[j]))


def _crest(
    y: np.ndarray, h: np.ndarray, side: np.ndarray, tolerance: float
) -> tuple[float, float] | None:
    """Crest ``(y, height)`` among the consecutive indices ``side``, or None."""
    if side.size == 0 or h[side].max() <= tolerance:
        return None
    top = int(side[np.argmax(h[side])])
    end = top
    while end + 1 <= side[-1] and h[end + 1] == h[top]:
        end += 1
    return float(0.5 * (y[top] + y[end])), float(h[top])
