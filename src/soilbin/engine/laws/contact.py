"""The full soil contact: HSCM normal + linear cohesion + tangential spring + rolling friction.

One function serves particle–particle and particle–geometry contacts; the caller passes R*, m*
and the radius of the cut sphere (see :mod:`soilbin.engine.laws.cohesion`). Net normal force on
particle i is −(F_el + F_damp − F_c) n (docs/contact_models.md, "Net normal force and the
friction limits").
"""

import math

from numba import njit

from soilbin.engine.laws.cohesion import linear_cohesion_force
from soilbin.engine.laws.hscm import hscm_normal_force
from soilbin.engine.laws.tangential import tangential_force


@njit(cache=True, inline="always")
def soil_contact(
    delta,
    nx,
    ny,
    nz,
    vcx,
    vcy,
    vcz,
    delta0,
    xix,
    xiy,
    xiz,
    r_star,
    m_star,
    r_cut,
    k1_per_radius,
    inv_e2,
    kt_factor,
    damping,
    mu_s,
    cohesion,
    g_star,
    dt,
    cohesion_version,
    normal_dashpot,
    limits_use_net,
    tangential_mindlin,
):
    """Forces of one contact on particle i and its updated history.

    Parameters
    ----------
    delta : float
        Overlap δ > 0, m.
    nx, ny, nz : float
        Unit normal from i towards the other body.
    vcx, vcy, vcz : float
        Velocity of i relative to the other body at the contact point, m/s.
    delta0, xix, xiy, xiz : float
        History: plastic overlap (m) and tangential spring (m).
    r_star, m_star, r_cut : float
        Effective radius (m), effective mass (kg), V1 cut-sphere radius (m).
    k1_per_radius, inv_e2, kt_factor, damping, mu_s, cohesion, g_star : float
        Pair-table entries (see :meth:`soilbin.materials.MaterialTable.pair_arrays`).
    dt : float
        Time step, s.
    cohesion_version : int
        The cohesion area (see :mod:`soilbin.engine.laws.cohesion`).
    normal_dashpot : bool
        Add a normal dashpot of damping ratio ``damping`` on the active HSCM branch.
    limits_use_net : bool
        Coulomb and rolling limits from the net normal force (after cohesion) instead of the
        repulsive part.
    tangential_mindlin : bool
        Tangential stiffness of a Mindlin spring, 8 G* √(R* δ), instead of
        stiffness factor × K1.

    Returns
    -------
    tuple
        (fnet, ftx, fty, ftz, delta0, xix, xiy, xiz, f_limit): fnet is the net repulsive normal
        force magnitude (N, negative when cohesion wins; force on i is −fnet·n), ft the
        tangential force on i (N), the new history, and the normal force the friction limits use.

    Examples
    --------
    >>> out = soil_contact(1e-4, 0., 0., 1., 0., 0., 0., 0., 0., 0., 0., 0.002, 2.7e-4, 0.004,
    ...                    232870., 23.1, 0.95, 0.05, 0.6, 0., 3.1e5, 5e-5, 2, False, False,
    ...                    False)
    >>> round(out[0], 6)  # K1 δ on virgin loading
    0.046574
    """
    k1 = k1_per_radius * r_star
    k2 = k1 * inv_e2
    f_el, delta0, k_active = hscm_normal_force(delta, delta0, k1, k2)
    vn = vcx * nx + vcy * ny + vcz * nz  # rate of overlap increase
    f_rep = f_el
    if normal_dashpot:
        f_rep = f_el + 2.0 * damping * math.sqrt(m_star * k_active) * vn
        if f_rep < 0.0:
            f_rep = 0.0  # a dashpot never makes the contact attractive
    f_coh = linear_cohesion_force(cohesion, delta, delta0, r_star, r_cut, cohesion_version)
    fnet = f_rep - f_coh
    f_limit = f_rep
    if limits_use_net:
        f_limit = fnet if fnet > 0.0 else 0.0
    if tangential_mindlin:
        kt = 8.0 * g_star * math.sqrt(r_star * delta)
    else:
        kt = kt_factor * k1
    ct = 2.0 * damping * math.sqrt(m_star * kt)
    vtx = vcx - vn * nx
    vty = vcy - vn * ny
    vtz = vcz - vn * nz
    ftx, fty, ftz, xix, xiy, xiz, _ = tangential_force(
        xix, xiy, xiz, nx, ny, nz, vtx, vty, vtz, dt, kt, ct, mu_s * f_limit
    )
    return fnet, ftx, fty, ftz, delta0, xix, xiy, xiz, f_limit
