"""Contact kinematics shared by every kernel (docs/contact_models.md, "Notation").

One contact between body *i* (a sphere) and body *j* (a sphere or a geometry) along the unit
normal n from i towards j: where the contact point lies on each body (the torque arms), how
fast i slides and rolls over j there, and the type C rolling stiffness. The particle–particle
kernels (CPU and CUDA) and the particle–geometry kernel call these, so the three cannot drift
apart.
"""

from numba import njit


@njit(cache=True, inline="always")
def torque_arm(radius, overlap_share):
    """Distance from a sphere's centre to the contact point, m: its radius less its share of
    the overlap (δ/2 between two spheres, δ against a geometry, which does not deform).

    Examples
    --------
    >>> torque_arm(0.004, 0.5 * 0.0004)
    0.0038
    """
    return radius - overlap_share


@njit(cache=True, inline="always")
def contact_velocity(dvx, dvy, dvz, sx, sy, sz, nx, ny, nz):
    """Velocity of body i relative to body j at the contact point, m/s: Δv + s × n.

    Δv is v_i − v_j at the bodies' centres (for a geometry, v_i less the geometry's velocity at
    the contact point); s is the arm-weighted spin sum a_i ω_i + a_j ω_j (a_i ω_i against a
    geometry, whose own spin is in its point velocity), with the arms of :func:`torque_arm`.

    Examples
    --------
    A sphere rolling without slip on a floor (n down, v = a ω along x, ω about +y): the contact
    point is at rest.

    >>> contact_velocity(0.002, 0.0, 0.0, 0.0, 0.002, 0.0, 0.0, 0.0, -1.0)
    (0.0, 0.0, 0.0)
    """
    return dvx + (sy * nz - sz * ny), dvy + (sz * nx - sx * nz), dvz + (sx * ny - sy * nx)


@njit(cache=True, inline="always")
def rolling_stiffness(k1_per_radius, rolling_radius, mu_r):
    """Type C rolling stiffness k_r = 2.25 K1 μ_r² R_r² with K1 = (K1/R) R_r, N·m/rad.

    *rolling_radius* R_r is R* between two spheres and the sphere's radius against a geometry
    (Ai et al. 2011, Iwashita and Oda's k_r = 2.25 k_n μ_r² R_r²).

    Examples
    --------
    >>> round(rolling_stiffness(1.0e5, 0.002, 0.3), 12)
    0.000162
    """
    return 2.25 * k1_per_radius * rolling_radius * mu_r * mu_r * rolling_radius * rolling_radius
