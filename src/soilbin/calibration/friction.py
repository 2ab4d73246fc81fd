"""Static friction coefficients from inclined-plane tests (ASTM G219 style): μ = tan θ."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from soilbin.errors import InputError


@dataclass(frozen=True)
class InclineFriction:
    """Friction coefficients of a series of inclined-plane tests.

    Attributes
    ----------
    angles_deg : tuple of float
        Sliding angle of each test (degrees).
    coefficients : tuple of float
        μ = tan θ of each test (dimensionless).
    mean : float
        Mean of the per-test coefficients.
    std : float
        Sample standard deviation (ddof = 1) of the coefficients; NaN for a single test.
    mean_angle_deg : float
        The angle whose tangent is the mean coefficient (degrees).
    """

    angles_deg: tuple[float, ...]
    coefficients: tuple[float, ...]
    mean: float
    std: float
    mean_angle_deg: float

    def to_dict(self) -> dict:
        """Plain-JSON form (NaN becomes None)."""
        out = asdict(self)
        out["angles_deg"] = list(self.angles_deg)
        out["coefficients"] = list(self.coefficients)
        out["std"] = None if np.isnan(self.std) else self.std
        return out


def friction_from_incline(angles_deg: Sequence[float]) -> InclineFriction:
    """Convert inclined-plane sliding angles to friction coefficients μ = tan θ.

    Parameters
    ----------
    angles_deg : sequence of float
        Plate angle at which the specimen began to slide, one per test, in degrees, each in
        [0, 90).

    Returns
    -------
    InclineFriction
        Per-test coefficients, their mean and sample standard deviation.

    Examples
    --------
    >>> result = friction_from_incline([45.0, 45.0])
    >>> round(result.mean, 12), result.std
    (1.0, 0.0)
    """
    angles = np.asarray(angles_deg, dtype=float).ravel()
    if angles.size == 0:
        raise InputError("angles", [], "at least one sliding angle in degrees")
    bad = angles[~((angles >= 0.0) & (angles < 90.0))]
    if bad.size:
        raise InputError("angle", float(bad[0]), "a sliding angle in degrees in [0, 90)")
    mu = np.tan(np.radians(angles))
    std = float(np.std(mu, ddof=1)) if mu.size > 1 else float("nan")
    mean = float(mu.mean())
    return InclineFriction(
        angles_deg=tuple(float(a) for a in angles),
        coefficients=tuple(float(m) for m in mu),
        mean=mean,
        std=std,
        mean_angle_deg=float(np.degrees(np.arctan(mean))),
    )
