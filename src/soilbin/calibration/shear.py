"""Mohr–Coulomb failure envelopes from direct shear tests.

The envelope τ = c + σ tan φ is fitted by least squares to every (normal stress, peak shear
stress) pair, replicates included. For a soil–steel interface the intercept is the adhesion c_a;
the paper (section 2.3.3) uses that intercept in Pa directly as the soil–tool adhesion energy
density of the linear cohesion model in J/m³ (1 Pa = 1 J/m³).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from soilbin.errors import InputError

#: Accepted column names (lower-case) and the factor that converts each to Pa.
NORMAL_STRESS_COLUMNS = {
    "normal_stress_pa": 1.0,
    "normal_stress": 1.0,
    "sigma_n_pa": 1.0,
    "sigma_n": 1.0,
    "normal_pa": 1.0,
    "normal": 1.0,
    "normal_stress_kpa": 1e3,
    "sigma_n_kpa": 1e3,
}
SHEAR_STRESS_COLUMNS = {
    "shear_stress_pa": 1.0,
    "shear_stress": 1.0,
    "tau_pa": 1.0,
    "tau": 1.0,
    "shear_pa": 1.0,
    "shear": 1.0,
    "shear_stress_kpa": 1e3,
    "tau_kpa": 1e3,
}


@dataclass(frozen=True)
class MohrCoulombFit:
    """A fitted Mohr–Coulomb envelope τ = intercept + σ tan φ.

    Attributes
    ----------
    intercept_Pa, intercept_se_Pa : float
        Cohesion (soil–soil) or adhesion (soil–tool) and its standard error, Pa (= J/m³ when
        used as a cohesion/adhesion energy density, as the paper does).
    friction_coefficient, friction_coefficient_se : float
        Slope tan φ and its standard error (dimensionless).
    friction_angle_deg, friction_angle_se_deg : float
        φ = atan(slope) and its standard error by the delta method, degrees.
    r_squared : float
        Coefficient of determination of the line.
    n_points, n_normal_stresses : int
        Number of tests and of distinct normal stresses.
    """

    intercept_Pa: float
    intercept_se_Pa: float
    friction_coefficient: float
    friction_coefficient_se: float
    friction_angle_deg: float
    friction_angle_se_deg: float
    r_squared: float
    n_points: int
    n_normal_stresses: int

    def shear_strength(self, normal_stress: float | np.ndarray) -> float | np.ndarray:
        """Shear strength τ (Pa) on the envelope at *normal_stress* (Pa)."""
        return self.intercept_Pa + self.friction_coefficient * np.asarray(normal_stress)

    def to_dict(self) -> dict:
        """Plain-JSON form."""
        return asdict(self)


def fit_mohr_coulomb(
    normal_stress: Sequence[float], shear_stress: Sequence[float]
) -> MohrCoulombFit:
    """Fit a Mohr–Coulomb failure envelope to direct shear results.

    Parameters
    ----------
    normal_stress : sequence of float
        Normal stress of each test, Pa.
    shear_stress : sequence of float
        Peak (failure) shear stress of each test, Pa. Replicates at one normal stress are
        fitted as separate points.

    Returns
    -------
    MohrCoulombFit
        Intercept (cohesion/adhesion, Pa), friction coefficient and angle, standard errors, R².

    Examples
    --------
    >>> fit = fit_mohr_coulomb([15e3, 25e3, 35e3], [21e3, 31e3, 41e3])
    >>> round(fit.intercept_Pa, 6), round(fit.friction_angle_deg, 6)
    (6000.0, 45.0)
    """
    sigma = np.asarray(normal_stress, dtype=float).ravel()
    tau = np.asarray(shear_stress, dtype=float).ravel()
    if sigma.size != tau.size:
        raise InputError("shear_stress", f"{tau.size} values", f"{sigma.size} values, one a test")
    if not (np.all(np.isfinite(sigma)) and np.all(np.isfinite(tau))):
        raise InputError("stresses", "non-finite values", "finite numbers in Pa")
    n_levels = np.unique(sigma).size
    if sigma.size < 3 or n_levels < 2:
        raise InputError(
            "tests",
            f"{sigma.size} points at {n_levels} normal stresses",
            "at least 3 points at 2 or more normal stresses",
        )
    line = stats.linregress(sigma, tau)
    slope = float(line.slope)
    return MohrCoulombFit(
        intercept_Pa=float(line.intercept),
        intercept_se_Pa=float(line.intercept_stderr),
        friction_coefficient=slope,
        friction_coefficient_se=float(line.stderr),
        friction_angle_deg=float(np.degrees(np.arctan(slope))),
        friction_angle_se_deg=float(np.degrees(line.stderr / (1.0 + slope**2))),
        r_squared=float(line.rvalue**2),
        n_points=int(sigma.size),
        n_normal_stresses=int(n_levels),
    )


def read_shear_tests(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read normal and shear stresses (returned in Pa) from a CSV file.

    Column names are matched case-insensitively against :data:`NORMAL_STRESS_COLUMNS` and
    :data:`SHEAR_STRESS_COLUMNS`; ``*_kPa`` columns are converted to Pa.

    Examples
    --------
    >>> import io
    >>> sigma, tau = read_shear_tests(io.StringIO("sigma_n_kPa,tau_kPa\\n15,20\\n"))
    >>> float(sigma[0]), float(tau[0])
    (15000.0, 20000.0)
    """
    table = pd.read_csv(path)
    lower = {str(c).strip().lower(): c for c in table.columns}

    def pick(accepted: dict[str, float], what: str) -> np.ndarray:
        for name, scale in accepted.items():
            if name in lower:
                values = pd.to_numeric(table[lower[name]], errors="coerce").to_numpy(float)
                if np.isnan(values).any():
                    raise InputError(f"column {lower[name]}", "non-numeric entries", "numbers")
                return values * scale
        raise InputError(
            "columns",
            list(map(str, table.columns)),
            f"include a {what} column named one of {sorted(accepted)} (any case)",
        )

    return pick(NORMAL_STRESS_COLUMNS, "normal-stress"), pick(SHEAR_STRESS_COLUMNS, "shear-stress")


def plot_failure_envelope(
    fit: MohrCoulombFit,
    normal_stress: Sequence[float],
    shear_stress: Sequence[float],
    path: str | Path,
) -> Path:
    """Draw the measured points and the fitted envelope to an image file (kPa axes).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fit = fit_mohr_coulomb([15e3, 25e3, 35e3], [21e3, 31e3, 41e3])
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "envelope.png"
    >>> plot_failure_envelope(fit, [15e3, 25e3, 35e3], [21e3, 31e3, 41e3], out).exists()
    True
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sigma = np.asarray(normal_stress, dtype=float)
    tau = np.asarray(shear_stress, dtype=float)
    line_sigma = np.linspace(0.0, sigma.max() * 1.1, 50)
    fig, ax = plt.subplots(figsize=(5, 4), dpi=120)
    ax.plot(sigma / 1e3, tau / 1e3, "o", label="tests")
    ax.plot(
        line_sigma / 1e3,
        fit.shear_strength(line_sigma) / 1e3,
        "-",
        label=(
            f"τ = {fit.intercept_Pa / 1e3:.3g} kPa + σ tan {fit.friction_angle_deg:.3g}°"
            f"  (R² = {fit.r_squared:.4f})"
        ),
    )
    ax.set_xlabel("normal stress σ (kPa)")
    ax.set_ylabel("shear stress τ (kPa)")
    ax.set_xlim(left=0.0)
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out
