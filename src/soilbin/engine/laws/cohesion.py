"""Linear cohesion (particle–particle) and adhesion (particle–geometry),
docs/contact_models.md, "Linear cohesion and adhesion".

F_c = k · A, attractive along the normal while δ > 0, with k the cohesion (or adhesion) energy
density in J/m³ and A the contact area of the chosen reading of EDEM's models:

- ``V2`` (EDEM 2017.2+): A = π R* δ;
- ``V1``: A = π (2 R_c δ − δ²) with R_c the radius of the sphere cut by a plane: 2R* between
  particles (R for equal spheres), R_i against geometry;
- ``V2-half``: A = π R* δ / 2 between particles and π R_i δ against geometry, the other
  reading that fits EDEM's documented V2/V1 ratios (1/4 between equal spheres, 1/2 against
  geometry) when V1 is the exact intersection of the spheres (π R δ for equal spheres, 2π R_i δ
  for a sphere cut by a plane);
- ``V2-elastic``: A = π R* (δ − δ0), from the elastic part of the overlap only (δ0 the HSCM
  plastic overlap): a plastically flattened contact is not held by its flattening. Against
  the HSCM force K2 (δ − δ0), K2 = 5 R* Y / e², the bond is the fraction k π e² / (5 Y) of
  it, so the contact never pulls while k π e² < 5 Y: cohesionless in effect (0.69 % at the
  paper's set; docs/contact_models.md).
"""

from numba import njit

COHESION_V1 = 1
COHESION_V2 = 2
COHESION_V2_HALF = 3
COHESION_V2_ELASTIC = 4
COHESION_CODES = {"V1": COHESION_V1, "V2": COHESION_V2, "V2-half": COHESION_V2_HALF,
                  "V2-elastic": COHESION_V2_ELASTIC}  # fmt: skip


@njit(cache=True, inline="always")
def linear_cohesion_force(k, delta, delta0, r_star, r_cut, version):
    """Attractive cohesion force magnitude, N (≥ 0).

    Parameters
    ----------
    k : float
        Cohesion energy density, J/m³.
    delta : float
        Overlap, m.
    delta0 : float
        HSCM plastic overlap, m (used by ``COHESION_V2_ELASTIC`` only).
    r_star : float
        Effective radius R*, m (R_i against geometry).
    r_cut : float
        Radius of the cut sphere for V1, m (2R* between particles, R_i against geometry).
    version : int
        ``COHESION_V1``, ``COHESION_V2``, ``COHESION_V2_HALF`` or ``COHESION_V2_ELASTIC``.

    Examples
    --------
    >>> round(linear_cohesion_force(10000.0, 1e-4, 0.0, 0.002, 0.004, COHESION_V2), 9)
    0.006283185
    >>> round(linear_cohesion_force(10000.0, 1e-4, 0.9e-4, 0.002, 0.004, COHESION_V2_ELASTIC), 9)
    0.000628319
    """
    if delta <= 0.0 or k == 0.0:
        return 0.0
    if version == COHESION_V1:
        area = 3.141592653589793 * (2.0 * r_cut * delta - delta * delta)
    elif version == COHESION_V2_HALF:  # halved between particles (r_cut = 2 R*), not at walls
        factor = 0.5 if r_cut > r_star else 1.0
        area = factor * 3.141592653589793 * r_star * delta
    elif version == COHESION_V2_ELASTIC:
        area = 3.141592653589793 * r_star * max(delta - delta0, 0.0)
    else:
        area = 3.141592653589793 * r_star * delta
    return k * area
