"""Pin-profiler scans → furrow cross-sectional area and depth, furrow width, lateral soil throw,
ridge height.

The paper's profiler (section 2.7.1) is a 1000 mm wide frame of 120 contiguous steel pins. At
each measurement location it records two scans across the furrow: the post-tillage *surface*
and, after the loosened soil is excavated, the *failure boundary*. Heights here are relative to
the undisturbed (original) soil surface, z = 0, positive up (m); y is lateral (m).

Each scan is taken as the piecewise-linear curve through its pin readings. From the failure
boundary:

furrow
    the contiguous stretch of the failure boundary below the original surface (z < 0) that
    contains the deepest boundary reading; its ends are where the boundary crosses z = 0
    (linear interpolation between pins). The boundary must return to z = 0 inside the scan.
furrow cross-sectional area (m²)
    the area enclosed by the failure boundary and the original surface line z = 0 over the
    furrow, ``∫ -z_boundary(y) dy`` between its ends (exact for the piecewise-linear curve).
furrow depth (m)
    the deepest failure-boundary reading below the original surface.

From the surface scan, with the definitions the DEM uses on its top surface
(:func:`soilbin.analysis.surface.measure_surface_profile`, the paper's Figure 7b): the **furrow
width**, the **lateral soil throw** and the **ridge height**. The tool centre plane, which
separates the two ridges, is taken midway between the ends of the furrow, and ``tolerance``
(m) is the deviation from z = 0 that still counts as the original surface (above the
profiler's reading noise).

File layout (CSV, SI units)::

    # SYNTHETIC EXAMPLE: not measured data
    # profiler_width = 1.0
    # pin_count = 120
    location,pin,surface_z,boundary_z
    1,1,0.001,0.000
    ...

Pins are numbered 1..pin_count across the frame; pin ``i`` sits at
``y = (i - 0.5) * profiler_width / pin_count - profiler_width / 2``. A ``y`` column (m) may
replace ``pin``. ``location`` is optional (a single location).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from soilbin.analysis.surface import SurfaceMetrics, measure_surface_profile
from soilbin.errors import InputError
from soilbin.field.files import read_field_csv
from soilbin.stats import summarize_groups

PROFILE_METRICS = (
    "furrow_cross_section_area",
    "furrow_width",
    "furrow_depth",
    "lateral_soil_throw",
    "ridge_height",
)
PROFILE_UNITS = {
    "furrow_cross_section_area": "m2",
    "furrow_width": "m",
    "furrow_depth": "m",
    "lateral_soil_throw": "m",
    "ridge_height": "m",
}
PAPER_PROFILER_WIDTH = 1.0
PAPER_PIN_COUNT = 120


@dataclass(frozen=True)
class ProfileAnalysis:
    """Furrow metrics of a profiler file.

    Attributes
    ----------
    locations : pandas.DataFrame
        One row per location: ``location`` and the :data:`PROFILE_METRICS` (SI units).
    summary : pandas.DataFrame
        One row per metric: mean, SD, 95 % CI and CV over the locations
        (see :func:`soilbin.stats.summarize_groups`).
    """

    locations: pd.DataFrame
    summary: pd.DataFrame


def _crossing(y: np.ndarray, f: np.ndarray, i: int, j: int) -> float:
    """Lateral position where the line from pin i to pin j crosses f = 0."""
    return float(y[i] + (0.0 - f[i]) / (f[j] - f[i]) * (y[j] - y[i]))


def _check_scan(y: np.ndarray, z: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    y, z = np.asarray(y, dtype=float), np.asarray(z, dtype=float)
    if y.shape != z.shape or y.ndim != 1 or y.size < 2:
        raise InputError(name, f"{y.size} points", "at least 2 (y, z) readings of equal length")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
        raise InputError(name, "non-finite readings", "finite y and z (m)")
    if np.any(np.diff(y) <= 0):
        raise InputError(name, "unordered pins", "strictly increasing lateral positions y")
    return y, z


def find_furrow_edges(y: np.ndarray, boundary_z: np.ndarray) -> tuple[float, float]:
    """Lateral positions where the failure boundary of the furrow meets the original surface.

    Parameters
    ----------
    y : (n,) array_like
        Lateral pin positions (m), increasing.
    boundary_z : (n,) array_like
        Failure-boundary heights relative to the original surface (m).

    Returns
    -------
    (left, right) : tuple of float
        Ends of the furrow (m), see the module docstring.

    Examples
    --------
    >>> find_furrow_edges([-0.3, -0.1, 0.0, 0.1, 0.3], [0.0, 0.0, -0.2, 0.0, 0.0])
    (-0.1, 0.1)
    """
    y, z = _check_scan(y, boundary_z, "boundary_z")
    deepest = int(np.argmin(z))
    if z[deepest] >= 0:
        raise InputError("boundary_z", float(z[deepest]), "below the original surface somewhere")
    left = deepest
    while left > 0 and z[left - 1] < 0:
        left -= 1
    right = deepest
    while right < z.size - 1 and z[right + 1] < 0:
        right += 1
    if left == 0 or right == z.size - 1:
        raise InputError("boundary_z", "furrow open at the scan edge", "back at z >= 0 in the scan")
    return _crossing(y, z, left - 1, left), _crossing(y, z, right, right + 1)


def compute_furrow_area(y: np.ndarray, boundary_z: np.ndarray) -> float:
    """Area enclosed by the failure boundary and the original surface line z = 0 (m²).

    Parameters
    ----------
    y, boundary_z : see :func:`find_furrow_edges`.

    Returns
    -------
    float
        ``∫ -z dy`` over the furrow (exact for the piecewise-linear scan).

    Examples
    --------
    >>> round(compute_furrow_area([-0.3, -0.1, 0.0, 0.1, 0.3], [0.0, 0.0, -0.2, 0.0, 0.0]), 12)
    0.02
    """
    y, z = _check_scan(y, boundary_z, "boundary_z")
    left, right = find_furrow_edges(y, z)
    inner = (y > left) & (y < right)
    ys = np.concatenate(([left], y[inner], [right]))
    depth = np.concatenate(([0.0], -z[inner], [0.0]))
    return float(np.trapezoid(depth, ys))


def measure_surface_scan(
    y: np.ndarray, surface_z: np.ndarray, boundary_z: np.ndarray, tolerance: float = 0.0
) -> SurfaceMetrics:
    """Furrow width, lateral soil throw and ridge height of one surface scan (m).

    :func:`soilbin.analysis.surface.measure_surface_profile` on the surface scan, with the tool
    centre plane midway between the furrow ends of the failure-boundary scan.

    Parameters
    ----------
    y, surface_z, boundary_z, tolerance : see :func:`measure_furrow_profile`.

    Examples
    --------
    >>> y = [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
    >>> m = measure_surface_scan(y, [0.0, 0.0, 0.03, 0.0, 0.03, 0.0, 0.0],
    ...                          [0.0, 0.0, -0.1, -0.2, -0.1, 0.0, 0.0])
    >>> m.left_crest, m.right_crest
    ((-0.1, 0.03), (0.1, 0.03))
    """
    y, boundary = _check_scan(y, boundary_z, "boundary_z")
    _, surface = _check_scan(y, surface_z, "surface_z")
    left, right = find_furrow_edges(y, boundary)
    return measure_surface_profile(y, surface, tolerance=tolerance, tool_y=0.5 * (left + right))


def measure_furrow_profile(
    y: np.ndarray, surface_z: np.ndarray, boundary_z: np.ndarray, tolerance: float = 0.0
) -> dict[str, float]:
    """All furrow metrics of one location (SI units, keys of :data:`PROFILE_METRICS`).

    Parameters
    ----------
    y : (n,) array_like
        Lateral pin positions (m), increasing.
    surface_z, boundary_z : (n,) array_like
        Post-tillage surface and failure-boundary heights relative to the original surface (m).
    tolerance : float
        Deviation from the original surface (m, >= 0) that counts as level on the surface scan.

    Examples
    --------
    >>> y = [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
    >>> surface = [0.0, 0.0, 0.03, 0.0, 0.03, 0.0, 0.0]
    >>> m = measure_furrow_profile(y, surface, [0.0, 0.0, -0.1, -0.2, -0.1, 0.0, 0.0])
    >>> round(m["furrow_width"], 9), round(m["lateral_soil_throw"], 9), m["ridge_height"]
    (0.4, 0.2, 0.03)
    """
    y, boundary = _check_scan(y, boundary_z, "boundary_z")
    measures = measure_surface_scan(y, surface_z, boundary, tolerance)
    return {
        "furrow_cross_section_area": compute_furrow_area(y, boundary),
        "furrow_width": measures.furrow_width,
        "furrow_depth": float(-boundary.min()),
        "lateral_soil_throw": measures.lateral_soil_throw,
        "ridge_height": measures.ridge_height,
    }


def pin_positions(pin_count: int = PAPER_PIN_COUNT, profiler_width: float = PAPER_PROFILER_WIDTH):
    """Lateral centre of each of *pin_count* contiguous pins across *profiler_width* (m).

    Examples
    --------
    >>> pin_positions(4, 1.0).tolist()
    [-0.375, -0.125, 0.125, 0.375]
    """
    if int(pin_count) != pin_count or pin_count < 2:
        raise InputError("pin_count", pin_count, "an integer >= 2")
    if not np.isfinite(profiler_width) or profiler_width <= 0:
        raise InputError("profiler_width", profiler_width, "> 0 (m)")
    pitch = profiler_width / pin_count
    return (np.arange(int(pin_count)) + 0.5) * pitch - profiler_width / 2.0


def analyze_profiles(
    table: pd.DataFrame,
    tolerance: float = 0.0,
    profiler_width: float = PAPER_PROFILER_WIDTH,
    pin_count: int = PAPER_PIN_COUNT,
    confidence: float = 0.95,
) -> ProfileAnalysis:
    """Furrow metrics at every location of a profiler table and their mean ± SD over locations.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``surface_z``, ``boundary_z`` (m), ``pin`` (1..pin_count) or ``y`` (m), and
        optionally ``location``.
    tolerance : float
        See :func:`measure_furrow_profile` (m).
    profiler_width, pin_count : float, int
        Frame width (m) and pin count, used to place numbered pins (the paper's: 1.0 m, 120).
    confidence : float
        Confidence level of the intervals over locations.

    Returns
    -------
    ProfileAnalysis

    Examples
    --------
    >>> df = pd.DataFrame({"y": [-0.3, -0.1, 0.0, 0.1, 0.3], "surface_z": 0.0,
    ...                    "boundary_z": [0.0, 0.0, -0.2, 0.0, 0.0]})
    >>> round(float(analyze_profiles(df).locations.loc[0, "furrow_cross_section_area"]), 12)
    0.02
    """
    needed = {"surface_z", "boundary_z"}
    if not needed <= set(table.columns) or not {"pin", "y"} & set(table.columns):
        raise InputError(
            "columns", list(table.columns), "surface_z, boundary_z and pin or y (location opt.)"
        )
    data = table.copy()
    if "y" not in data.columns:
        positions = pin_positions(pin_count, profiler_width)
        pins = data["pin"].to_numpy()
        if not np.all(np.isin(pins, np.arange(1, int(pin_count) + 1))):
            raise InputError(
                "pin",
                sorted(set(pins.tolist()) - set(range(1, pin_count + 1))),
                f"pin numbers 1..{pin_count}",
            )
        data["y"] = positions[pins.astype(int) - 1]
    if "location" not in data.columns:
        data["location"] = 1
    rows = []
    for location, part in data.groupby("location", sort=True):
        part = part.sort_values("y")
        metrics = measure_furrow_profile(
            part["y"].to_numpy(),
            part["surface_z"].to_numpy(),
            part["boundary_z"].to_numpy(),
            tolerance,
        )
        rows.append({"location": location, **metrics})
    locations = pd.DataFrame(rows)
    summary = summarize_groups(
        locations.assign(all_locations="all"), "all_locations", list(PROFILE_METRICS), confidence
    ).drop(columns="all_locations")
    summary["unit"] = summary["metric"].map(PROFILE_UNITS)
    return ProfileAnalysis(locations, summary)


def analyze_profile_file(
    path: str | Path, tolerance: float = 0.0, confidence: float = 0.95
) -> ProfileAnalysis:
    """Read a profiler CSV file and run :func:`analyze_profiles` on it.

    ``# profiler_width = ...`` (m) and ``# pin_count = ...`` header lines override the paper's
    1.0 m and 120 pins.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "p.csv")
    >>> rows = "\\n".join(f"{i},0.0,{-0.1 if i == 3 else 0.0}" for i in range(1, 6))
    >>> _ = open(p, "w").write("# profiler_width = 0.5\\n# pin_count = 5\\n"
    ...                        "pin,surface_z,boundary_z\\n" + rows + "\\n")
    >>> round(float(analyze_profile_file(p).locations.loc[0, "furrow_depth"]), 12)
    0.1
    """
    loaded = read_field_csv(path)
    meta = loaded.metadata
    try:
        width = float(meta.get("profiler_width", PAPER_PROFILER_WIDTH))
        count = int(meta.get("pin_count", PAPER_PIN_COUNT))
    except ValueError:
        raise InputError("profiler header", meta, "numeric profiler_width (m), pin_count") from None
    return analyze_profiles(loaded.table, tolerance, width, count, confidence)
