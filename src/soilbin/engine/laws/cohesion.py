"""Linear cohesion (particle–particle) and adhesion (particle–geometry), CONTACT_MODELS.md §3.

F_c = k · A, attractive along the normal while δ > 0, with k the cohesion (or adhesion) energy
density in J/m³ and A the contact area of the chosen EDEM version:

- V2 (default, EDEM 2017.2+): A = π R* δ;
- V1: A = π (2 R_c δ − δ²) with R_c the radius of the sphere cut by a plane: 2R* between
  particles (R for equal spheres), R_i against geometry.
"""

from numba import njit

COHESION_V1 = 1
COHESION_V2 = 2


@njit(cache=True, inline="always")
def linear_cohesion_force(k, delta, r_star, r_cut, version):
    """Attractive cohesion force magnitude, N (≥ 0).

    Parameters
    ----------
    k : float
        Cohesion energy density, J/m³.
    delta : float
        Overlap, m.
    r_star : float
        Effective radius R*, m (R_i against geometry).
    r_cut : float
        Radius of the cut sphere for V1, m (2R* between particles, R_i against geometry).
    version : int
        ``COHESION_V1`` or ``COHESION_V2``.

    Examples
    --------
    >>> round(linear_cohesion_force(10000.0, 1e-4, 0.002, 0.004, COHESION_V2), 9)
    0.006283185
    """
    if delta <= 0.0 or k == 0.0:
        return 0.0
    if version == COHESION_V1:
        area = 3.141592653589793 * (2.0 * r_cut * delta - delta * delta)
    else:
        area = 3.141592653589793 * r_star * delta
    return k * area
