"""The lifting-cylinder pile measured from its particles (the paper, §2.3.1), robust to strays.

- only the *connected pile* counts: the particles linked to the floor inside the cap through
  chains of touching particles (gap ≤ 5 % of the diameter); a particle bouncing in the air or
  lying apart is ignored;
- the **pile height** is the median, over the x–y cells (one diameter square) whose centres lie
  within ``central_radius`` of the axis, of the highest particle top in each cell: one particle
  perched on the crest moves it by at most one cell's vote;
- the **surface profile** is the highest particle top in radial bins one diameter wide; the
  **angle of repose** is the slope of a straight line fitted to it between ``central_radius``
  and the cap rim. A cone has formed when that line fits (R² ≥ ``cone_r2``); otherwise the
  pile is a dome (the paper's case) and no angle is reported.

The test that makes the pile is :mod:`soilbin.experiments.repose`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from soilbin.errors import InputError


@dataclass
class PileMeasure:
    """The pile left in the cap (m, degrees; heights above the floor).

    Attributes
    ----------
    pile_height : float
        Median of the highest particle tops in the central cells.
    angle_of_repose_deg : float or None
        Slope angle of the line fitted to the surface profile; None when no cone formed.
    cone_formed : bool
        Whether the straight line fits the profile (R² ≥ the threshold).
    profile_fit_r2 : float
        R² of that line (NaN when the flank has fewer than three bins).
    pile_particles, stray_particles : int
        Particles in the connected pile, and particles not connected to it.
    profile_radius, profile_height : list of float
        The surface profile: bin centres and highest tops.
    """

    pile_height: float
    angle_of_repose_deg: float | None
    cone_formed: bool
    profile_fit_r2: float
    pile_particles: int
    stray_particles: int
    profile_radius: list = field(default_factory=list)
    profile_height: list = field(default_factory=list)
    fit_intercept: float = math.nan
    fit_slope: float = math.nan


def find_connected_pile(positions, radii, floor_z, cap_radius, gap=0.05) -> np.ndarray:
    """Mask of the particles joined to the floor inside the cap through touching neighbours.

    Two particles are linked when the gap between their surfaces is at most *gap* × the mean
    diameter; a particle rests on the floor when its bottom is within that gap of *floor_z*.

    Examples
    --------
    >>> x = np.array([[0, 0, 0.004], [0, 0, 0.012], [0, 0, 0.05]])
    >>> find_connected_pile(x, np.full(3, 0.004), 0.0, 0.05).tolist()
    [True, True, False]
    """
    positions = np.asarray(positions, float)
    radii = np.asarray(radii, float)
    n = len(radii)
    if n == 0:
        return np.zeros(0, bool)
    tol = gap * 2.0 * float(radii.mean())
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * float(radii.max()) + tol, output_type="ndarray")
    if len(pairs):
        dist = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
        pairs = pairs[dist <= radii[pairs[:, 0]] + radii[pairs[:, 1]] + tol]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    r_axis = np.hypot(positions[:, 0], positions[:, 1])
    grounded = (positions[:, 2] - radii <= floor_z + tol) & (r_axis <= cap_radius)
    return np.isin(labels, np.unique(labels[grounded]))


def measure_pile(
    positions,
    radii,
    floor_z: float = 0.0,
    cap_radius: float = 0.05,
    central_radius: float | None = None,
    cone_r2: float = 0.95,
) -> PileMeasure:
    """Pile height, surface profile and angle of repose of the particles on the floor.

    Parameters
    ----------
    positions : ndarray (N, 3)
        Particle centres, m, the pile's axis along z through x = y = 0.
    radii : ndarray (N,)
        m.
    floor_z : float
        Height of the floor, m (heights are reported above it).
    cap_radius : float
        Inner radius of the cap, m: the profile is fitted up to it.
    central_radius : float, optional
        Radius of the central region giving the height, m (default: one mean diameter).
    cone_r2 : float
        R² of the straight profile fit from which a cone (and an angle) is reported.

    Returns
    -------
    PileMeasure

    Examples
    --------
    A cone 40 mm tall with 30° flanks built of 2 mm spheres:

    >>> g = np.arange(-0.05, 0.05, 0.002)
    >>> x, y, z = (a.ravel() for a in np.meshgrid(g, g, np.arange(0.001, 0.05, 0.002)))
    >>> keep = z + 0.001 <= 0.04 - np.tan(np.radians(30)) * np.hypot(x, y)
    >>> m = measure_pile(np.c_[x, y, z][keep], np.full(keep.sum(), 0.001), central_radius=0.004)
    >>> round(m.pile_height, 3), round(m.angle_of_repose_deg)
    (0.038, 30)
    """
    positions = np.asarray(positions, float)
    radii = np.asarray(radii, float)
    if len(radii) == 0:
        raise InputError("particles", 0, "at least one particle on the floor")
    pile = find_connected_pile(positions, radii, floor_z, cap_radius)
    if not pile.any():
        raise InputError("particles", "none on the floor inside the cap", "a pile in the cap")
    x, y, z = positions[pile].T
    top = z + radii[pile] - floor_z
    d = 2.0 * float(radii.mean())
    central = d if central_radius is None else float(central_radius)

    cx, cy = np.floor(x / d).astype(np.int64), np.floor(y / d).astype(np.int64)
    cells: dict[tuple[int, int], float] = {}
    for key, t in zip(zip(cx.tolist(), cy.tolist(), strict=True), top.tolist(), strict=True):
        cells[key] = max(cells.get(key, -math.inf), t)
    central_tops = [
        t for (i, j), t in cells.items() if math.hypot((i + 0.5) * d, (j + 0.5) * d) <= central
    ]
    if not central_tops:  # the central region is smaller than one cell: nearest cell
        nearest = min(cells, key=lambda k: math.hypot((k[0] + 0.5) * d, (k[1] + 0.5) * d))
        central_tops = [cells[nearest]]
    height = float(np.median(central_tops))

    r = np.hypot(x, y)
    edges = np.arange(0.0, max(float(r.max()), cap_radius) + d, d)
    which = np.digitize(r, edges) - 1
    profile_r, profile_h = [], []
    for b in range(len(edges) - 1):
        sel = which == b
        if sel.any():
            profile_r.append(0.5 * (edges[b] + edges[b + 1]))
            profile_h.append(float(top[sel].max()))
    pr, ph = np.array(profile_r), np.array(profile_h)
    flank = (pr >= central) & (pr <= cap_radius)
    r2, slope, intercept = math.nan, math.nan, math.nan
    if flank.sum() >= 3 and np.ptp(ph[flank]) > 0:
        fit = stats.linregress(pr[flank], ph[flank])
        r2, slope, intercept = float(fit.rvalue**2), float(fit.slope), float(fit.intercept)
    cone = bool(np.isfinite(r2) and r2 >= cone_r2 and slope < 0)
    angle = float(np.degrees(np.arctan(-slope))) if cone else None
    return PileMeasure(
        pile_height=height,
        angle_of_repose_deg=angle,
        cone_formed=cone,
        profile_fit_r2=r2,
        pile_particles=int(pile.sum()),
        stray_particles=int((~pile).sum()),
        profile_radius=pr.tolist(),
        profile_height=ph.tolist(),
        fit_intercept=intercept,
        fit_slope=slope,
    )
