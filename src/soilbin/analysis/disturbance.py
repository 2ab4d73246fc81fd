"""Dislodged and disturbed particles, and the depth-wise distribution of disturbance (§3.4.3).

- A particle is **dislodged** when its centre lies above the original surface by more than a
  tolerance (default: its own radius, i.e. the whole particle is above the surface).
- A particle is **disturbed** when its speed exceeds a threshold; by default the threshold is
  the largest speed found in a velocity snapshot just before tillage (the paper's 1.8 mm/s rule:
  anything faster than the settled bed's background motion was moved by the tool).
- Depth layers (default 0–75, 75–150, 150–225 mm) are counted on each particle's depth before
  tillage when the pre-tillage positions are given, and the share of each layer in all disturbed
  particles of the layers is returned, top layer first (the shares sum to 1).
"""

from __future__ import annotations

import numpy as np

from soilbin.analysis.frames import check_array
from soilbin.errors import InputError

DEFAULT_LAYER_EDGES = (0.0, 0.075, 0.150, 0.225)
"""Depth-layer boundaries below the original surface, m (the paper's three layers)."""


def find_dislodged_particles(positions, radii, *, level: float = 0.0, tolerance=None):
    """Mask of particles whose centre is above ``level`` by more than ``tolerance``.

    Parameters
    ----------
    positions : (N, 3) array, m.
    radii : (N,) array, m.
    level : float, m — original surface height.
    tolerance : float or None, m — None uses each particle's radius.

    Examples
    --------
    >>> find_dislodged_particles([[0, 0, 0.005], [0, 0, 0.003]], [0.004, 0.004]).tolist()
    [True, False]
    """
    p = check_array("positions", positions, (-1, 3))
    r = check_array("radii", radii, (len(p),))
    tol = r if tolerance is None else float(tolerance)
    if np.any(np.asarray(tol) < 0):
        raise InputError("tolerance", tolerance, "≥ 0 m")
    return p[:, 2] - level > tol


def compute_speed_threshold(velocities) -> float:
    """Largest particle speed in a pre-tillage snapshot, m/s (the disturbance threshold).

    Examples
    --------
    >>> compute_speed_threshold([[0.0, 0.0, -0.0018], [0.001, 0.0, 0.0]])
    0.0018
    """
    v = check_array("velocities", velocities, (-1, 3))
    if len(v) == 0:
        raise InputError("velocities", "empty snapshot", "at least one particle")
    return float(np.max(np.linalg.norm(v, axis=1)))


def find_disturbed_particles(velocities, threshold: float) -> np.ndarray:
    """Mask of particles moving faster than ``threshold`` (m/s).

    Examples
    --------
    >>> find_disturbed_particles([[0.002, 0, 0], [0.001, 0, 0]], 0.0018).tolist()
    [True, False]
    """
    v = check_array("velocities", velocities, (-1, 3))
    if not threshold >= 0:
        raise InputError("threshold", threshold, "a speed ≥ 0 m/s")
    return np.linalg.norm(v, axis=1) > threshold


def compute_disturbed_fraction_by_layer(
    depths, disturbed, layer_edges=DEFAULT_LAYER_EDGES
) -> np.ndarray:
    """Share of the disturbed particles in each depth layer, top layer first.

    Parameters
    ----------
    depths : (N,) array, m — depth below the original surface (−z), preferably before tillage.
    disturbed : (N,) bool array.
    layer_edges : increasing sequence, m — layer boundaries (layer i is
        ``edges[i] ≤ depth < edges[i+1]``).

    Returns
    -------
    (len(layer_edges) − 1,) array — fractions summing to 1 (all zero if none is disturbed).

    Examples
    --------
    >>> depths = np.array([0.01, 0.02, 0.1, 0.2, 0.3])
    >>> compute_disturbed_fraction_by_layer(depths, np.ones(5, bool)).tolist()
    [0.5, 0.25, 0.25]
    """
    d = check_array("depths", depths, (-1,))
    mask = np.asarray(disturbed, dtype=bool)
    if mask.shape != d.shape:
        raise InputError("disturbed", f"array of shape {mask.shape}", f"shape {d.shape}")
    edges = check_array("layer_edges", layer_edges, (-1,))
    if len(edges) < 2 or np.any(np.diff(edges) <= 0):
        raise InputError("layer_edges", tuple(edges), "at least two increasing depths in m")
    counts, _ = np.histogram(d[mask], bins=edges)
    total = counts.sum()
    return counts / total if total else np.zeros(len(counts))


def match_positions(reference_ids, ids, reference_positions) -> np.ndarray:
    """Reference (e.g. pre-tillage) positions of the particles named by ``ids``.

    Examples
    --------
    >>> match_positions([7, 3], [3], [[0, 0, -0.1], [0, 0, -0.2]]).tolist()
    [[0.0, 0.0, -0.2]]
    """
    ref_ids = np.asarray(reference_ids)
    ids = np.asarray(ids)
    ref = check_array("reference_positions", reference_positions, (len(ref_ids), 3))
    order = np.argsort(ref_ids)
    where = np.searchsorted(ref_ids, ids, sorter=order)
    where = np.clip(where, 0, len(ref_ids) - 1)
    found = ref_ids[order[where]] == ids if len(ref_ids) else np.zeros(len(ids), bool)
    if not np.all(found):
        raise InputError("ids", f"{int((~found).sum())} ids not in the reference", "known ids")
    return ref[order[where]]
