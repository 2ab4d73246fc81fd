"""Integrated performance index and specific loosening resistance (paper §2.6).

The paper's index is I = φ · S_lt / (F_d · R_h) with φ the bulk-density reduction in %, S_lt
the lateral soil throw in mm, F_d the draft in N and R_h the ridge height in mm. The two lengths
cancel, so I has the unit %/N and the same value whether S_lt and R_h are given in mm or in m;
these functions take SI lengths. ``percent=False`` gives the SI-consistent variant with φ as a
fraction (unit 1/N), which is the paper's value / 100.
"""

from __future__ import annotations

from soilbin.errors import InputError


def compute_performance_index(
    bulk_density_reduction_percent: float,
    lateral_soil_throw: float,
    draft_force: float,
    ridge_height: float,
    *,
    percent: bool = True,
) -> float:
    """Performance index I = φ·S_lt/(F_d·R_h), %/N (paper units) or 1/N (``percent=False``).

    Parameters
    ----------
    bulk_density_reduction_percent : float, %.
    lateral_soil_throw : float, m.
    draft_force : float, N.
    ridge_height : float, m.

    Examples
    --------
    >>> round(compute_performance_index(7.18, 0.321, 834.0, 0.043), 5)
    0.06427
    """
    if not draft_force > 0:
        raise InputError("draft_force", draft_force, "a positive force in N")
    if not ridge_height > 0:
        raise InputError("ridge_height", ridge_height, "a positive height in m")
    phi = bulk_density_reduction_percent if percent else bulk_density_reduction_percent / 100
    return phi * lateral_soil_throw / (draft_force * ridge_height)


def compute_specific_loosening_resistance(
    draft_force: float, bulk_density_reduction_percent: float
) -> float:
    """Draft per percent of bulk-density reduction, N/%.

    Examples
    --------
    >>> round(compute_specific_loosening_resistance(881.0, 7.18), 1)
    122.7
    """
    if not bulk_density_reduction_percent > 0:
        raise InputError("bulk_density_reduction_percent", bulk_density_reduction_percent, "> 0 %")
    return draft_force / bulk_density_reduction_percent
