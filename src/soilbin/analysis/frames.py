"""Plain containers the analysis functions take: a particle snapshot and the analysis zone.

The experiment code builds these from engine state; nothing here imports the engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soilbin.errors import InputError


def check_array(field: str, value, shape: tuple) -> np.ndarray:
    """Return ``value`` as a finite float array of ``shape`` (``-1`` = any length).

    Examples
    --------
    >>> check_array("radii", [0.004, 0.004], (-1,)).shape
    (2,)
    """
    array = np.asarray(value, dtype=float)
    ok = array.ndim == len(shape)
    ok = ok and all(s in (-1, n) for s, n in zip(shape, array.shape, strict=False))
    if not ok:
        wanted = "×".join("N" if s == -1 else str(s) for s in shape)
        raise InputError(field, f"array of shape {array.shape}", f"an array of shape ({wanted})")
    if not np.all(np.isfinite(array)):
        raise InputError(field, "non-finite entries", "finite numbers")
    return array


@dataclass(frozen=True)
class ParticleFrame:
    """One particle snapshot.

    Attributes
    ----------
    positions : (N, 3) array, m — centres (x travel, y lateral, z up; surface at z = 0).
    velocities : (N, 3) array, m/s.
    radii : (N,) array, m.
    masses : (N,) array, kg.
    ids : (N,) int array or None — stable particle ids, used to match a particle between a
        pre-tillage and a post-tillage frame; ``None`` means "row order is the id".

    Examples
    --------
    >>> frame = ParticleFrame.from_arrays([[0, 0, -0.01]], [[0, 0, 0]], [0.004], [0.0005])
    >>> frame.count
    1
    """

    positions: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    masses: np.ndarray
    ids: np.ndarray | None = None

    @classmethod
    def from_arrays(cls, positions, velocities, radii, masses, ids=None) -> ParticleFrame:
        """Validate and build a frame from array-likes (see the class for units)."""
        p = check_array("positions", positions, (-1, 3))
        n = len(p)
        v = check_array("velocities", velocities, (n, 3))
        r = check_array("radii", radii, (n,))
        m = check_array("masses", masses, (n,))
        if np.any(r <= 0):
            raise InputError("radii", "non-positive entries", "positive radii in m")
        if np.any(m <= 0):
            raise InputError("masses", "non-positive entries", "positive masses in kg")
        if ids is not None:
            ids = np.asarray(ids)
            if ids.shape != (n,) or len(np.unique(ids)) != n:
                raise InputError("ids", f"array of shape {ids.shape}", f"{n} unique ids")
        return cls(p, v, r, m, ids)

    @classmethod
    def from_dict(cls, data: dict) -> ParticleFrame:
        """Build a frame from a dict with keys positions, velocities, radii, masses[, ids]."""
        missing = {"positions", "velocities", "radii", "masses"} - set(data)
        if missing:
            raise InputError("frame", f"missing keys {sorted(missing)}", "all array keys present")
        return cls.from_arrays(
            data["positions"], data["velocities"], data["radii"], data["masses"], data.get("ids")
        )

    @property
    def count(self) -> int:
        """Number of particles."""
        return len(self.radii)

    @property
    def nominal_radius(self) -> float:
        """Mean particle radius, m (the lattice cell size is 2.4 × this)."""
        return float(np.mean(self.radii))


@dataclass(frozen=True)
class AnalysisZone:
    """The box in which the after-tillage soil is measured (paper Figure 8), m.

    ``x_min``–``x_max`` is the stretch along travel (the lattice cells' length, 600 mm in the
    paper), ``y_min``–``y_max`` the lateral span, ``z_min``–``z_max`` the depth span below the
    original surface (default 0–225 mm, the three disturbance layers).

    Examples
    --------
    >>> zone = AnalysisZone(x_min=0.7, x_max=1.3)
    >>> round(zone.length, 3), zone.depth
    (0.6, 0.225)
    """

    x_min: float
    x_max: float
    y_min: float = -0.4
    y_max: float = 0.4
    z_min: float = -0.225
    z_max: float = 0.0

    def __post_init__(self):
        for lo, hi in (("x_min", "x_max"), ("y_min", "y_max"), ("z_min", "z_max")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not (np.isfinite(a) and np.isfinite(b) and a < b):
                raise InputError(hi, b, f"a finite number greater than {lo} = {a}")
        if self.z_max > 0:
            raise InputError("z_max", self.z_max, "≤ 0 (the zone lies below the original surface)")

    @property
    def length(self) -> float:
        """Zone length along travel, m."""
        return self.x_max - self.x_min

    @property
    def depth(self) -> float:
        """Zone depth, m."""
        return self.z_max - self.z_min

    @property
    def volume(self) -> float:
        """Zone volume, m³."""
        return self.length * (self.y_max - self.y_min) * self.depth

    def contains(self, positions: np.ndarray, *, vertical: bool = True) -> np.ndarray:
        """Mask of centres inside the zone (x and y only when ``vertical`` is False)."""
        p = np.asarray(positions, dtype=float)
        inside = (p[:, 0] >= self.x_min) & (p[:, 0] < self.x_max)
        inside &= (p[:, 1] >= self.y_min) & (p[:, 1] < self.y_max)
        if vertical:
            inside &= (p[:, 2] >= self.z_min) & (p[:, 2] < self.z_max)
        return inside
