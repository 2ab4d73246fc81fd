"""Post-tillage surface profile and its furrow metrics (paper Figure 7b, Table 4).

The functions take a profile as two arrays, lateral position ``y`` (m) and surface height ``z``
(m), so the same code serves a DEM surface (:func:`extract_surface_profile`) and a measured
pin-profiler scan.

Definitions (Figure 7b is not in the text; these are the usual furrow-profile definitions of the
narrow-opener literature, Solhjou et al. and Aikins et al. 2021, made precise). ``level`` is the
original surface height (0 m by default) and ``tolerance`` the height a deviation must exceed to
count, to ignore surface roughness:

- **furrow width**: the width, at the original surface level, of the contiguous stretch around
  the tool plane where the surface lies below ``level − tolerance``. Its two ends are where the
  surface crosses the original level (linear interpolation between profile points). If the
  surface above the tool plane is not below the level, the furrow width is 0.
- **lateral soil throw**: the total lateral extent of the soil thrown onto the original surface,
  i.e. the distance between the outer ends of the two runs where the surface lies above
  ``level + tolerance`` nearest to the furrow on either side (each end again at the crossing of
  the original level). With no raised run on one side, that side's extent ends at the furrow
  edge (or the tool plane).
- **ridge height**: the largest height of the surface above the original surface within the
  lateral soil throw (0 if there is none).

These are what a pin profiler measures against a straight edge laid on the undisturbed surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soilbin.analysis.frames import check_array
from soilbin.errors import InputError


@dataclass(frozen=True)
class SurfaceMetrics:
    """Furrow metrics from a surface profile, m (see the module's definitions).

    ``throw_range`` is (y_left, y_right) of the lateral soil throw, ``furrow_range`` the same
    for the furrow (None when the width is 0).
    """

    furrow_width: float
    lateral_soil_throw: float
    ridge_height: float
    furrow_range: tuple[float, float] | None
    throw_range: tuple[float, float] | None


def extract_surface_profile(
    positions, radii, *, bin_width: float, y_range: tuple[float, float], x_range=None
) -> tuple[np.ndarray, np.ndarray]:
    """Surface height per lateral bin: the highest particle top (z + r) in each y bin.

    Parameters
    ----------
    positions : (N, 3) array, m.
    radii : (N,) array, m.
    bin_width : float, m — e.g. one particle diameter.
    y_range : (y_min, y_max), m.
    x_range : (x_min, x_max), optional, m — only particles in this stretch along travel.

    Returns
    -------
    y : (nb,) array, m — bin centres.
    z : (nb,) array, m — surface height (NaN for an empty bin).

    Examples
    --------
    >>> y, z = extract_surface_profile([[0, -0.01, 0.0], [0, -0.012, 0.02], [0, 0.01, -0.005]],
    ...                                [0.004] * 3, bin_width=0.02, y_range=(-0.02, 0.02))
    >>> np.round(z, 3).tolist()
    [0.024, -0.001]
    """
    p = check_array("positions", positions, (-1, 3))
    r = check_array("radii", radii, (len(p),))
    if not bin_width > 0:
        raise InputError("bin_width", bin_width, "a positive width in m")
    y_min, y_max = map(float, y_range)
    if not y_min < y_max:
        raise InputError("y_range", y_range, "(y_min, y_max) with y_min < y_max")
    if x_range is not None:
        keep = (p[:, 0] >= x_range[0]) & (p[:, 0] < x_range[1])
        p, r = p[keep], r[keep]
    count = int(np.ceil((y_max - y_min) / bin_width - 1e-9))
    edges = y_min + bin_width * np.arange(count + 1)
    index = np.floor((p[:, 1] - y_min) / bin_width).astype(int)
    inside = (index >= 0) & (index < count)
    top = np.full(count, -np.inf)
    np.maximum.at(top, index[inside], p[inside, 2] + r[inside])
    top[np.isinf(top)] = np.nan
    return 0.5 * (edges[1:] + edges[:-1]), top


def measure_surface_profile(
    y, z, *, level: float = 0.0, tolerance: float = 0.0, tool_y: float = 0.0
) -> SurfaceMetrics:
    """Furrow width, lateral soil throw and ridge height of a surface profile.

    Parameters
    ----------
    y : (M,) array, m — lateral positions, increasing (NaN heights are dropped).
    z : (M,) array, m — surface height.
    level : float, m — original surface height.
    tolerance : float, m — deviations within ±tolerance of ``level`` count as level.
    tool_y : float, m — the tool centre plane.

    Examples
    --------
    A trench 0.2 m wide between two triangular ridges 0.05 m high, each reaching 0.1 m outward:

    >>> y = np.array([-0.3, -0.2, -0.15, -0.1, 0.0, 0.1, 0.15, 0.2, 0.3])
    >>> z = np.array([0.0, 0.0, 0.05, 0.0, -0.1, 0.0, 0.05, 0.0, 0.0])
    >>> m = measure_surface_profile(y, z)
    >>> round(m.furrow_width, 3), round(m.lateral_soil_throw, 3), round(m.ridge_height, 3)
    (0.2, 0.4, 0.05)
    """
    y = check_array("y", y, (-1,))
    z = np.asarray(z, dtype=float)
    if z.shape != y.shape:
        raise InputError("z", f"array of shape {z.shape}", f"the shape of y {y.shape}")
    keep = np.isfinite(z)
    y, z = y[keep], z[keep]
    if len(y) < 2 or np.any(np.diff(y) <= 0):
        raise InputError("y", "fewer than 2 points or not increasing", "increasing positions")
    if not y[0] <= tool_y <= y[-1]:
        raise InputError("tool_y", tool_y, f"within the profile [{y[0]}, {y[-1]}]")
    if tolerance < 0:
        raise InputError("tolerance", tolerance, "≥ 0 m")
    h = z - level
    state = np.where(h < -tolerance, -1, np.where(h > tolerance, 1, 0))
    centre = int(np.argmin(np.abs(y - tool_y)))
    furrow_range = None
    if state[centre] == -1:
        lo, hi = _run(state, centre, -1)
        furrow_range = (_crossing(y, h, lo, -1), _crossing(y, h, hi, +1))
        inner_lo, inner_hi = lo - 1, hi + 1
        left_end, right_end = furrow_range
    else:
        inner_lo, inner_hi = centre, centre
        left_end = right_end = float(y[centre])
    throw_lo = throw_hi = None
    left = _next_run(state, inner_lo, -1)
    if left is not None:
        lo, _ = _run(state, left, 1)
        throw_lo = lo
        left_end = _crossing(y, h, lo, -1)
    right = _next_run(state, inner_hi, +1)
    if right is not None:
        _, hi = _run(state, right, 1)
        throw_hi = hi
        right_end = _crossing(y, h, hi, +1)
    if throw_lo is None and throw_hi is None and state[centre] != 1:
        return SurfaceMetrics(_width(furrow_range), 0.0, 0.0, furrow_range, None)
    lo_index = throw_lo if throw_lo is not None else centre
    hi_index = throw_hi if throw_hi is not None else centre
    ridge = float(max(0.0, np.max(h[lo_index : hi_index + 1])))
    return SurfaceMetrics(
        _width(furrow_range), right_end - left_end, ridge, furrow_range, (left_end, right_end)
    )


def _width(bounds) -> float:
    return 0.0 if bounds is None else float(bounds[1] - bounds[0])


def _run(state: np.ndarray, start: int, value: int) -> tuple[int, int]:
    """Index range of the run of ``value`` (or level-or-``value`` for ridges) around start."""
    lo = hi = start
    while lo > 0 and state[lo - 1] == value:
        lo -= 1
    while hi < len(state) - 1 and state[hi + 1] == value:
        hi += 1
    return lo, hi


def _next_run(state: np.ndarray, start: int, step: int) -> int | None:
    """First index, walking from ``start`` by ``step``, where the surface is raised."""
    i = start
    while 0 <= i < len(state):
        if state[i] == 1:
            return i
        i += step
    return None


def _crossing(y: np.ndarray, h: np.ndarray, index: int, step: int) -> float:
    """Where the profile crosses the original level beyond the run ending at ``index``.

    Walks outward by ``step`` while the height keeps the sign of ``h[index]`` and interpolates
    linearly at the sign change; at the end of the profile, its last position.
    """
    sign = np.sign(h[index])
    i = index
    while 0 <= i + step < len(y) and np.sign(h[i + step]) == sign:
        i += step
    j = i + step
    if j < 0 or j >= len(y):
        return float(y[i])
    return float(y[i] + (y[j] - y[i]) * h[i] / (h[i] - h[j]))
